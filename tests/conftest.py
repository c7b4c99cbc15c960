"""Shared fixtures: the real data in ../shared/data (or $VIDCOLOR_DATA), skipped with a reason when absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("VIDCOLOR_DATA", ROOT.parent / "shared" / "data"))

torch.set_num_threads(min(2, torch.get_num_threads()))


@pytest.fixture(autouse=True, scope="session")
def _cache_home(tmp_path_factory):
    """The tests' video-index caches in a folder of their own ($XDG_CACHE_HOME), not the user's ~/.cache."""
    saved = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg_cache"))
    yield
    if saved is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = saved


def _need(sub: str) -> Path:
    path = SHARED_DATA / sub
    if not path.exists():
        pytest.skip(f"real data not found at {path} (set VIDCOLOR_DATA to the shared data folder)")
    return path


@pytest.fixture(scope="session")
def davis_root() -> Path:
    return _need("davis-mini")


@pytest.fixture(scope="session")
def kinetics_root() -> Path:
    return _need("kinetics-mini")


@pytest.fixture(scope="session")
def jhmdb_root() -> Path:
    return _need("jhmdb-mini")


@pytest.fixture(scope="session")
def badja_root() -> Path:
    return _need("badja")
