"""Colorization through the shared propagator: with stand-in embedders whose pointer is known (position codes on
a static video, content codes on a moving one) the output reproduces the reference colors."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from vidcolor.data.color import rgb_to_lab
from vidcolor.errors import InputError
from vidcolor.metrics.colorization import color_error
from vidcolor.propagate import Propagator
from vidcolor.tasks.colors import Colorizer


class PositionEmbedder(torch.nn.Module):
    """Stand-in net: the embedding of a grid cell is a scaled one-hot code of its position (D = h*w), so the
    pointer of a static video points every cell at itself, whatever the frame content."""

    stride = 8

    def __init__(self, scale: float = 6.0):
        super().__init__()
        self.scale = scale
        self.dummy = torch.nn.Parameter(torch.zeros(1))  # so next(parameters()) works

    def embed_frames(self, gray):  # N 1 H W -> N D h w (a "2D embedder")
        N, _, H, W = gray.shape
        h, w = -(-H // 8), -(-W // 8)
        code = torch.eye(h * w).reshape(h * w, h, w) * self.scale  # D h w
        return code.expand(N, -1, -1, -1).clone()


# four vertical stripes, 16 px wide (2 grid cells each), of saturated colors
STRIPES = np.array([[200, 40, 40], [40, 160, 60], [50, 70, 210], [230, 200, 40]], np.uint8)


def stripes_image(colors=STRIPES, H=32, W=64) -> np.ndarray:
    img = np.repeat(colors, W // len(colors), axis=0)[None].repeat(H, 0)  # H W 3
    return np.ascontiguousarray(img)


def centroids_of(colors: np.ndarray, extra: int = 4) -> np.ndarray:
    """The exact ab of the given colors (so the reference quantizes losslessly) plus a few distractor bins."""
    ab = rgb_to_lab(colors[None])[0, :, 1:]
    distract = np.array([[0, 0], [60, -60], [-60, 60], [-40, -40]], np.float32)[:extra]
    return np.concatenate([ab, distract]).astype(np.float32)


def make_colorizer(centroids, decode="expected", window=3):
    return Colorizer(PositionEmbedder(), Propagator(window=window, temperature=0.5), centroids, decode=decode)


def test_static_video_reproduces_reference_colors_argmax_exact():
    ref = stripes_image()
    frames = np.repeat(ref[None], 6, axis=0)  # a static video, T H W 3
    out = make_colorizer(centroids_of(STRIPES), decode="argmax")(frames, {0: ref})
    assert out.shape == frames.shape and out.dtype == np.uint8
    # argmax decoding returns exactly the reference's ab, recombined with the frame's own L -> same RGB (+-1 rounding)
    assert np.abs(out.astype(int) - frames.astype(int)).max() <= 1
    assert color_error(out, frames).max() < 1.0


def test_static_video_expected_decoding_small_error():
    ref = stripes_image()
    frames = np.repeat(ref[None], 5, axis=0)
    out = make_colorizer(centroids_of(STRIPES), decode="expected")(frames, {0: ref})
    err = color_error(out, frames)
    assert err.shape == (5,)
    assert (err < 20.0).all()  # the bilinear seams (1/2 of the pixels here) blend neighbours
    # away from the seams (4 px margin) the colors are exact
    interior = np.concatenate([np.arange(4, 12) + 16 * i for i in range(4)])
    assert np.abs(out[:, :, interior].astype(int) - frames[:, :, interior].astype(int)).max() <= 1


def test_only_lightness_of_input_is_used():
    ref = stripes_image()
    gray = np.repeat(ref.mean(-1, keepdims=True).astype(np.uint8).repeat(3, -1)[None], 4, 0)  # T H W 3, no color
    out = make_colorizer(centroids_of(STRIPES), decode="argmax")(gray, {0: ref})
    lab_out, lab_in = rgb_to_lab(out), rgb_to_lab(gray)
    np.testing.assert_allclose(lab_out[..., 0], lab_in[..., 0], atol=2.0)  # L kept from the gray frame
    # the ab come from the reference (the input has none): each stripe gets its reference hue
    hue_ref = rgb_to_lab(ref)[None, :, :, 1:]
    hue_out = lab_out[..., 1:]
    assert np.abs(lab_in[..., 1:]).max() < 1.0
    cos = (hue_out * hue_ref).sum(-1) / (np.linalg.norm(hue_out, axis=-1) * np.linalg.norm(hue_ref, axis=-1) + 1e-6)
    assert cos.mean() > 0.9


def bins(rgb: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Nearest color bin of every pixel: ``... H W`` long."""
    ab = rgb_to_lab(rgb)[..., 1:]
    return np.linalg.norm(ab[..., None, :] - centroids, axis=-1).argmin(-1)


