"""Every top-level config composes with every propagator preset (and train with every experiment and trainer),
and instantiates what it names, as lightning-hydra-template's tests do."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra.utils import instantiate

from vidcolor.config import compose
from vidcolor.propagate import Propagator

ROOT = Path(__file__).resolve().parents[1]
PRESETS = sorted(p.stem for p in (ROOT / "conf" / "propagator").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml"))
TRAINERS = sorted(p.stem for p in (ROOT / "conf" / "trainer").glob("*.yaml"))
TOP_LEVEL = sorted(p.stem for p in (ROOT / "conf").glob("*.yaml"))
WITH_PROPAGATOR = ["eval", "track", "track_points", "colorize", "train"]


def _compose(name: str, overrides: list[str]):
    return compose(name, overrides=[f"paths.root_dir={ROOT}", *overrides], return_hydra_config=True)


@pytest.mark.parametrize("config", TOP_LEVEL)
def test_every_top_level_config_composes(config):
    cfg = _compose(config, [])
    assert cfg.hydra.job.chdir is False or cfg.hydra.job.chdir is None  # entry points keep the user's cwd
    assert ("propagator" in cfg) == (config in WITH_PROPAGATOR)


@pytest.mark.parametrize("config", WITH_PROPAGATOR)
@pytest.mark.parametrize("preset", PRESETS)
def test_every_config_with_every_propagator_preset(config, preset):
    cfg = _compose(config, [f"propagator={preset}"])
    prop = instantiate(cfg.propagator)
    assert isinstance(prop, Propagator)
    paper = instantiate(_compose(config, ["propagator=paper"]).propagator)
    if preset != "paper":
        assert repr(prop) != repr(paper)  # a preset changes something


@pytest.mark.parametrize("experiment", EXPERIMENTS)
@pytest.mark.parametrize("trainer", TRAINERS)
def test_every_experiment_with_every_trainer(experiment, trainer):
    cfg = _compose("train", [f"experiment={experiment}", f"trainer={trainer}"])
    assert cfg.trainer._target_ == "lightning.pytorch.Trainer" and not cfg.trainer.use_distributed_sampler
    assert cfg.data._target_.endswith("KineticsClips") and cfg.model._target_.endswith("ColorizationModule")
    for cb in cfg.callbacks.values():
        assert cb is None or "_target_" in cb


def test_presets_that_extend_paper_keep_its_other_settings():
    paper = instantiate(_compose("eval", ["propagator=paper"]).propagator)
    local = instantiate(_compose("eval", ["propagator=local"]).propagator)
    long = instantiate(_compose("eval", ["propagator=long_context"]).propagator)
    assert (local.window, local.temperature, local.topk, local.radius, local.input_size) == (3, 0.5, 10, 12, (256, 256))
    assert (long.window, long.keep_first, long.embed_mode, long.temperature) == (10, True, "causal", 0.5)
    assert long.input_size == paper.input_size == (256, 256) and long.topk is None


EMBEDDERS = sorted(p.stem for p in (ROOT / "conf" / "embedder").glob("*.yaml"))
WITH_EMBEDDER = ["eval", "track", "track_points", "colorize", "embed_pca"]


@pytest.mark.parametrize("config", WITH_EMBEDDER)
@pytest.mark.parametrize("embedder", EMBEDDERS)
def test_every_config_with_every_embedder(config, embedder):
    """The five pointer commands share the embedder group and its short keys (conf/aliases/embedder.yaml)."""
    from vidcolor.embedders import KINDS, resolve

    cfg = _compose(config, [f"embedder={embedder}"])
    assert cfg.embedder.kind == embedder in KINDS
    assert {"ckpt", "random_weights", "random_seed", "net", "device"} <= set(cfg)
    if embedder in ("vidcolor", "random"):
        assert resolve(cfg)["kind"] == embedder
    assert set(EMBEDDERS) == set(KINDS)
    text = (ROOT / "conf" / f"{config}.yaml").read_text()  # one block for all: no command repeats its keys
    assert not any(line.startswith(("ckpt:", "net:", "random_seed:", "device:")) for line in text.splitlines())
