"""The published protocols as presets of the one propagator, held against plain-torch transcriptions of their own
loops (`vidcolor.propagate_reference`): DINO's eval_video_segmentation.py (`propagator=dino`) and CRW's test.py
(`propagator=crw` with its two padding / radius rules switched on). Random features, small grids: equal labels."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from vidcolor import propagate_reference as ref
from vidcolor.errors import InputError
from vidcolor.inference import propagator_input
from vidcolor.propagate import Propagator, first_argmax, grid_to_image, nearest_resize, propagate_video
from vidcolor.tasks.segments import PointerSegmentTracker, minmax_channels, probs_to_mask

CONF = Path(__file__).resolve().parents[1] / "conf" / "propagator"


def preset(name: str, **overrides) -> Propagator:
    values = {
        k: v
        for k, v in yaml.safe_load((CONF / f"{name}.yaml").read_text()).items()
        if k not in ("_target_", "defaults")
    }
    return Propagator(**{**values, **overrides})


class TableEmbedder:
    """A 2D embedder that returns stored features: frame t's network input is the constant t."""

    def __init__(self, feats):
        self.feats = feats  # T D h w

    def embed_frames(self, x):
        return self.feats[int(x[0, 0, 0, 0])][None]  # 1 D h w


def frame_indices(T: int) -> torch.Tensor:
    return torch.arange(T, dtype=torch.float32).view(T, 1, 1, 1).expand(T, 1, 2, 2)  # T 1 2 2


def random_case(T=14, D=16, h=11, w=13, K=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    feats = torch.randn(T, D, h, w, generator=g)  # T D h w
    ids = torch.zeros(h, w, dtype=torch.long)
    ids[2:6, 3:8], ids[6:10, 7:12] = 1, K - 1  # two blocks on the grid
    labels0 = torch.nn.functional.one_hot(ids, K).permute(2, 0, 1).float()  # K h w
    return feats, labels0


# ---- DINO -----------------------------------------------------------------------------------------------------


def test_dino_preset_has_every_rule_of_the_script():
    p = preset("dino")
    assert (p.window, p.keep_first, p.temperature, p.topk, p.radius, p.radius_shape, p.radius_first, p.normalize) == (
        7,
        True,
        0.1,
        5,
        12,
        "square",
        True,
        True,
    )
    assert (p.input_short_side, p.input_multiple, p.input_interpolation) == (480, 64, "linear")
    assert (p.labels_down, p.labels_up, p.minmax, p.topk_ties) == ("nearest", "stride", True, True)
    assert p.context(20) == [0] + list(range(13, 20)) and p.plan(20).num_global == 0
    for hw in [(480, 854), (854, 480), (1080, 1920), (480, 480), (360, 640), (481, 853)]:
        assert p.input_hw(hw) == ref.dino_size(hw)


@pytest.mark.parametrize("radius", [3, 12])
def test_dino_preset_equals_dino_loop_on_random_features(radius):
    """propagator=dino vs the transcription of DINO's loop, the same random features: the same soft maps and the
    same masks at the frame size (0 pixels differ)."""
    feats, labels0 = random_case()
    T = feats.shape[0]
    p = preset("dino", radius=radius)
    ours = list(propagate_video(TableEmbedder(feats), frame_indices(T), labels0, p))[1:]
    theirs = list(ref.dino_loop(feats, labels0, size=radius))
    assert len(ours) == len(theirs) == T - 1
    for a, b in zip(ours, theirs):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    frame_hw = (93, 110)  # up by 8 -> 88 x 104, then nearest
    for a, b in zip(ours, theirs):
        got = probs_to_mask(a, frame_hw, p, stride=8).numpy().astype(np.uint8)
        assert np.array_equal(got, ref.dino_mask(b, 8, frame_hw))


def test_dino_preset_in_float64_equals_dino_loop_in_float64():
    """Double-precision features and labels stay double through the propagation and the output rule
    (scripts/check_dino_davis.py --dtype float64: the rules without float32's rounding), equal to the script's."""
    feats, labels0 = random_case(T=8, seed=6)
    feats, labels0 = feats.double(), labels0.double()
    p = preset("dino", radius=3)
    ours = list(propagate_video(TableEmbedder(feats), frame_indices(8), labels0, p))[1:]
    theirs = list(ref.dino_loop(feats, labels0, size=3))
    assert all(a.dtype == torch.float64 for a in ours)
    for a, b in zip(ours, theirs):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-12)
        got = probs_to_mask(a, (93, 110), p, stride=8).numpy().astype(np.uint8)
        assert np.array_equal(got, ref.dino_mask(b, 8, (93, 110)))


