"""Embedders (vidcolor.embedders, conf/embedder/): the export formats against the eager net on a real clip, the
group's options and the older short keys, an external ResNet-18 (Hugging Face transformers) through
`embedder=module` into DAVIS eval and `track`, and bad inputs as one line, exit 2.

torchvision (0.28.0, the release for torch 2.13.0) cannot serve here: its PyPI wheel is the CUDA build, whose
C extension needs libtorch_cuda.so, and `import torchvision` fails on the CPU torch ("operator torchvision::nms
does not exist"); timm imports torchvision. transformers' ResNet-18 is pure torch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "assets" / "sample" / "davis"  # 2 real DAVIS val sequences, 24 frames each
CLIP = SAMPLE / "JPEGImages" / "480p" / "dog"
FIRST_MASK = SAMPLE / "Annotations" / "480p" / "dog" / "00000.png"
SHIPPED = ROOT / "assets" / "models" / "cpu_track" / "model.ckpt"
VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))
# ResNet-18 (He et al.) as transformers builds it (microsoft/resnet-18's architecture), cut after stage 2: stride 8
RESNET18_STRIDE8 = "embedder.layers=[embedder,encoder.stages.0,encoder.stages.1]"


def vidcolor(*args) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.run([VIDCOLOR, *map(str, args)], capture_output=True, text=True, env=env, timeout=300)


def at_root(name: str, overrides: list[str]):
    """`vidcolor.config.compose` with the checkout as paths.root_dir."""
    from vidcolor.config import compose

    return compose(name, overrides=[f"paths.root_dir={ROOT}", *overrides])


def real_clip(num_frames: int, size_hw=(256, 256)) -> torch.Tensor:
    """The bundled DAVIS dog clip as the net sees it: ``1 T 1 H W`` gray in [-1, 1]."""
    from vidcolor.inference import network_input
    from vidcolor.io.video import read_video

    frames, _ = read_video(CLIP)
    gray, _ = network_input(frames[:num_frames], size_hw)  # T 1 H W
    return gray[None]


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """The shipped model exported as TorchScript and as ONNX: {format: folder}."""
    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.export import export_embedder

    net = load_checkpoint(SHIPPED).net
    base = tmp_path_factory.mktemp("exports")
    return {f: export_embedder(net, base / f, source=str(SHIPPED), format=f) for f in ("torchscript", "onnx")}


@pytest.fixture(scope="module")
def resnet18_dir(tmp_path_factory):
    """A ResNet-18 saved as a user's local pretrained folder (config.json + model.safetensors; random weights)."""
    transformers = pytest.importorskip("transformers")
    torch.manual_seed(0)
    config = transformers.ResNetConfig(
        depths=[2, 2, 2, 2], hidden_sizes=[64, 128, 256, 512], layer_type="basic", embedding_size=64
    )
    model = transformers.ResNetModel(config)
    assert sum(p.numel() for p in model.parameters()) == 11_176_512  # ResNet-18 without fc
    out = tmp_path_factory.mktemp("resnet18")
    model.save_pretrained(out)
    return out


def resnet18_module(path) -> list[str]:
    return [
        "embedder=module",
        "embedder.net._target_=transformers.ResNetModel.from_pretrained",
        f"+embedder.net.pretrained_model_name_or_path={path}",
        RESNET18_STRIDE8,
    ]


# ---------------------------------------------------------------------------------------------------------------
# export: TorchScript and ONNX against the eager net
# ---------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_export_parity_on_a_real_clip(exports, fmt):
    """Exported (TorchScript via torch.jit, ONNX via onnxruntime) vs eager embeddings on the real clip, at the
    export's example size and at 480p as read with another T: max |difference| <= 1e-4."""
    from vidcolor.checkpoint import load_checkpoint
    from vidcolor.export import load_exported, parity

    pytest.importorskip("onnxruntime")
    net = load_checkpoint(SHIPPED).net
    exported = load_exported(exports[fmt])
    assert exported.manifest["format"] == fmt and exported.stride == 8
    for gray in (real_clip(4), real_clip(3, None)):  # 1 T 1 H W
        assert parity(net, exported, gray) <= 1e-4


