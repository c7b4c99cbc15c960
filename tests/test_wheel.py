"""A wheel installed outside the checkout finds its configs and shipped model and runs the README's quick start
and the commands (scripts/wheel_check.sh: build offline, install into a fresh venv, run from a folder elsewhere)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_wheel_runs_outside_the_checkout(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "PYTHON": sys.executable, "OMP_NUM_THREADS": "2"}
    done = subprocess.run(
        ["bash", str(ROOT / "scripts" / "wheel_check.sh"), str(tmp_path / "check")],
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert done.returncode == 0, f"{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    out = done.stdout
    assert "vidcolor 0.1.0 from " + str(tmp_path / "check" / "venv") in out
    assert "stored in the model " + str(tmp_path / "check" / "venv") in out  # the packaged model and preset
    assert "wheel and checkout: identical masks" in out and "wheel_check: ok" in out
    masks = sorted((tmp_path / "check" / "run" / "outputs" / "quickstart" / "masks").glob("*.png"))
    assert len(masks) == 24  # the sample's 24 frames