def test_several_references_nearest_colors_appear():
    ref0 = stripes_image()
    ref3 = stripes_image(STRIPES[::-1])  # the same stripes in reverse order
    frames = np.repeat(ref0[None], 6, axis=0)
    cents = centroids_of(STRIPES)
    out = make_colorizer(cents, decode="argmax")(frames, {0: ref0, 3: ref3})
    got, want0, want3 = bins(out, cents), bins(ref0, cents), bins(ref3, cents)
    assert (want0 != want3).all()
    assert (got[:3] == want0).all()  # frames 0-2 from the first reference
    assert (got[3:] == want3).all()  # the second replaces it at frame 3 on


def test_reference_after_frame_zero_propagates_backwards():
    ref = stripes_image()
    frames = np.repeat(ref[None], 5, axis=0)
    out = make_colorizer(centroids_of(STRIPES), decode="argmax")(frames, {2: ref})
    assert color_error(out, frames).max() < 1.0  # frames 0-1 colored from frame 2


def test_bad_reference_raises_input_error():
    frames = np.repeat(stripes_image()[None], 3, axis=0)
    col = make_colorizer(centroids_of(STRIPES))
    with pytest.raises(InputError, match="outside the video"):
        col(frames, {7: frames[0]})
    with pytest.raises(InputError):
        Colorizer(PositionEmbedder(), Propagator(), centroids_of(STRIPES), decode="mode")


def test_color_error_known_value():
    a = np.full((2, 4, 4, 3), 128, np.uint8)  # gray: ab = 0
    b = a.copy()
    b[1, :2] = (200, 40, 40)  # half of frame 1 red
    d = np.linalg.norm(rgb_to_lab(np.array([[[200, 40, 40]]], np.uint8))[0, 0, 1:])
    err = color_error(b, a)
    np.testing.assert_allclose(err, [0.0, 0.5 * d], rtol=1e-4, atol=1e-3)


class ContentEmbedder(torch.nn.Module):
    """Stand-in net for a moving video: each 8x8 cell has a unique lightness, and its embedding is a scaled one-hot
    code of that lightness level, so the pointer follows the content wherever it moves."""

    stride = 8

    def __init__(self, levels: int, L0: float, step: float, scale: float = 6.0):
        super().__init__()
        self.levels, self.L0, self.step, self.scale = levels, L0, step, scale
        self.dummy = torch.nn.Parameter(torch.zeros(1))

    def embed_frames(self, gray):  # N 1 H W -> N D h w
        L = F.avg_pool2d(gray, 8)[:, 0] * 50.0 + 50.0  # N h w, lightness per cell
        idx = ((L - self.L0) / self.step).round().long().clamp(0, self.levels - 1)
        return F.one_hot(idx, self.levels).permute(0, 3, 1, 2).float() * self.scale


def test_moving_video_colors_follow_the_content():
    from vidcolor.data.color import lab_to_rgb

    h, w, L0, step = 4, 8, 30.0, 2.0
    cents = np.array([[20, 20], [-20, 20], [20, -20], [-20, -20]], np.float32)
    rng = np.random.default_rng(0)
    cell_L = L0 + step * rng.permutation(h * w).reshape(h, w)  # unique lightness per cell
    cell_bin = rng.integers(0, 4, (h, w))
    lab = np.concatenate([cell_L[..., None], cents[cell_bin]], -1).astype(np.float32)
    ref = lab_to_rgb(np.repeat(np.repeat(lab, 8, 0), 8, 1))  # 32 64 3
    frames = np.stack([np.roll(ref, 8 * t, axis=1) for t in range(5)])  # content moves one cell right per frame
    col = Colorizer(ContentEmbedder(h * w, L0, step), Propagator(window=3, temperature=0.5), cents, decode="argmax")
    got = bins(col(frames, {0: ref}), cents)  # T H W
    want = bins(frames, cents)
    centres = (slice(None), slice(3, None, 8), slice(3, None, 8))  # cell centres (corners blend 4 cells)
    np.testing.assert_array_equal(got[centres], want[centres])
    assert (got == want).mean() > 0.9
    still = bins(np.repeat(ref[None], 5, 0), cents)  # what copying in place would give
    assert (still[centres][1:] != want[centres][1:]).mean() > 0.3


