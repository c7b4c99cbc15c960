"""lit/logger.py: a resumed run keeps the metrics.csv rows logged before the resumed step."""

from __future__ import annotations

import csv

from vidcolor.lit.logger import ResumableCSVLogger


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_resume_into_the_same_run_dir_keeps_earlier_rows(tmp_path):
    first = ResumableCSVLogger(tmp_path, name="csv", version="")
    for step in range(6):  # killed after step 5; its last checkpoint was at step 3
        first.log_metrics({"train/loss": 10.0 - step}, step=step)
    first.save()
    resumed = ResumableCSVLogger(tmp_path, name="csv", version="")
    resumed.save()  # Lightning saves before anything is logged: the merge waits for the first rows
    for step in range(3, 8):
        resumed.log_metrics({"train/loss": 100.0 + step, "val/acc": 0.5}, step=step)
    resumed.save()
    rows = _rows(tmp_path / "csv" / "metrics.csv")
    assert [int(r["step"]) for r in rows] == list(range(8))  # 0-2 from the first run, 3-7 from the resumed one
    assert [float(r["train/loss"]) for r in rows] == [10.0, 9.0, 8.0, 103.0, 104.0, 105.0, 106.0, 107.0]
    assert rows[0]["val/acc"] == "" and rows[-1]["val/acc"] == "0.5"  # the header is the union of both runs
    resumed.log_metrics({"train/loss": 1.0}, step=8)
    resumed.save()  # later saves append as usual
    assert [int(r["step"]) for r in _rows(tmp_path / "csv" / "metrics.csv")] == list(range(9))