def test_lab_stride_4_net_exports_with_its_input_declared(tmp_path):
    """A net trained with model.net.input=lab, stride 4 exports with manifest input "lab" and stride 4; the loaded
    export declares both to inference and gives the eager embeddings on the real clip's Lab input."""
    from vidcolor.export import export_embedder, load_exported, parity
    from vidcolor.inference import embedder_input, input_kind, stride
    from vidcolor.io.video import read_video
    from vidcolor.model.embed import EmbeddingNet

    torch.manual_seed(0)
    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8, temporal=False, stride=4, input="lab").eval()
    exported = load_exported(export_embedder(net, tmp_path / "ts", source="test", format="torchscript"))
    assert exported.manifest["input"] == "lab" and input_kind(exported) == "lab" and stride(exported) == 4
    frames, _ = read_video(CLIP)
    x, grid = embedder_input(exported, frames[:3], (64, 64))  # T 3 H W
    assert x.shape == (3, 3, 64, 64) and grid == (16, 16)
    assert parity(net, exported, x[None]) <= 1e-5


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_export_cli_prints_parity(tmp_path, fmt):
    res = vidcolor(
        "export",
        f"format={fmt}",
        f"out={tmp_path / 'exp'}",
        f"parity_video={CLIP}",
        f"hydra.run.dir={tmp_path / 'run'}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    figure = float(res.stdout.split("max |exported - eager| = ")[1].split()[0])
    assert figure <= 1e-4 and f"format={fmt}" in res.stdout
    suffix = {"torchscript": "pt", "onnx": "onnx"}[fmt]
    assert sorted(p.name for p in (tmp_path / "exp").iterdir()) == sorted(
        [f"backbone.{suffix}", f"head.{suffix}", "embedder.json"]
    )


@pytest.mark.parametrize("fmt", ["torchscript", "onnx"])
def test_exported_tracks_as_the_checkpoint(exports, fmt):
    """`embedder=<fmt>` through the shared tracker gives the checkpoint's masks on 8 real frames."""
    from hydra.utils import instantiate

    from vidcolor import embedders
    from vidcolor.io.images import read_label_png
    from vidcolor.io.video import read_video
    from vidcolor.tasks.segments import PointerSegmentTracker

    frames, _ = read_video(CLIP)
    mask = read_label_png(FIRST_MASK)
    masks = {}
    for name, ov in (("ckpt", []), (fmt, [f"embedder={fmt}", f"embedder.path={exports[fmt]}"])):
        cfg = at_root("track", ["video=v", *ov])
        embedder = embedders.from_config(cfg).net
        masks[name] = PointerSegmentTracker(embedder, instantiate(cfg.propagator))(frames[:8], mask)
    assert (masks[fmt] == masks["ckpt"]).mean() >= 0.9999


# ---------------------------------------------------------------------------------------------------------------
# the group and the short keys
# ---------------------------------------------------------------------------------------------------------------


def test_short_keys_map_onto_the_group(exports):
    from vidcolor import embedders

    spec = embedders.resolve(at_root("eval", []))
    assert spec["kind"] == "vidcolor" and Path(spec["ckpt"]) == SHIPPED
    assert embedders.resolve(at_root("eval", ["ckpt=random", "+net.dim=8", "random_seed=3"])) == {
        "kind": "random",
        "ckpt": None,
        "seed": 3,
        "net": {"dim": 8},
    }
    assert embedders.resolve(at_root("eval", ["random_weights=true"]))["ckpt"] == str(SHIPPED)
    assert embedders.resolve(at_root("track", [f"ckpt={exports['onnx']}"])) == {
        "kind": "onnx",
        "path": str(exports["onnx"]),
    }
    # the same nets as the group's own options
    a, _, _, _ = embedders.from_config(
        at_root("eval", ["ckpt=random", "+net.dim=8", "+net.backbone_channels=16", "+net.head_channels=16"])
    )
    b, _, _, _ = embedders.from_config(
        at_root("eval", ["embedder=random", "+net.dim=8", "+net.backbone_channels=16", "+net.head_channels=16"])
    )
    assert all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))
    c, cent_c, _, _ = embedders.from_config(at_root("eval", ["random_weights=true"]))
    d, cent_d, _, _ = embedders.from_config(at_root("eval", ["embedder=random", f"embedder.ckpt={SHIPPED}"]))
    assert all(torch.equal(x, y) for x, y in zip(c.state_dict().values(), d.state_dict().values()))
    assert cent_c is not None and torch.equal(torch.as_tensor(cent_c), torch.as_tensor(cent_d))


def test_rgb_input_is_normalised_as_declared():
    from vidcolor.embedders import FrameEmbedder
    from vidcolor.inference import embedder_input

    frames = np.random.default_rng(0).integers(0, 256, (2, 16, 24, 3), dtype=np.uint8)
    emb = FrameEmbedder(torch.nn.AvgPool2d(8, ceil_mode=True), "rgb", (0.5, 0.4, 0.3), (0.2, 0.25, 0.5), 8)
    x, grid = embedder_input(emb, frames)
    assert x.shape == (2, 3, 16, 24) and grid == (2, 3)
    expect = (frames[..., 1].astype(np.float32) / 255 - 0.4) / 0.25
    assert np.allclose(x[:, 1].numpy(), expect, atol=1e-6)
    assert emb.embed_frames(x).shape == (2, 3, 2, 3)
    gray, _ = embedder_input(object(), frames)  # nothing declared: gray, as trained
    assert gray.shape == (2, 1, 16, 24) and float(gray.min()) >= -1 and float(gray.max()) <= 1


