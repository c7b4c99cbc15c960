"""`ResumableCSVLogger`: Lightning's CSVLogger, except that a run resumed into its own run dir keeps its history.

Lightning's writer deletes an existing ``metrics.csv`` when it starts, so a resume (`ckpt_path=` with the same
run dir) loses every row before the kill. Here the first save merges instead: the old rows logged before the first
new step are kept (the ones after it, logged between the resumed checkpoint and the kill, are replaced by the
resumed run's), under the union of both headers. Every rewrite (also Lightning's when a new column appears) replaces
the file atomically.
"""

from __future__ import annotations

import csv
import os

from lightning.pytorch.loggers import CSVLogger
from lightning.pytorch.loggers.csv_logs import ExperimentWriter

from vidcolor.io.atomic import atomic_path


class _MergingWriter(ExperimentWriter):
    def __init__(self, log_dir: str) -> None:
        self._merged = False
        super().__init__(log_dir)

    def _check_log_dir_exists(self) -> None:  # Lightning's deletes metrics.csv here
        pass

    def save(self) -> None:
        if not self._merged and self.metrics:  # the first save that writes rows (Lightning also saves with none)
            self._merged = True
            if os.path.isfile(self.metrics_file_path):
                self._merge()
        super().save()

    def _rewrite(self, keys: list[str], rows: list[dict]) -> None:
        """Replace metrics.csv atomically with `rows` under the header `keys` (which later appends use)."""
        with atomic_path(self.metrics_file_path) as tmp, open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=keys)
            writer.writeheader()
            writer.writerows(rows)
        self.metrics_keys = keys

    def _rewrite_with_new_header(self, fieldnames: list[str]) -> None:
        """Lightning's rewrite when new columns appear, made atomic and keeping every column already in the file."""
        with open(self.metrics_file_path, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            keys = sorted(set(fieldnames).union(reader.fieldnames or []))
        self._rewrite(keys, rows)

    def _merge(self) -> None:
        with open(self.metrics_file_path, newline="") as f:
            old = list(csv.DictReader(f))
        first = min(int(m["step"]) for m in self.metrics)
        kept = [row for row in old if row.get("step") not in (None, "") and int(float(row["step"])) < first]
        self._rewrite(sorted(set(self.metrics_keys).union(*self.metrics, *(row.keys() for row in kept))), kept)


class ResumableCSVLogger(CSVLogger):
    """CSVLogger whose metrics.csv survives a resume into the same folder (see the module docstring)."""

    @property
    def experiment(self) -> ExperimentWriter:
        if self._experiment is None:
            self._fs.makedirs(self.root_dir, exist_ok=True)
            self._experiment = _MergingWriter(log_dir=self.log_dir)
        return self._experiment
