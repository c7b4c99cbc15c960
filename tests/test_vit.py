"""embedder=vit: transformers ViTs (ViTModel, Dinov2Model, Dinov2 with registers) from a local folder as 2D embedders
of patch tokens; tiny random-init models saved to tmp_path (nothing is downloaded)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

transformers = pytest.importorskip("transformers")

from vidcolor.embedders import IMAGENET_MEAN, IMAGENET_STD, VitEmbedder, build  # noqa: E402
from vidcolor.errors import InputError  # noqa: E402

VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))
SMALL = dict(hidden_size=32, num_hidden_layers=2, num_attention_heads=2)


def save_vit(folder: Path, kind: str = "vit", seed: int = 0) -> Path:
    """A tiny random-init transformers model saved with save_pretrained: vit (ViTModel, patch 8), dinov2 (patch 14)
    or dinov2_reg (patch 14, 4 register tokens)."""
    torch.manual_seed(seed)
    if kind == "vit":
        model = transformers.ViTModel(
            transformers.ViTConfig(**SMALL, intermediate_size=64, patch_size=8, image_size=32), add_pooling_layer=False
        )
    elif kind == "dinov2":
        model = transformers.Dinov2Model(transformers.Dinov2Config(**SMALL, mlp_ratio=2, patch_size=14, image_size=56))
    else:
        model = transformers.Dinov2WithRegistersModel(
            transformers.Dinov2WithRegistersConfig(
                **SMALL, mlp_ratio=2, patch_size=14, image_size=56, num_register_tokens=4
            )
        )
    model.save_pretrained(folder)
    return folder


@pytest.fixture(scope="module")
def vit_dir(tmp_path_factory) -> Path:
    return save_vit(tmp_path_factory.mktemp("models") / "vit_s8_tiny")


@pytest.mark.parametrize("kind,patch,prefix", [("vit", 8, 1), ("dinov2", 14, 1), ("dinov2_reg", 14, 5)])
def test_patch_tokens_of_the_last_layer_as_a_grid(tmp_path, kind, patch, prefix):
    """The grid is ceil(H / p) x ceil(W / p) (frames padded to it), CLS and registers dropped, positions row-major:
    the model's own last_hidden_state on the padded frame, reshaped."""
    emb = build({"kind": "vit", "path": str(save_vit(tmp_path / kind, kind))}).net
    assert isinstance(emb, VitEmbedder) and emb.stride == patch and emb.prefix == prefix
    assert emb.input_kind == "rgb" and (emb.input_mean, emb.input_std) == (IMAGENET_MEAN, IMAGENET_STD)
    x = torch.randn(2, 3, 3 * patch, 5 * patch - 3)  # W not a multiple of the patch
    with torch.no_grad():
        got = emb.embed_frames(x)
        padded = torch.nn.functional.pad(x, (0, 3, 0, 0), mode="replicate")
        kwargs = {"interpolate_pos_encoding": True} if kind == "vit" else {}
        tokens = emb.model(pixel_values=padded, **kwargs).last_hidden_state  # N 1+R+hw D
    assert got.shape == (2, 32, 3, 5)
    torch.testing.assert_close(got, tokens[:, prefix:].transpose(1, 2).reshape(2, 32, 3, 5))


def test_a_chosen_layer_with_or_without_the_final_norm(vit_dir):
    x = torch.randn(1, 3, 16, 24)
    first = build({"kind": "vit", "path": str(vit_dir), "layer": 1}).net
    raw = build({"kind": "vit", "path": str(vit_dir), "layer": 1, "norm": False}).net
    last = build({"kind": "vit", "path": str(vit_dir), "layer": -1}).net
    with torch.no_grad():
        hidden = first.model(pixel_values=x, interpolate_pos_encoding=True, output_hidden_states=True).hidden_states
        torch.testing.assert_close(raw.embed_frames(x), hidden[1][:, 1:].transpose(1, 2).reshape(1, 32, 2, 3))
        torch.testing.assert_close(
            first.embed_frames(x), first.model.layernorm(hidden[1])[:, 1:].transpose(1, 2).reshape(1, 32, 2, 3)
        )
        assert not torch.allclose(first.embed_frames(x), last.embed_frames(x))
    with pytest.raises(InputError, match="not a layer"):
        build({"kind": "vit", "path": str(vit_dir), "layer": 3})


