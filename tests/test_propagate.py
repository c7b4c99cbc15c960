"""The propagator: context policy, step paths, embeddings at inference, resolution, presets, segment tracker."""

from pathlib import Path

import numpy as np
import pytest
import torch

from vidcolor.errors import InputError
from vidcolor.inference import feature_grid
from vidcolor.model.embed import EmbeddingNet
from vidcolor.propagate import Propagator, grid_to_image, labels_to_grid, propagate_video
from vidcolor.tasks import segments
from vidcolor.tasks.segments import PointerSegmentTracker, mask_to_onehot

CONF = Path(__file__).resolve().parents[1] / "conf" / "propagator"


# ---- context policy ------------------------------------------------------------------------------------------


def test_context_window_early_frames_are_not_padded():
    p = Propagator(window=3)
    assert [p.context(t) for t in range(6)] == [[], [0], [0, 1], [0, 1, 2], [1, 2, 3], [2, 3, 4]]


def test_context_keep_first_adds_frame_zero_once():
    p = Propagator(window=2, keep_first=True)
    assert [p.context(t) for t in range(6)] == [[], [0], [0, 1], [0, 1, 2], [0, 2, 3], [0, 3, 4]]
    assert Propagator(window=20, keep_first=True).context(30) == [0] + list(range(10, 30))


def test_context_dilation_spaces_the_references_and_keeps_what_later_targets_need():
    p = Propagator(window=3, dilation=4)
    assert [p.context(t) for t in (0, 1, 4, 5, 9, 13, 20)] == [[], [0], [0], [0, 1], [0, 1, 5], [1, 5, 9], [8, 12, 16]]
    assert Propagator(window=3, dilation=4, keep_first=True).context(20) == [0, 8, 12, 16]
    assert Propagator(window=3, dilation=1).context(9) == Propagator(window=3).context(9)  # 1: the paper's
    for t in range(40):  # every frame a later target's context (or causal clip) names is still kept
        later = {s for u in range(t + 1, 60) for s in p.context(u) if s <= t}
        assert later <= p.plan(t, 60).keep


def test_dilated_propagation_streams_as_in_memory():
    """With dilation the streaming path (frames dropped by plan.keep) gives the stacked path's labels."""
    torch.manual_seed(0)
    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8, temporal=False).eval()
    gray = torch.rand(14, 1, 32, 32) * 2 - 1
    labels0 = torch.rand(2, 4, 4).softmax(0)
    p = Propagator(window=2, dilation=3, temperature=0.1)
    stacked = list(propagate_video(net, gray, labels0, p))
    streamed = list(propagate_video(net, iter(gray), labels0, p, num_frames=14))
    assert len(stacked) == 14 and all(torch.equal(a, b) for a, b in zip(stacked, streamed))


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(window=0),
        dict(temperature=0),
        dict(topk=0),
        dict(radius=-1),
        dict(embed_mode="both"),
        dict(radius_shape="hex"),
        dict(dilation=0),
    ],
)
def test_bad_config_is_a_user_error(kwargs):
    with pytest.raises(InputError, match="propagator config"):
        Propagator(**kwargs)


# ---- one step: fast paths against the dense reference ---------------------------------------------------------


def _random_step_inputs(N=3, D=8, K=4, h=9, w=11, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (
        torch.randn(N, D, h, w, generator=g),
        torch.rand(N, K, h, w, generator=g),
        torch.randn(D, h, w, generator=g),
    )


@pytest.mark.parametrize(
    "opts", [dict(), dict(topk=5), dict(chunk_size=7), dict(topk=3, chunk_size=10), dict(normalize=True, topk=4)]
)
def test_step_chunked_matches_dense(opts):
    feats, labels, tgt = _random_step_inputs()
    got = Propagator(**opts).step(feats, labels, tgt)
    want = Propagator(**opts, dense=True).step(feats, labels, tgt)
    assert got.shape == (4, 9, 11)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(
    "opts",
    [dict(radius=2), dict(radius=1, topk=6), dict(radius=3, radius_shape="disc"), dict(radius=2, topk=5, tile=4)],
)
@pytest.mark.parametrize("num_global", [0, 1])
def test_step_local_matches_dense_with_mask(opts, num_global):
    feats, labels, tgt = _random_step_inputs(seed=3)
    got = Propagator(**opts).step(feats, labels, tgt, num_global)
    want = Propagator(**opts, dense=True).step(feats, labels, tgt, num_global)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)