def test_own_single_file_exports_are_frame_embedders(tmp_path):
    """Your own 2D frame net as one TorchScript / ONNX file, declared in the config (input rgb, stride 4)."""
    from vidcolor import embedders

    pytest.importorskip("onnxruntime")
    net = torch.nn.Sequential(
        torch.nn.Conv2d(3, 8, 3, stride=2, padding=1), torch.nn.ReLU(), torch.nn.Conv2d(8, 8, 3, stride=2, padding=1)
    ).eval()
    x = torch.rand(2, 3, 32, 40)
    torch.jit.save(torch.jit.trace(net, (x,)), str(tmp_path / "own.pt"))
    torch.onnx.export(
        net,
        (x,),
        str(tmp_path / "own.onnx"),
        dynamo=False,
        input_names=["x"],
        dynamic_axes={"x": {0: "N", 2: "H", 3: "W"}},
    )
    with torch.no_grad():
        y = net(torch.rand(1, 3, 48, 56))
    for kind, file in (("torchscript", "own.pt"), ("onnx", "own.onnx")):
        emb, _, _, _ = embedders.from_config(
            at_root(
                "track",
                [f"embedder={kind}", f"embedder.path={tmp_path / file}", "embedder.input=rgb", "embedder.stride=4"],
            )
        )
        assert emb.input_kind == "rgb" and emb.stride == 4
        z = torch.rand(1, 3, 48, 56)
        with torch.no_grad():
            assert torch.allclose(emb.embed_frames(z), net(z), atol=1e-5) and y.shape == (1, 8, 12, 14)


# ---------------------------------------------------------------------------------------------------------------
# an external architecture: ResNet-18 through embedder=module
# ---------------------------------------------------------------------------------------------------------------