def test_dino_keeps_every_tie_at_the_kth_value_as_the_script():
    """Exactly tied logits (frames whose features are copies: every logit of one is another's) are all kept, as
    DINO's ``aff[aff < kth] = 0`` keeps them; the local path equals the dense reference there too."""
    feats, labels0 = random_case(T=10, seed=4)
    feats[2], feats[4] = feats[1], feats[3]  # copies: ties at every k-th
    T = feats.shape[0]
    p = preset("dino", radius=3)
    ours = list(propagate_video(TableEmbedder(feats), frame_indices(T), labels0, p))[1:]
    theirs = list(ref.dino_loop(feats, labels0, size=3))
    for a, b in zip(ours, theirs):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    untied = list(
        propagate_video(TableEmbedder(feats), frame_indices(T), labels0, preset("dino", radius=3, topk_ties=False))
    )[1:]
    assert not all(torch.allclose(a, b, atol=1e-4) for a, b in zip(untied, theirs))
    g = torch.Generator().manual_seed(5)
    ctx = torch.randn(3, 8, 9, 11, generator=g)
    ctx[1] = ctx[0]
    lab, tgt = torch.rand(3, 4, 9, 11, generator=g), torch.randn(8, 9, 11, generator=g)
    for kwargs in (dict(radius=2), dict()):
        q = Propagator(topk=3, topk_ties=True, temperature=0.1, **kwargs)
        dense = Propagator(**{**q.__dict__, "dense": True})
        torch.testing.assert_close(q.step(ctx, lab, tgt), dense.step(ctx, lab, tgt), rtol=1e-5, atol=1e-6)


def test_dino_tracker_equals_the_script_end_to_end_on_random_frames():
    """Frames -> masks through PointerSegmentTracker (input resize, first mask by nearest, propagation, output rule)
    against the transcription fed the same features; the network input against read_frame's."""
    rng = np.random.default_rng(0)
    T, H, W = 11, 90, 130
    frames = rng.integers(0, 256, (T, H, W, 3), dtype=np.uint8)
    mask = np.zeros((H, W), np.uint8)
    mask[10:50, 20:70], mask[40:85, 60:120] = 1, 2
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(3, 12, kernel_size=8, stride=8).eval()
    from vidcolor.embedders import FrameEmbedder

    emb = FrameEmbedder(conv, "rgb", stride=8)
    p = preset("dino", input_short_side=80, input_multiple=16, radius=3)  # 80 x 112 -> a 10 x 14 grid
    got = PointerSegmentTracker(emb, p)(frames, mask)

    x, grid = propagator_input(emb, frames, p)  # T 3 80 112
    assert grid == (10, 14)
    read = torch.stack([ref.dino_frame_input(f, 80, 16) for f in frames])
    torch.testing.assert_close(x, read, rtol=0, atol=1e-5)
    with torch.no_grad():
        feats = emb.embed_frames(x)  # T D h w
    segs = ref.dino_loop(feats, ref.dino_first_labels(mask, grid), size=3)
    want = [mask] + [ref.dino_mask(s, 8, (H, W)) for s in segs]
    assert np.array_equal(got, np.stack(want))


def test_minmax_and_the_arg_max_follow_norm_mask_and_torch_max():
    """Channels as DINO's norm_mask leaves them: all-zero untouched, a constant positive one (0/0 there) wins."""
    seg = torch.rand(4, 5, 6)
    seg[1] = 0.0
    got = probs_to_mask(seg, (40, 48), preset("dino"), stride=8).numpy()
    assert np.array_equal(got, ref.dino_mask(seg.clone(), 8, (40, 48)))
    seg[2] = 0.5  # constant: NaN in DINO, picked
    got = probs_to_mask(seg, (43, 50), preset("dino"), stride=8).numpy()
    assert np.array_equal(got, ref.dino_mask(seg.clone(), 8, (43, 50))) and (got == 2).all()
    assert torch.equal(minmax_channels(torch.zeros(2, 3, 3)), torch.zeros(2, 3, 3))


def test_nearest_resize_is_pils():
    from PIL import Image

    ids = torch.from_numpy(np.random.default_rng(1).integers(0, 7, (37, 61), dtype=np.uint8))
    for size in [(60, 104), (5, 9), (37, 61), (480, 854), (11, 200)]:
        want = np.asarray(Image.fromarray(ids.numpy()).resize(size[::-1], 0))
        assert np.array_equal(nearest_resize(ids, size).numpy(), want)