def test_radius_limits_where_labels_come_from():
    # label mass only far away (x = 10) cannot reach x = 0 within radius 2, but does without a radius
    feats, _, tgt = _random_step_inputs()
    labels = torch.zeros(3, 1, 9, 11)
    labels[:, :, :, 10] = 1.0
    assert Propagator(radius=2).step(feats, labels, tgt)[0, :, :3].abs().max() == 0
    assert Propagator().step(feats, labels, tgt)[0, :, :3].min() > 0


@pytest.mark.parametrize("opts", [dict(), dict(topk=3), dict(radius=1), dict(radius=2, topk=4, keep_first=True)])
def test_step_weights_sum_to_one(opts):
    feats, _, tgt = _random_step_inputs()
    out = Propagator(**opts).step(feats, torch.ones(3, 1, 9, 11), tgt)
    torch.testing.assert_close(out, torch.ones(1, 9, 11))


# ---- propagate_video: a synthetic motion that the propagated mask must follow exactly -------------------------


class FrameIndexEmbedder:
    """2D stand-in: the gray input of frame t is the constant t; returns the pre-made features of frame t."""

    stride = 8

    def __init__(self, feats):  # T D h w
        self.feats, self.calls = feats, []

    def embed_frames(self, gray):  # N 1 H W -> N D h w
        idx = gray.flatten(1)[:, 0].round().long()
        self.calls += idx.tolist()
        return self.feats[idx]


def _moving_scene(T, h, w, v=(1, 2), scale=30.0):
    """Features: one-hot of the scene point seen at (y, x), the scene moving by v = (dy, dx) cells per frame
    (wrapping around), so frame t at (y, x) shows the point that frame t-1 showed at (y - dy, x - dx)."""
    yy, xx = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    feats = []
    for t in range(T):
        point = ((yy - t * v[0]) % h) * w + (xx - t * v[1]) % w  # h w: scene point index
        feats.append(torch.nn.functional.one_hot(point, h * w).permute(2, 0, 1).float() * scale)
    return torch.stack(feats)  # T D h w, D = h*w


@pytest.mark.parametrize(
    "opts",
    [
        dict(),
        dict(window=2, keep_first=True, topk=3),
        dict(radius=3, topk=2),
        dict(radius=3, keep_first=True, radius_first=False),
    ],
)
def test_propagated_mask_follows_the_motion(opts):
    T, h, w, v = 5, 12, 16, (1, 2)
    embedder = FrameIndexEmbedder(_moving_scene(T, h, w, v))
    gray = torch.arange(T, dtype=torch.float32).reshape(T, 1, 1, 1).expand(T, 1, h * 8, w * 8)
    mask0 = torch.zeros(h, w, dtype=torch.long)
    mask0[1:3, 2:5], mask0[4:6, 6:8] = 1, 2
    labels0 = mask_to_onehot(mask0, 2)  # K h w
    out = list(propagate_video(embedder, gray, labels0, Propagator(**opts)))
    assert len(out) == T
    yy, xx = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    for t, labels in enumerate(out):
        expected = torch.roll(mask0, shifts=(t * v[0], t * v[1]), dims=(0, 1))
        # with a radius, cells whose scene point wrapped around the border have no match within reach
        valid = (yy >= t * v[0]) & (xx >= t * v[1]) if "radius" in opts else torch.ones(h, w, dtype=torch.bool)
        assert torch.equal(labels.argmax(0)[valid], expected[valid]), f"frame {t}"
        assert labels.max(0).values[valid].min() > 0.99  # hard copy, no blur
        assert expected[valid].bincount(minlength=3).min() > 0  # both objects still in the checked area
    assert sorted(set(embedder.calls)) == list(range(T)) and len(embedder.calls) == T  # each frame embedded once


def test_labels_grid_mismatch_is_reported():
    embedder = FrameIndexEmbedder(torch.randn(2, 4, 5, 6))
    gray = torch.arange(2.0).reshape(2, 1, 1, 1).expand(2, 1, 40, 48)
    with pytest.raises(InputError, match="labels_to_grid"):
        list(propagate_video(embedder, gray, torch.ones(1, 4, 4), Propagator()))


# ---- embeddings at inference: clip vs causal with a 3D stand-in ------------------------------------------------


