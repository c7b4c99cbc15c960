"""The checkpoint carries its inference setting: a preset stored by scripts/ship_model.py (--preset NAME
[--preset-overrides]) round-trips as plain data; `vidcolor eval` / `track` run a model with it unless the command line
gives propagator=NAME or propagator.KEY=VALUE (the stored preset fills in the rest); older checkpoints use the
config's default; a malformed stored preset is one line, exit status 2 (vidcolor.presets)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
import torch
from test_cli import TINY_NET, compose_track, davis_root, vidcolor  # noqa: F401  (davis_root: a fixture)

from vidcolor.checkpoint import CENTROIDS_KEY, random_embedder, read_checkpoint, slim_checkpoint
from vidcolor.config import compose
from vidcolor.embedders import read_preset, resolve
from vidcolor.errors import InputError
from vidcolor.presets import compose_preset, propagator_config, stored_preset

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "assets" / "models" / "cpu_track" / "model.ckpt"
TINY = {"dim": 8, "backbone_channels": 16, "head_channels": 16}
STORED = ["window=2"]  # cpu_track (T 0.05) with window 2: differs from paper (T 0.5, N 3) and from cpu_track itself


def chosen(cfg, overrides=None):
    """`propagator_config` with the stored preset read from the model file of `cfg`, as a command reads it (a
    baseline reads none)."""
    pointer = cfg.get("method", "pointer") == "pointer"
    return propagator_config(cfg, overrides, read_preset(resolve(cfg)) if pointer else (None, None))


def tiny_checkpoint(path: Path, preset=None, old_layout: bool = False) -> Path:
    """A small inference checkpoint (random weights, 16 color bins): the slim layout, or the shipped model's older
    one (top-level centroids, no bins in the state dict); `preset` stored as vidcolor.preset when given."""
    net = random_embedder(seed=0, **TINY)
    state = {f"net.{k}": v for k, v in net.state_dict().items()}
    centroids = torch.randn(16, 2)  # K 2 (a, b)
    ckpt = {"state_dict": state, "hyper_parameters": {"net": dict(net.config)}, "vidcolor": {"stride": 8}}
    if old_layout:
        ckpt["centroids"] = centroids
    else:
        state[CENTROIDS_KEY] = centroids
    if preset is not None:
        ckpt["vidcolor"]["preset"] = preset
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(ckpt, path)
    return path


def ship_model(*argv) -> int:
    """scripts/ship_model.py's main, in process."""
    spec = importlib.util.spec_from_file_location("ship_model", ROOT / "scripts" / "ship_model.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.main([str(a) for a in argv])


@pytest.fixture
def stored_ckpt(tmp_path) -> Path:
    """A checkpoint storing cpu_track with window=2 (T 0.05, N 2), written by ship_model.py --preset."""
    src = tiny_checkpoint(tmp_path / "src.ckpt")
    assert ship_model(src, tmp_path / "stored.ckpt", "--preset", "cpu_track", "--preset-overrides", *STORED) == 0
    return tmp_path / "stored.ckpt"


# ---------------------------------------------------------------------------------------------------------------
# storing: ship_model.py --preset, slim_checkpoint, the shipped model
# ---------------------------------------------------------------------------------------------------------------


def test_ship_with_a_preset_round_trips(tmp_path, stored_ckpt):
    raw = torch.load(stored_ckpt, map_location="cpu", weights_only=True)  # plain data: weights_only loads it
    got = stored_preset(raw, stored_ckpt)
    assert got == compose_preset("cpu_track", STORED) and got["name"] == "cpu_track"
    assert got["propagator"]["temperature"] == 0.05 and got["propagator"]["window"] == 2
    assert got["propagator"]["input_size"] == [256, 256] and "_target_" not in got["propagator"]  # no code named
    assert got["overrides"] == STORED
    src = read_checkpoint(tmp_path / "src.ckpt")
    assert all(torch.equal(src["state_dict"][k], raw["state_dict"][k]) for k in src["state_dict"])
    again = slim_checkpoint(stored_ckpt, tmp_path / "again.ckpt")  # a re-slim keeps the preset
    assert stored_preset(read_checkpoint(again)) == got


def test_metadata_only_reship_keeps_the_state_dict(tmp_path):
    old = tiny_checkpoint(tmp_path / "old.ckpt", old_layout=True)
    before = read_checkpoint(old)
    assert ship_model(old, old, "--preset", "cpu_track", "--metadata-only") == 0  # in place
    after = read_checkpoint(old)
    assert list(after["state_dict"]) == list(before["state_dict"]) and torch.equal(
        after["centroids"], before["centroids"]
    )
    assert all(torch.equal(after["state_dict"][k], before["state_dict"][k]) for k in before["state_dict"])
    assert stored_preset(after)["propagator"]["temperature"] == 0.05 and "preset" not in before["vidcolor"]


def test_the_shipped_model_stores_cpu_track():
    from vidcolor.presets import compose_adaptation

    stored = stored_preset(read_checkpoint(SHIPPED), SHIPPED)
    assert stored == compose_preset("cpu_track", [], compose_adaptation("first_mask", ["steps=200"]))
    assert stored["propagator"]["temperature"] == 0.05 and stored["propagator"]["backward"] == "distance"


def test_preset_overrides_need_a_preset_and_an_unknown_preset_is_an_error(tmp_path, capsys):
    src = tiny_checkpoint(tmp_path / "src.ckpt")
    assert ship_model(src, tmp_path / "a.ckpt", "--preset-overrides", "window=2") == 2
    assert ship_model(src, tmp_path / "b.ckpt", "--preset", "nope") == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and "--preset NAME" in lines[0] and "conf/propagator/nope.yaml" in lines[1]
    assert not (tmp_path / "a.ckpt").exists() and not (tmp_path / "b.ckpt").exists()


# ---------------------------------------------------------------------------------------------------------------
# precedence (vidcolor.presets.propagator_config, the one place every command asks)
# ---------------------------------------------------------------------------------------------------------------


def test_stored_preset_is_the_default_and_the_command_line_wins(stored_ckpt):
    cfg = compose("eval", [f"ckpt={stored_ckpt}"])
    assert cfg.propagator.temperature == 0.5  # the config's default: paper
    stored = chosen(cfg, [])
    assert (stored.config["temperature"], stored.config["window"]) == (0.05, 2) and "stored in the model" in stored.why
    explicit = chosen(compose("eval", [f"ckpt={stored_ckpt}", "propagator=paper"]), ["propagator=paper"])
    assert (explicit.config["temperature"], explicit.config["window"]) == (0.5, 3) and explicit.name == "paper"
    keyed = ["propagator.temperature=0.3"]
    on_top = chosen(compose("eval", [f"ckpt={stored_ckpt}", *keyed]), keyed)
    assert (on_top.config["temperature"], on_top.config["window"]) == (0.3, 2)  # the stored preset fills in the rest
    assert "propagator.temperature=0.3 from the command line" in on_top.why
    removed = ["~propagator.input_size"]
    gone = chosen(compose("eval", [f"ckpt={stored_ckpt}", *removed]), removed)
    assert "input_size" not in gone.config and gone.config["window"] == 2


def test_outside_hydra_the_composed_config_may_carry_the_command_line(stored_ckpt):
    over = [f"ckpt={stored_ckpt}", "propagator=paper"]
    carried = compose("eval", overrides=over, return_hydra_config=True)
    assert chosen(carried).config["temperature"] == 0.5  # hydra.overrides.task
    assert chosen(compose("eval", over)).config["temperature"] == 0.05  # none known: stored wins


def test_random_weights_of_a_model_use_its_preset_random_nets_do_not(stored_ckpt):
    same = chosen(compose("eval", [f"ckpt={stored_ckpt}", "random_weights=true"]), [])
    assert same.config["window"] == 2
    for over in (["ckpt=random", *TINY_NET], ["method=identity", f"ckpt={stored_ckpt}"]):
        assert chosen(compose("eval", over), []).config["window"] == 3  # paper: no model file


def test_older_checkpoint_loads_and_uses_the_config_default(tmp_path):
    from vidcolor.checkpoint import load_checkpoint

    old = tiny_checkpoint(tmp_path / "old.ckpt", old_layout=True)
    assert load_checkpoint(old).net.config["dim"] == 8 and stored_preset(read_checkpoint(old)) is None
    evaluated = chosen(compose("eval", [f"ckpt={old}"]), [])
    assert evaluated.config["temperature"] == 0.5 and "the model stores no preset" in evaluated.why
    assert chosen(compose_track(["video=v", f"ckpt={old}"]), []).config["temperature"] == 0.05
    keyed = chosen(compose("eval", [f"ckpt={old}", "propagator.window=5"]), ["propagator.window=5"])
    assert (keyed.config["window"], keyed.config["temperature"]) == (5, 0.5)


def test_track_runs_the_stored_preset(stored_ckpt):
    from vidcolor.cli.track import build_tracker

    tracker = build_tracker(compose_track(["video=v", f"ckpt={stored_ckpt}", "device=cpu"]))
    assert (tracker.propagator.window, tracker.propagator.temperature) == (2, 0.05)  # track's default is N 3


def test_an_export_carries_the_preset(tmp_path, stored_ckpt):
    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.export import MANIFEST, export_embedder, exported_preset

    preset = stored_preset(read_checkpoint(stored_ckpt))
    out = export_embedder(load_checkpoint(stored_ckpt).net, tmp_path / "exp", format="torchscript", preset=preset)
    assert json.loads((out / MANIFEST).read_text())["preset"] == preset and exported_preset(out) == preset
    picked = chosen(compose("eval", [f"ckpt={out}"]), [])
    assert picked.config["window"] == 2 and str(out / MANIFEST) in picked.why


@pytest.mark.parametrize(
    "bad",
    [
        "cpu_track",  # not a dict
        {"name": "x", "propagator": {"window": 2, "not_an_option": 1}},  # unknown key
        {"name": "x", "propagator": {"_target_": "os.system"}},  # a code name
        {"name": "x", "propagator": {"temperature": -1.0}},  # does not build a Propagator
        {"name": "x", "propagator": {"window": torch.zeros(2)}},  # not plain data
    ],
)
def test_malformed_preset_is_an_input_error_naming_the_file(tmp_path, bad):
    path = tiny_checkpoint(tmp_path / "bad.ckpt", preset=bad)
    with pytest.raises(InputError, match=str(path)) as err:
        chosen(compose("eval", [f"ckpt={path}"]), [])
    assert len(str(err.value).splitlines()) == 1


# ---------------------------------------------------------------------------------------------------------------
# end to end: what Hydra says the command line gave (hydra.overrides.task)
# ---------------------------------------------------------------------------------------------------------------

EVAL_QUIET = ["progress=false", "davis.overlays=false", "device=cpu"]


def test_eval_without_propagator_scores_with_the_stored_preset(tmp_path, stored_ckpt, davis_root):  # noqa: F811
    run_dir = tmp_path / "run"
    res = vidcolor("eval", f"ckpt={stored_ckpt}", f"davis.root={davis_root}", *EVAL_QUIET, f"hydra.run.dir={run_dir}")
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert (summary["propagator"]["temperature"], summary["propagator"]["window"]) == (0.05, 2)
    assert summary["preset"].startswith("cpu_track window=2 (stored in the model")
    assert "propagator: cpu_track window=2 (stored in the model" in (run_dir / "evaluate.log").read_text()
    assert 0.0 <= summary["tasks"]["davis"]["J&F-Mean"] <= 1.0


@pytest.mark.parametrize(
    "over, want",
    [
        (["propagator=paper"], (0.5, 3)),  # a group choice wins whole
        (["propagator.temperature=0.3"], (0.3, 2)),  # a key wins, the stored preset fills in the rest
    ],
)
def test_eval_command_line_propagator_wins(tmp_path, stored_ckpt, over, want):
    run_dir = tmp_path / "run"
    res = vidcolor("eval", f"ckpt={stored_ckpt}", "tasks=[]", *over, *EVAL_QUIET, f"hydra.run.dir={run_dir}")
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert (summary["propagator"]["temperature"], summary["propagator"]["window"]) == want
    assert "from the command line" in summary["preset"]


def test_eval_on_a_malformed_preset_is_one_line_exit_2(tmp_path):
    path = tiny_checkpoint(tmp_path / "bad.ckpt", preset={"name": "x", "propagator": {"window": 0}})
    res = vidcolor("eval", f"ckpt={path}", "tasks=[]", *EVAL_QUIET, f"hydra.run.dir={tmp_path / 'run'}")
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr[-2000:]
    assert lines[0].startswith("vidcolor eval: error: ") and str(path) in lines[0] and "preset" in lines[0]
