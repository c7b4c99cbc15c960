"""A Hydra callback: at the end of a multirun, one table of every run's headline numbers.

The table is `vidcolor.evaluation.sweeps.write_table` (``sweep_table.md``, ``sweep_table.csv``, ``sweep_plot.png``
in the sweep dir, from each job's ``summary.json``); its names are importable from here as before.
"""

from __future__ import annotations

import logging
from pathlib import Path

from hydra.experimental.callback import Callback

from vidcolor.evaluation.sweeps import HEADLINE, collect, summary_row, write_plot, write_table

__all__ = ["HEADLINE", "SweepTable", "collect", "summary_row", "write_plot", "write_table"]

log = logging.getLogger(__name__)


class SweepTable(Callback):
    def on_multirun_end(self, config, **kwargs) -> None:
        path = write_table(Path(config.hydra.sweep.dir))
        if path:
            log.info("sweep table: %s", path)