class Recording3D(torch.nn.Module):
    """3D stand-in: backbone feature of frame t is the constant t; the head records the frame order of every clip
    and returns, per frame, its index plus 100 * the clip's first index (so the clip an embedding came from shows)."""

    stride = 8

    def __init__(self):
        super().__init__()
        self.dummy = torch.nn.Parameter(torch.zeros(()))  # gives the embedder a device
        self.backbone_calls, self.clips = [], []

    def backbone(self, gray):  # N 1 H W -> N 1 h w
        idx = gray.flatten(1)[:, 0].round()
        self.backbone_calls += idx.long().tolist()
        return idx.reshape(-1, 1, 1, 1).expand(-1, 1, gray.shape[-2] // 8, gray.shape[-1] // 8).clone()

    def head(self, feats):  # B T C h w -> B T D h w
        order = feats[0, :, 0, 0, 0].long().tolist()
        self.clips.append(order)
        return feats + 100.0 * order[0]


def _run_recording(mode, T=6, window=3, keep_first=False):
    net = Recording3D()
    gray = torch.arange(T, dtype=torch.float32).reshape(T, 1, 1, 1).expand(T, 1, 16, 24)
    seen = []

    class Spy(Propagator):
        def step(self, feats_ctx, labels_ctx, feat_tgt, num_global=0):
            seen.append((feats_ctx[:, 0, 0, 0].tolist(), float(feat_tgt[0, 0, 0])))
            return super().step(feats_ctx, labels_ctx, feat_tgt, num_global)

    list(propagate_video(net, gray, torch.ones(2, 2, 3), Spy(window=window, keep_first=keep_first, embed_mode=mode)))
    return net, seen


def test_clip_mode_head_sees_context_then_target_in_order():
    net, seen = _run_recording("clip")
    assert net.clips == [[0, 1], [0, 1, 2], [0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]]
    assert sorted(net.backbone_calls) == list(range(6))  # backbone once per frame (cached)
    # target 4: context 1, 2, 3 and the target all from the clip starting at 1
    assert seen[3] == ([101.0, 102.0, 103.0], 104.0)


def test_clip_mode_with_keep_first_puts_frame_zero_first():
    net, _ = _run_recording("clip", T=5, window=2, keep_first=True)
    assert net.clips[-1] == [0, 2, 3, 4]


def test_causal_mode_embeds_each_frame_once_in_its_own_past():
    net, seen = _run_recording("causal")
    assert net.clips == [[0], [0, 1], [0, 1, 2], [0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]]
    assert sorted(net.backbone_calls) == list(range(6))
    # target 5: context 2, 3, 4 each from its own causal clip (starting at 0, 0, 1), the target from [2..5]
    assert seen[4] == ([2.0, 3.0, 104.0], 205.0)


# ---- resolution ------------------------------------------------------------------------------------------------


def test_feature_grid_rounds_up_like_the_network():
    assert feature_grid((480, 854)) == (60, 107)
    assert feature_grid((256, 256)) == (32, 32)


def test_labels_to_grid_is_the_mean_of_each_cell_block():
    labels = torch.zeros(2, 480, 854)
    labels[0, 8:16, 16:24] = 1.0  # exactly grid cell (1, 2)
    labels[1, :, 850:] = 1.0  # the last, half-filled column block
    grid = labels_to_grid(labels, (60, 107))
    assert grid.shape == (2, 60, 107)
    assert grid[0, 1, 2] == 1.0 and grid[0].sum() == 1.0
    # pixels 848..853 hold 4 ones and 2 zeros, replicated to 855: (4 + 2) / 8 ones
    torch.testing.assert_close(grid[1, :, 106], torch.full((60,), 6 / 8))
    assert grid[1, :, :106].sum() == 0


def test_grid_to_image_gives_the_exact_size_and_keeps_constants():
    probs = torch.rand(3, 60, 107)
    up = grid_to_image(probs, (480, 854))
    assert up.shape == (3, 480, 854)
    torch.testing.assert_close(grid_to_image(torch.ones(2, 60, 107), (480, 854)), torch.ones(2, 480, 854))
    # cell centres sit at 8j + 3.5: a ramp on the grid is a ramp in pixels through those centres
    yy, xx = torch.meshgrid(torch.arange(60.0), torch.arange(107.0), indexing="ij")
    py, px = torch.meshgrid(torch.arange(480.0), torch.arange(854.0), indexing="ij")
    ramp = grid_to_image((2 * yy + 3 * xx)[None], (480, 854))[0]
    inside = (py >= 4) & (py < 476) & (px >= 4) & (px < 852)  # away from the clamped border
    want = 2 * (py - 3.5) / 8 + 3 * (px - 3.5) / 8
    torch.testing.assert_close(ramp[inside], want[inside], rtol=0, atol=1e-4)


def test_round_trip_of_a_grid_aligned_mask():
    mask = torch.zeros(1, 100, 123)
    mask[0, 16:48, 24:64] = 1.0
    grid = labels_to_grid(mask, feature_grid((100, 123)))
    assert (grid_to_image(grid, (100, 123))[0] > 0.5).eq(mask[0] > 0.5).float().mean() > 0.99


# ---- presets -----------------------------------------------------------------------------------------------------


def test_presets_instantiate():
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    made = {p.stem: instantiate(OmegaConf.load(p)) for p in CONF.glob("*.yaml")}
    assert {"paper", "crw", "long_context"} <= set(made)
    paper, crw = made["paper"], made["crw"]
    assert (paper.window, paper.temperature, paper.keep_first, paper.topk, paper.radius, paper.embed_mode) == (
        3,
        0.5,
        False,
        None,
        None,
        "clip",
    )
    assert (crw.window, crw.temperature, crw.keep_first, crw.topk, crw.radius) == (20, 0.05, True, 10, 12)
    assert crw.plan(25).num_global == 1 and len(crw.plan(25).context) == 21


# ---- segment tracker ----------------------------------------------------------------------------------------------


def test_mask_to_onehot():
    mask = np.array([[0, 3], [1, 0]])
    onehot = mask_to_onehot(mask, 3)
    assert onehot.shape == (4, 2, 2) and onehot[2].sum() == 0  # id 2 absent: an empty channel
    assert torch.equal(onehot.argmax(0), torch.as_tensor(mask))
    with pytest.raises(InputError):
        mask_to_onehot(mask, 2)


def test_segment_tracker_follows_a_moving_scene(monkeypatch):
    # frames whose red channel encodes the frame index; the stand-in embedder ignores pixels beyond that
    T, h, w, v = 4, 6, 8, (0, 1)
    embedder = FrameIndexEmbedder(_moving_scene(T, h, w, v))
    monkeypatch.setattr(
        segments,
        "propagator_input",
        lambda emb, fr, propagator: (
            torch.as_tensor(fr[..., :1]).permute(0, 3, 1, 2).float(),
            feature_grid(fr.shape[1:3], emb.stride),
        ),
    )
    frames = np.zeros((T, h * 8, w * 8, 3), np.uint8)
    frames[..., 0] = np.arange(T)[:, None, None]
    first = np.zeros((h * 8, w * 8), np.int64)
    first[8:24, 16:32], first[32:40, 40:56] = 1, 3  # ids 1 and 3 (2 absent)
    out = PointerSegmentTracker(embedder, Propagator())(frames, first)
    assert out.dtype == np.uint8 and out.shape == (T, h * 8, w * 8)
    assert np.array_equal(out[0], first)
    grid0 = labels_to_grid(mask_to_onehot(first, 3), (h, w))
    for t in range(1, T):
        # propagation is an exact shift on the grid; bilinear up-sampling then rounds the block corners
        expected = grid_to_image(torch.roll(grid0, t, dims=2), first.shape).argmax(0).numpy()
        assert np.array_equal(out[t], expected), f"frame {t}"
        assert (out[t] == np.roll(first, t * 8, axis=1)).mean() > 0.98


def test_segment_tracker_rejects_bad_input():
    tracker = PointerSegmentTracker(FrameIndexEmbedder(torch.zeros(1, 1, 1, 1)), Propagator())
    with pytest.raises(InputError, match="uint8"):
        tracker(np.zeros((2, 8, 8, 3), np.float32), np.zeros((8, 8), int))
    with pytest.raises(InputError, match="sizes must match"):
        tracker(np.zeros((2, 8, 8, 3), np.uint8), np.zeros((8, 9), int))


# ---- with the real network and input transform (skipped while those parts are absent) -----------------------------


def _small_net():
    embed = pytest.importorskip("vidcolor.model.embed")
    torch.manual_seed(0)
    return embed.EmbeddingNet(dim=16, backbone_channels=16, head_channels=8).eval()


def test_clip_mode_embeddings_are_the_training_forward_of_the_clip():
    net = _small_net()
    gray = torch.rand(5, 1, 32, 40) * 2 - 1
    got = {}

    class Spy(Propagator):
        def step(self, feats_ctx, labels_ctx, feat_tgt, num_global=0):
            got[len(got) + 1] = torch.cat([feats_ctx, feat_tgt[None]])
            return super().step(feats_ctx, labels_ctx, feat_tgt, num_global)

    list(propagate_video(net, gray, torch.ones(2, 4, 5), Spy(window=3)))
    with torch.no_grad():
        want = net(gray[1:5][None])[0]  # the clip [1, 2, 3] + target 4
    torch.testing.assert_close(got[4], want, rtol=1e-4, atol=1e-5)


def test_segment_tracker_runs_with_the_real_network():
    net = _small_net()
    pytest.importorskip("vidcolor.data.color")
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (3, 36, 50, 3), dtype=np.uint8)  # grid ceil: 5 x 7
    first = np.zeros((36, 50), np.int64)
    first[5:20, 10:30], first[25:, 35:] = 1, 2
    out = PointerSegmentTracker(net, Propagator(radius=2, topk=5))(frames, first)
    assert out.shape == (3, 36, 50) and out.dtype == np.uint8
    assert np.array_equal(out[0], first) and set(np.unique(out)) <= {0, 1, 2}


