"""Several methods on one plot (paper Fig. 5 and 6): J over time and J per DAVIS attribute.

    python scripts/compare_plots.py OUT_DIR RUN_DIR [RUN_DIR ...]
RUN_DIR: run dirs of `vidcolor eval` that scored DAVIS (RUN_DIR/davis/metrics.json). Writes OUT_DIR/j_over_time.png
and OUT_DIR/j_per_attribute.png, attributes sorted by relative gain over the first run, as the paper sorts them
by gain over optical flow. Attributes: $VIDCOLOR_DB_INFO, else <data>/davis-mini/db_info_davis2016.yml with <data> =
$VIDCOLOR_DATA or ../shared/data (the data folder of conf/paths/default.yaml).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from vidcolor.io.davis import read_attributes
from vidcolor.viz.plots import plot_over_time, plot_per_attribute

REPO = Path(__file__).resolve().parents[1]
DATA_DIR = Path(os.environ.get("VIDCOLOR_DATA", REPO.parent / "shared" / "data"))
DB_INFO = Path(os.environ.get("VIDCOLOR_DB_INFO", DATA_DIR / "davis-mini" / "db_info_davis2016.yml"))


def main(out: str, runs: list[str]) -> None:
    methods = {}
    for run in runs:
        metrics = Path(run) / "davis" / "metrics.json"
        if metrics.is_file():
            data = json.loads(metrics.read_text())
            methods[data.get("method") or Path(run).name] = data
    if not methods:
        sys.exit(f"no davis/metrics.json under {runs}")
    out_dir = Path(out)
    plot_over_time(methods, out_dir / "j_over_time.png")
    written = [out_dir / "j_over_time.png"]
    if DB_INFO.is_file():
        plot_per_attribute(
            methods, read_attributes(DB_INFO), out_dir / "j_per_attribute.png", baseline=next(iter(methods))
        )
        written.append(out_dir / "j_per_attribute.png")
    print("wrote " + ", ".join(map(str, written)))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