def test_the_new_options_default_to_what_the_presets_did():
    p = Propagator()
    assert (p.pad_first, p.input_short_side, p.input_multiple, p.input_interpolation) == (False, None, 1, "area")
    assert (p.labels_down, p.labels_up, p.minmax, p.topk_ties) == ("area", "image", False, False)
    assert p.input_hw((480, 854)) is None and Propagator(input_size=[256, 256]).input_hw((480, 854)) == (256, 256)
    probs = torch.rand(3, 6, 7)
    assert torch.equal(probs_to_mask(probs, (45, 53), p), first_argmax(grid_to_image(probs, (45, 53))))


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(input_interpolation="cubic"),
        dict(labels_up="pixels"),
        dict(labels_down="max"),
        dict(input_short_side=4),
        dict(input_multiple=0),
        dict(input_short_side=480, input_size=[256, 256]),
    ],
)
def test_bad_protocol_options_are_user_errors(kwargs):
    with pytest.raises(InputError, match="propagator config"):
        Propagator(**kwargs)


# ---- CRW ------------------------------------------------------------------------------------------------------


def test_crw_preset_with_its_padding_and_open_disc_equals_crw_loop():
    """propagator=crw + pad_first + radius_shape=disc_open (CRW's own two rules) vs the transcription of test.py:
    the same soft maps (before and after the window fills) and the same masks (cv2 bilinear + arg-max)."""
    feats, labels0 = random_case(T=25, D=16, h=10, w=12, K=3, seed=2)
    T = feats.shape[0]
    p = preset("crw", pad_first=True, radius_shape="disc_open", radius=4)
    assert p.context(3) == [0] * 19 + [1, 2] and p.plan(3).num_global == 1
    ours = list(propagate_video(TableEmbedder(feats), frame_indices(T), labels0, p))[1:]
    theirs = list(ref.crw_loop(feats, labels0, n_context=20, topk=10, radius=4, temperature=0.05))
    for a, b in zip(ours, theirs):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
    for a, b in zip(ours, theirs):  # 8 x the grid: cv2 = our bilinear
        got = first_argmax(grid_to_image(a, (80, 96))).numpy().astype(np.uint8)
        assert np.array_equal(got, ref.crw_mask(b, (80, 96)))


def test_crw_preset_as_shipped_differs_from_crw_only_by_its_documented_rules():
    """Without the two options the preset keeps its own (unpadded context, closed disc): other labels early on."""
    feats, labels0 = random_case(T=6, D=16, h=10, w=12, K=3, seed=3)
    p = preset("crw", radius=4)
    assert p.context(3) == [0, 1, 2] and not p.pad_first and p.radius_shape == "disc"
    ours = list(propagate_video(TableEmbedder(feats), frame_indices(6), labels0, p))[1:]
    theirs = list(ref.crw_loop(feats, labels0, radius=4))
    assert not all(torch.allclose(a, b, atol=1e-4) for a, b in zip(ours, theirs))


def test_any_features_scores_each_preset_and_the_identity_reference_in_one_table(tmp_path, davis_root):
    """scripts/any_features.sh end to end on one DAVIS sequence at a small input: the identity run and one multirun
    per embedder (paper, crw, dino), then one table whose rows are those runs' summary.json, and its plot."""
    repo = Path(__file__).resolve().parents[1]
    out = tmp_path / "af"
    extra = (
        f"davis.root={davis_root} davis.sequences=[blackswan] "
        "propagator.input_size=null ++propagator.input_short_side=64 device=cpu"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1", "VIDCOLOR_TASKS": "[davis]", "VIDCOLOR_EVAL_ARGS": extra}
    cmd = ["bash", str(repo / "scripts" / "any_features.sh"), str(out), "identity", "random"]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    table = (out / "any_features.md").read_text().splitlines()
    rows = {cells[0]: cells[1] for cells in ([c.strip() for c in line.strip("|").split("|")] for line in table[2:])}
    assert list(rows) == ["identity", "random-paper", "random-crw", "random-dino"]
    runs = [out / "identity" / "0", *sorted((out / "random").glob("[0-9]*"))]
    for name, run in zip(rows, runs):
        summary = json.loads((run / "summary.json").read_text())
        assert float(rows[name]) == round(100 * summary["tasks"]["davis"]["J&F-Mean"], 1), name
    assert (out / "any_features.png").stat().st_size > 0
    bad = subprocess.run(["bash", cmd[1], str(out), "resnet"], capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and "unknown embedder resnet" in bad.stderr