def test_random_init_reads_only_the_config_and_is_seeded(tmp_path, vit_dir):
    only_config = tmp_path / "config_only"
    only_config.mkdir()
    (only_config / "config.json").write_text((vit_dir / "config.json").read_text())
    a = build({"kind": "vit", "path": str(only_config), "random_init": True, "seed": 1}).net
    b = build({"kind": "vit", "path": str(only_config), "random_init": True, "seed": 1}).net
    c = build({"kind": "vit", "path": str(only_config), "random_init": True, "seed": 2}).net
    x = torch.randn(1, 3, 16, 16)
    with torch.no_grad():
        assert torch.equal(a.embed_frames(x), b.embed_frames(x)) and not torch.equal(
            a.embed_frames(x), c.embed_frames(x)
        )


def test_bad_folders_are_one_line_errors(tmp_path):
    for spec, message in [
        ({"kind": "vit"}, "needs embedder.path"),
        ({"kind": "vit", "path": str(tmp_path / "none")}, "no config.json"),
        ({"kind": "vit", "path": str(tmp_path)}, "no config.json"),
    ]:
        with pytest.raises(InputError, match=message) as err:
            build(spec)
        assert "\n" not in str(err.value)
    (tmp_path / "config.json").write_text(json.dumps({"model_type": "vit", "patch_size": 8}))
    with pytest.raises(InputError, match="could not load") as err:  # config without weights
        build({"kind": "vit", "path": str(tmp_path)})
    assert "\n" not in str(err.value)


def test_the_api_tracks_segments_and_points_with_a_vit(vit_dir):
    import vidcolor

    model = vidcolor.load(
        embedder={"kind": "vit", "path": str(vit_dir)}, propagator={"input_size": None, "window": 2}, device="cpu"
    )
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (4, 40, 56, 3), dtype=np.uint8)
    first = np.zeros((40, 56), np.uint8)
    first[8:24, 16:40] = 1
    masks = model.track(frames, first)
    assert masks.shape == (4, 40, 56) and set(np.unique(masks)) <= {0, 1}
    assert model.embed(frames).shape == (4, 32, 5, 7)
    tracks = model.track_points(frames, [[20.0, 12.0], [30.0, 30.0]])
    assert tracks.xy.shape == (4, 2, 2)
    dino = model.track(frames, first, propagator="dino")
    assert dino.shape == (4, 40, 56)


def test_eval_with_a_vit_folder_and_the_dino_preset(tmp_path, vit_dir, davis_root):
    """`vidcolor eval embedder=vit embedder.path=DIR propagator=dino` on one DAVIS sequence (a smaller input side
    than DINO's 480 keeps it quick)."""
    run_dir = tmp_path / "run"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    res = subprocess.run(
        [
            VIDCOLOR,
            "eval",
            "embedder=vit",
            f"embedder.path={vit_dir}",
            "propagator=dino",
            "propagator.input_short_side=64",
            "propagator.input_multiple=16",
            "device=cpu",
            f"davis.root={davis_root}",
            "davis.sequences=[blackswan]",
            "progress=false",
            "davis.overlays=false",
            f"hydra.run.dir={run_dir}",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert 0.0 <= summary["tasks"]["davis"]["J&F-Mean"] <= 1.0
    assert "propagator: dino" in res.stdout + res.stderr


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_a_traced_or_onnx_vit_loads_as_a_single_file_embedder(tmp_path, vit_dir, fmt):
    """Export of a ViT: `vidcolor export` writes vidcolor nets only; a VitEmbedder traced to TorchScript or exported
    to ONNX (dynamic N, H, W) loads as your own single-file 2D network (embedder=torchscript|onnx, input=rgb,
    stride = the patch) and gives the eager features, also at another frame size than the one exported."""
    import warnings

    if fmt == "onnx":
        pytest.importorskip("onnxruntime")
    eager = build({"kind": "vit", "path": str(vit_dir)}).net
    x, y = torch.randn(1, 3, 40, 56), torch.randn(2, 3, 48, 64)
    path = tmp_path / ("vit.pt" if fmt == "torchscript" else "vit.onnx")
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if fmt == "torchscript":
            torch.jit.trace(eager, x, check_trace=False).save(str(path))
        else:
            torch.onnx.export(
                eager, (x,), str(path), dynamo=False, input_names=["x"], dynamic_axes={"x": {0: "n", 2: "h", 3: "w"}}
            )
    loaded = build({"kind": fmt, "path": str(path), "input": "rgb", "stride": 8}).net
    with torch.no_grad():
        for frames in (x, y):
            torch.testing.assert_close(loaded.embed_frames(frames), eager.embed_frames(frames), rtol=1e-4, atol=1e-4)
