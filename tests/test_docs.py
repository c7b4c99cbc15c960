"""The README's and docs' code blocks do not rot.

Convention (a fence's info string): in README.md every ```python / ```bash block runs unless marked ``norun``
(```bash norun); in docs/*.md a block runs only when marked ``run`` (they are mostly hours-long study commands).
Blocks that run are executed from a fresh folder holding only a link to the repository's assets/ (their outputs
stay there). Every ``vidcolor <command> key=value ...`` line of a block that does not run is still composed with
its overrides (Hydra's compose API, no work done): a renamed key or a preset that no longer exists fails here.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LANGS = {"python", "bash", "sh", "shell"}
CONFIGS = {
    "train": "train",
    "fit-colors": "fit_colors",
    "eval": "eval",
    "track": "track",
    "track-points": "track_points",
    "colorize": "colorize",
    "export": "export",
    "embed-pca": "embed_pca",
}
FENCE = re.compile(r"^```([^\n]*)\n(.*?)^```", re.S | re.M)


def blocks(path: Path):
    """(language, runs?, code, line number) of every fenced block of a Markdown file."""
    text = path.read_text()
    for m in FENCE.finditer(text):
        info = m.group(1).split()
        lang = info[0] if info else ""
        runs = ("norun" not in info) if path.name == "README.md" else ("run" in info)
        yield lang, runs and lang in LANGS, m.group(2), text[: m.start()].count("\n") + 1


RUNNABLE = [
    pytest.param(lang, code, id=f"{p.name}:{line}") for p in DOCS for lang, runs, code, line in blocks(p) if runs
]


def command_lines(code: str):
    """The ``vidcolor <command> ...`` lines of a shell block, continuation lines joined, comments dropped."""
    joined = re.sub(r"\\\n\s*", " ", code)
    for line in joined.splitlines():
        line = line.strip()
        if line.startswith("vidcolor "):
            try:
                yield shlex.split(line, comments=True)
            except ValueError:
                continue


COMMANDS = [
    pytest.param(words, id=f"{p.name}:{line}:{words[1] if len(words) > 1 else ''}")
    for p in DOCS
    for lang, runs, code, line in blocks(p)
    if lang in LANGS - {"python"} and not runs
    for words in command_lines(code)
]


def test_the_readme_has_runnable_blocks_and_a_python_quick_start():
    langs = [p.values[0] for p in RUNNABLE if p.id.startswith("README.md")]
    assert "python" in langs and "bash" in langs
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


@pytest.mark.shared_data
@pytest.mark.parametrize("lang, code", RUNNABLE)
def test_block_runs(tmp_path, lang, code):
    (tmp_path / "assets").symlink_to(ROOT / "assets")
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
        "OMP_NUM_THREADS": "2",
        "MKL_NUM_THREADS": "2",
    }
    cmd = [sys.executable, "-c", code] if lang == "python" else ["bash", "-euo", "pipefail", "-c", code]
    done = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{done.stdout[-1500:]}\n{done.stderr[-3000:]}"


def compose_command(words: list[str]):
    from vidcolor.config import compose

    overrides = [w for w in words[2:] if "=" in w and not w.startswith(("hydra.", "-"))]
    return compose(CONFIGS[words[1]], overrides=overrides)


@pytest.mark.parametrize("words", COMMANDS)
def test_documented_command_composes(words):
    if len(words) < 2 or words[1] not in CONFIGS:
        pytest.skip("not a Hydra command (score-davis takes argv)")
    if "-m" in words or any(re.search(r"<[^>]*>|\.\.\.|\$", w) for w in words):
        pytest.skip("a sweep or a placeholder (<run>, ..., $VAR)")
    compose_command(words)