def test_resnet18_module_eval_and_track(tmp_path, resnet18_dir):
    """A ResNet-18 (transformers, from a local folder, nothing downloaded), cut to its stride-8 map, fed RGB with
    ImageNet statistics, through the same propagator, preset and scorer: DAVIS eval on the bundled sample and
    `track` on one of its clips."""
    module = resnet18_module(resnet18_dir)
    res = vidcolor(
        "eval",
        *module,
        f"davis.root={SAMPLE}",
        "davis.overlays=false",
        "progress=false",
        "device=cpu",
        "name=resnet18",
        f"hydra.run.dir={tmp_path / 'eval'}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert summary["embedder"].startswith("module transformers.ResNetModel")
    assert 0.0 < summary["tasks"]["davis"]["J&F-Mean"] <= 1.0
    res = vidcolor(
        "track",
        *module,
        f"video={CLIP}",
        f"mask={FIRST_MASK}",
        "max_frames=6",
        "device=cpu",
        f"out={tmp_path / 'track'}",
        f"hydra.run.dir={tmp_path / 'run'}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    from vidcolor.io.images import read_label_png

    masks = sorted((tmp_path / "track" / "masks").glob("*.png"))
    assert len(masks) == 6 and read_label_png(masks[-1]).any()


def test_resnet18_module_in_process_matches_its_own_features(resnet18_dir):
    """The embedder is the truncated network itself: its embeddings are the library's stage-2 hidden state."""
    transformers = pytest.importorskip("transformers")
    from vidcolor import embedders
    from vidcolor.inference import embedder_input

    emb, centroids, _, _ = embedders.from_config(at_root("track", resnet18_module(resnet18_dir)))
    assert centroids is None and emb.input_kind == "rgb" and emb.stride == 8
    frames = np.random.default_rng(0).integers(0, 256, (2, 64, 80, 3), dtype=np.uint8)
    x, grid = embedder_input(emb, frames)  # T 3 H W
    ref = transformers.ResNetModel.from_pretrained(resnet18_dir).eval()
    with torch.no_grad():
        got = emb.embed_frames(x)
        want = ref(x, output_hidden_states=True).hidden_states[2]  # after stage 2: stride 8
    assert got.shape == (2, 128, *grid) and torch.equal(got, want)


def test_module_weights_file_loads_strictly(tmp_path):
    from vidcolor.embedders import load_weights
    from vidcolor.errors import CheckpointError, InputError

    net = torch.nn.Conv2d(3, 4, 3)
    torch.save(net.state_dict(), tmp_path / "w.pt")
    other = torch.nn.Conv2d(3, 4, 3)
    load_weights(other, tmp_path / "w.pt")
    assert torch.equal(other.weight, net.weight)
    with pytest.raises(CheckpointError, match="does not fit"):
        load_weights(torch.nn.Conv2d(3, 5, 3), tmp_path / "w.pt")
    with pytest.raises(InputError, match="no such weights file"):
        load_weights(other, tmp_path / "missing.pt")


# ---------------------------------------------------------------------------------------------------------------
# bad inputs: one line, exit 2
# ---------------------------------------------------------------------------------------------------------------


def _bad_cases(tmp_path, exports):
    garbage = tmp_path / "garbage.onnx"
    garbage.write_bytes(b"this is not an onnx model\n" * 40)
    not_onnx_dir = tmp_path / "not_onnx"
    not_onnx_dir.mkdir()
    (not_onnx_dir / "embedder.json").write_text(json.dumps({"format": "onnx", "input": "gray", "stride": 8}))
    for part in ("backbone", "head"):
        (not_onnx_dir / f"{part}.onnx").write_bytes(b"\x00garbage" * 50)
    module = ["embedder=module", "embedder.net._target_=torch.nn.Identity"]
    return {
        "missing_export": (["embedder=onnx", f"embedder.path={tmp_path / 'nothere'}"], tmp_path / "nothere"),
        "onnx_not_onnx_file": (["embedder=onnx", f"embedder.path={garbage}"], garbage),
        "onnx_export_not_onnx": (["embedder=onnx", f"embedder.path={not_onnx_dir}"], not_onnx_dir),
        "wrong_format": (["embedder=torchscript", f"embedder.path={exports['onnx']}"], "embedder=onnx"),
        "wrong_input_kind": ([*module, "embedder.input=bgr"], "embedder.input='bgr'"),
        "gray_into_rgb_net": (
            [
                "embedder=module",
                "embedder.net._target_=torch.nn.Conv2d",
                "+embedder.net.in_channels=3",
                "+embedder.net.out_channels=4",
                "+embedder.net.kernel_size=8",
                "+embedder.net.stride=8",
                "embedder.input=gray",
            ],
            "torch.nn.Conv2d failed on gray frames",
        ),
        "returns_a_vector": (["embedder=module", "embedder.net._target_=torch.nn.Flatten"], "not a feature map"),
        "wrong_stride": ([*module, "embedder.stride=8"], "not a feature map"),
        "missing_weights": ([*module, f"embedder.weights={tmp_path / 'none.pt'}"], tmp_path / "none.pt"),
        "no_such_target": (["embedder=module", "embedder.net._target_=no.such.network"], "no.such.network"),
        "no_target": (["embedder=module"], "embedder.net._target_"),
    }


BAD = [
    "missing_export",
    "onnx_not_onnx_file",
    "onnx_export_not_onnx",
    "wrong_format",
    "wrong_input_kind",
    "gray_into_rgb_net",
    "returns_a_vector",
    "wrong_stride",
    "missing_weights",
    "no_such_target",
    "no_target",
]
BAD_CLI = ["missing_export", "onnx_not_onnx_file", "returns_a_vector"]  # also end to end through `track`


@pytest.mark.parametrize("case", BAD)
def test_bad_embedder_is_one_error_line(tmp_path, exports, case):
    """Each bad embedder is a VidcolorError of one line naming what is wrong, raised while the embedder is built
    (before any video is read)."""
    from vidcolor import embedders
    from vidcolor.errors import VidcolorError

    overrides, named = _bad_cases(tmp_path, exports)[case]
    with pytest.raises(VidcolorError) as err:
        embedders.from_config(at_root("track", overrides))
    assert "\n" not in str(err.value) and str(named) in str(err.value), str(err.value)


@pytest.mark.parametrize("case", BAD_CLI)
def test_bad_embedder_cli_is_one_line_exit_2(tmp_path, exports, case):
    overrides, named = _bad_cases(tmp_path, exports)[case]
    res = vidcolor(
        "track",
        *overrides,
        f"video={CLIP}",
        f"mask={FIRST_MASK}",
        "max_frames=3",
        "device=cpu",
        f"out={tmp_path / 'out'}",
        f"hydra.run.dir={tmp_path / 'run'}",
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr[-2000:]
    assert lines[0].startswith("vidcolor track: error: ") and str(named) in lines[0], lines[0]
    assert "Traceback" not in res.stdout + res.stderr


def test_colorize_refuses_an_rgb_embedder(tmp_path):
    res = vidcolor(
        "colorize",
        f"video={CLIP}",
        "embedder=module",
        "embedder.net._target_=torch.nn.AvgPool2d",
        "+embedder.net.kernel_size=8",
        "+embedder.net.ceil_mode=true",
        "max_frames=3",
        "device=cpu",
        f"out={tmp_path / 'c'}",
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "rgb" in lines[0], res.stderr[-2000:]