def test_network_input_resizes_and_gives_its_grid():
    from vidcolor.data.color import gray_input
    from vidcolor.inference import network_input

    frames = (np.random.default_rng(0).random((2, 48, 80, 3)) * 255).astype(np.uint8)
    gray, grid = network_input(frames, None, 8)
    assert grid == (6, 10) and torch.equal(gray, gray_input(frames))  # as read: the training transform
    gray, grid = network_input(frames, (32, 32), 8)
    assert gray.shape == (2, 1, 32, 32) and grid == (4, 4)
    assert gray.min() >= -1 and gray.max() <= 1


def test_segment_tracker_with_input_size_returns_image_size_masks():
    # a static video: whatever the embedder, the first mask must come back at the image size, close to itself
    from vidcolor.checkpoint import random_embedder

    frames = np.repeat((np.random.default_rng(1).random((1, 40, 72, 3)) * 255).astype(np.uint8), 3, 0)
    first = np.zeros((40, 72), np.int64)
    first[8:32, 16:48] = 1
    net = random_embedder(0, dim=8, backbone_channels=16, head_channels=8)
    out = PointerSegmentTracker(net, Propagator(temperature=0.01, input_size=(32, 32)))(frames, first)
    assert out.shape == (3, 40, 72)
    with pytest.raises(InputError):
        Propagator(input_size=(32,))


