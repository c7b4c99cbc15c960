"""The tracking-validation callbacks score the live net through the shared propagator, as `vidcolor eval` does."""

from types import SimpleNamespace

import pytest

from vidcolor.checkpoint import random_embedder
from vidcolor.lit.callbacks import DavisValidation, JhmdbValidation
from vidcolor.propagate import Propagator
from vidcolor.tasks.segments import PointerSegmentTracker

TRAINER = SimpleNamespace(global_rank=0, world_size=1, sanity_checking=False, current_epoch=0, global_step=0)


def _net():
    return random_embedder(0, dim=8, backbone_channels=16, head_channels=8)


def test_davis_validation_equals_eval_path(davis_root, tmp_path):
    prop = Propagator(input_size=(64, 64))
    cb = DavisValidation(str(davis_root), prop, sequences=["blackswan"], max_frames=5)
    figures = cb.evaluate(_net(), TRAINER)
    assert set(figures) == {"val/davis/J", "val/davis/F", "val/davis/JF"}
    # the same tracker through the eval command's path, scored by the official-protocol scorer
    from vidcolor.io.davis import DavisRoot

    root = DavisRoot(davis_root)
    frames, masks = root.read_frames("blackswan")[:5], root.read_masks("blackswan")[:5]
    pred = PointerSegmentTracker(_net(), prop)(frames, masks[0])
    from vidcolor.metrics.davis import sequence_jf, summarize

    j, f = sequence_jf(masks, pred)
    expected = summarize({"blackswan_1": (j[0], f[0])})
    assert float(figures["val/davis/J"]) == pytest.approx(expected["J-Mean"], abs=1e-9)
    assert float(figures["val/davis/JF"]) == pytest.approx(expected["J&F-Mean"], abs=1e-9)


def test_jhmdb_validation_logs_pck(jhmdb_root):
    cb = JhmdbValidation(str(jhmdb_root), Propagator(input_size=(64, 64)), max_frames=4)
    figures = cb.evaluate(_net(), TRAINER)
    assert set(figures) == {"val/jhmdb/pck@0.1", "val/jhmdb/pck@0.2"}
    assert 0.0 <= float(figures["val/jhmdb/pck@0.1"]) <= float(figures["val/jhmdb/pck@0.2"]) <= 1.0


def test_shard_splits_sequences_over_ranks():
    from vidcolor.lit.callbacks import rank_share

    items = list(range(7))
    shards = [rank_share(items, SimpleNamespace(global_rank=r, world_size=3)) for r in range(3)]
    assert sorted(sum(shards, [])) == items and all(len(s) >= 2 for s in shards)


def test_davis_validation_adapts_each_sequence_as_the_eval_path_does(davis_root):
    from vidcolor.adapt import Adaptation
    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.io.davis import DavisRoot
    from vidcolor.metrics.davis import sequence_jf, summarize
    from vidcolor.resources import shipped_model

    def shipped():
        return load_checkpoint(shipped_model()).net

    prop = Propagator(input_size=(128, 224), temperature=0.05)
    fields = {"kind": "first_mask", "steps": 3, "lr": 1e-3, "shift_cells": 2, "clips_per_step": 1}
    cb = DavisValidation(str(davis_root), prop, sequences=["blackswan"], max_frames=5, adapt=fields)
    figures = cb.evaluate(shipped(), TRAINER)
    root = DavisRoot(davis_root)
    frames, masks = root.read_frames("blackswan")[:5], root.read_masks("blackswan")[:5]
    pred = PointerSegmentTracker(shipped(), prop, adaptation=Adaptation(**fields))(frames, masks[0])
    j, f = sequence_jf(masks, pred)
    assert float(figures["val/davis/JF"]) == pytest.approx(summarize({"s_1": (j[0], f[0])})["J&F-Mean"], abs=1e-9)
    plain = DavisValidation(str(davis_root), prop, sequences=["blackswan"], max_frames=5).evaluate(shipped(), TRAINER)
    assert 0 < float(figures["val/davis/JF"]) != float(plain["val/davis/JF"])  # the adaptation did something
