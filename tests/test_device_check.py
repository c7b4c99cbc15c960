"""scripts/device_check.sh in its CPU mode (tiny sizes): every part of the GPU check runs and reports, so the
script that runs the day a GPU is lent cannot rot."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.shared_data
@pytest.mark.timeout(1800)
def test_device_check_cpu_mode_writes_every_part(tmp_path, kinetics_root, davis_root):
    out = tmp_path / "check"
    env = {**os.environ, "PYTHON": sys.executable, "OMP_NUM_THREADS": "1", "VIDCOLOR_DATA": str(kinetics_root.parent)}
    proc = subprocess.run(
        ["bash", "scripts/device_check.sh", "--cpu", "--out", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    results = json.loads((out / "device_check.json").read_text())
    assert results["mode"] == "cpu" and set(results["parts"]) == {"pytest", "throughput", "loader", "short_run"}
    assert all(part["ok"] for part in results["parts"].values()), results["parts"]
    assert "skipped" in results["parts"]["pytest"]["result"]["summary"]  # no CUDA here: the cuda tests skip
    variants = [v["variant"] for v in results["parts"]["throughput"]["result"]]
    assert variants == ["fp32", "bf16-mixed", "bf16-mixed + channels_last", "bf16-mixed + channels_last + compile"]
    assert all(v["it_s"] > 0 for v in results["parts"]["throughput"]["result"])
    run = results["parts"]["short_run"]["result"]
    assert run["steps"] == 2 and 0 <= run["davis"]["J&F-Mean"] <= 1 and run["cpu_vs_device_max_abs"] == 0
    assert (out / "model_slim.ckpt").is_file()
    report = (out / "device_check.md").read_text()
    for heading in ("## pytest", "## throughput", "## loader", "## short_run"):
        assert heading in report
    assert "FAILED" not in report and "| bf16-mixed + channels_last + compile |" in report