# ---------------------------------------------------------------------------------------------------------------
# the command: config composition and a tiny end-to-end run with random weights
# ---------------------------------------------------------------------------------------------------------------

TINY_NET = ["+net.dim=8", "+net.backbone_channels=16", "+net.head_channels=8"]  # a small random net


def compose_colorize(overrides):
    from vidcolor.config import compose

    return compose("colorize", overrides=overrides)


def test_config_composes_with_paper_propagator():
    from hydra.utils import instantiate

    cfg = compose_colorize(["video=v.mp4", "ckpt=random", "out=o"])
    assert list(cfg.reference_frames) == [0] and cfg.decode == "expected"
    prop = instantiate(cfg.propagator)
    assert isinstance(prop, Propagator) and prop.window == 3 and prop.temperature == 0.5
    other = compose_colorize(
        ["video=v.mp4", "ckpt=random", "out=o", "propagator=local", "decode=argmax", "reference_frames=[0,5]"]
    )
    assert other.propagator.radius == 12 and list(other.reference_frames) == [0, 5]


def tiny_color_video(folder, T=5, H=32, W=48):
    """A frame folder of a colorful texture drifting right by 2 px per frame."""
    import cv2

    rng = np.random.default_rng(0)
    base = cv2.resize(
        rng.integers(0, 256, (H // 4, W // 2 + T, 3), dtype=np.uint8),
        (W // 2 * 4 + 4 * T, H),
        interpolation=cv2.INTER_LINEAR,
    )
    folder.mkdir()
    frames = []
    for t in range(T):
        im = np.ascontiguousarray(base[:, 2 * t : 2 * t + W])
        cv2.imwrite(str(folder / f"{t:05d}.png"), cv2.cvtColor(im, cv2.COLOR_RGB2BGR))
        frames.append(im)
    return np.stack(frames)


def test_cli_run_random_weights(tmp_path):
    import json

    import cv2

    from vidcolor.cli.colorize import run

    frames = tiny_color_video(tmp_path / "video")
    out = tmp_path / "out"
    cfg = compose_colorize(
        [
            f"video={tmp_path / 'video'}",
            "ckpt=random",
            f"out={out}",
            *TINY_NET,
            "progress=false",
            "device=cpu",
            "strip_columns=3",
        ]
    )
    report = run(cfg)
    assert {p.name for p in out.iterdir()} >= {"colorized.mp4", "strip.png", "color_error.json"}
    saved = json.loads((out / "color_error.json").read_text())
    assert saved["in_color"] and len(saved["color_error_per_frame"]) == len(frames) == report["num_frames"]
    assert saved["color_error_per_frame"][0] < saved["color_error_mean"] + 1e-6  # the reference: bins only
    strip_png = cv2.imread(str(out / "strip.png"))
    assert strip_png.shape[:2] == (3 * 32 + 2 * 2, 3 * 48 + 2 * 2)  # gray | colorized | truth x 3 frames
    cap = cv2.VideoCapture(str(out / "colorized.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == len(frames)


def test_cli_bad_reference_is_input_error(tmp_path):
    from vidcolor.cli.colorize import run

    tiny_color_video(tmp_path / "video", T=3)
    cfg = compose_colorize(
        [
            f"video={tmp_path / 'video'}",
            "ckpt=random",
            f"out={tmp_path / 'o'}",
            *TINY_NET,
            "reference_frames=[9]",
            "progress=false",
        ]
    )
    with pytest.raises(InputError, match="reference_frames"):
        run(cfg)
    cfg = compose_colorize([f"video={tmp_path / 'nope.mp4'}", "ckpt=random", f"out={tmp_path / 'o'}"])
    with pytest.raises(InputError, match="nope.mp4"):
        run(cfg)