def test_frame_mode_embeds_each_frame_alone():
    from vidcolor.inference import Embeddings
    from vidcolor.model.embed import EmbeddingNet

    torch.manual_seed(0)
    net = EmbeddingNet(dim=8, backbone_channels=8, head_channels=8).eval()
    gray = torch.rand(5, 1, 32, 32) * 2 - 1
    with torch.no_grad():
        ctx, tgt = Embeddings(net, gray, "frame").for_target([1, 2, 3], 4)
        for i, s in enumerate([1, 2, 3]):
            torch.testing.assert_close(ctx[i], net(gray[s : s + 1][None])[0, 0])
        torch.testing.assert_close(tgt, net(gray[4:5][None])[0, 0])
        clip_ctx, _ = Embeddings(net, gray, "clip").for_target([1, 2, 3], 4)
    assert not torch.allclose(clip_ctx[0], ctx[0])  # the clip mode mixes time, the frame mode does not


@pytest.mark.parametrize("mode", ["causal", "clip"])
def test_normalized_once_per_frame_equals_normalized_in_every_step(mode):
    """With `normalize`, propagate_video makes each embedding a unit vector once (Embeddings) and runs the steps
    with normalize off; the labels are those of the step that normalizes its whole context every time (on the
    ``N D h w`` memory it had before contexts were stacked position-major)."""
    from vidcolor.inference import Embeddings

    net = _small_net()
    gray = torch.rand(7, 1, 32, 40, generator=torch.Generator().manual_seed(1)) * 2 - 1
    prop = Propagator(
        window=3,
        keep_first=True,
        radius=2,
        radius_first=False,
        topk=3,
        temperature=0.1,
        normalize=True,
        embed_mode=mode,
    )
    labels0 = torch.rand(3, 4, 5, generator=torch.Generator().manual_seed(2))
    got = list(propagate_video(net, gray, labels0, prop))
    raw = Embeddings(net, gray, mode)  # not normalized
    want = {0: labels0}
    with torch.no_grad():
        for t in range(1, 7):
            plan = prop.plan(t, 7)
            feats_ctx, feat_tgt = (x.contiguous() for x in raw.for_target(plan.context, t))  # N D h w memory
            want[t] = prop.step(feats_ctx, torch.stack([want[s] for s in plan.context]), feat_tgt, plan.num_global)
    for t in range(7):
        assert torch.equal(got[t], want[t]), f"frame {t}"  # the same unit vectors, bit for bit
    unnormalized = list(propagate_video(net, gray, labels0, Propagator(**{**vars(prop), "normalize": False})))
    assert not torch.allclose(unnormalized[6], got[6], atol=1e-4)  # the normalization is not a no-op here
