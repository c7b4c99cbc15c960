"""Colorization through the propagator: a static video with a positional embedder reproduces the reference colors.

Where another part (data/color.py, propagate.py) is not written yet, small stand-ins following docs/INTERFACES.md
are installed in its place, so these tests check this part's logic now and the real integration once it lands.
"""

from __future__ import annotations

import importlib
import sys
import types

import cv2
import numpy as np
import pytest
import torch
import torch.nn.functional as F


def _missing(name: str) -> bool:
    try:
        importlib.import_module(name)
        return False
    except ModuleNotFoundError as err:
        return err.name == name


def _standin_color() -> types.ModuleType:
    m = types.ModuleType("vidcolor.data.color")

    def rgb_to_lab(rgb):
        rgb = np.asarray(rgb)
        flat = rgb.reshape(-1, 1, 3).astype(np.float32) / 255.0
        return cv2.cvtColor(flat, cv2.COLOR_RGB2LAB).reshape(rgb.shape).astype(np.float32)

    def lab_to_rgb(lab):
        lab = np.asarray(lab, dtype=np.float32)
        rgb = cv2.cvtColor(lab.reshape(-1, 1, 3), cv2.COLOR_LAB2RGB).reshape(lab.shape)
        return np.clip(np.round(rgb * 255.0), 0, 255).astype(np.uint8)

    def gray_input(rgb):
        L = torch.from_numpy(rgb_to_lab(rgb)[..., 0])                     # T H W
        return (L / 50.0 - 1.0).unsqueeze(1)                               # T 1 H W

    class ColorQuantizer:
        def __init__(self, centroids):
            self.centroids = torch.as_tensor(centroids, dtype=torch.float32)

        def assign(self, ab):                                              # ... 2 -> ...
            return torch.cdist(ab.reshape(-1, 2).float(), self.centroids).argmin(1).reshape(ab.shape[:-1])

        def one_hot(self, ab):                                             # B 2 h w -> B K h w
            idx = self.assign(ab.permute(0, 2, 3, 1))
            return F.one_hot(idx, len(self.centroids)).permute(0, 3, 1, 2).float()

    m.rgb_to_lab, m.lab_to_rgb, m.gray_input, m.ColorQuantizer = rgb_to_lab, lab_to_rgb, gray_input, ColorQuantizer
    return m


def _standin_propagate() -> types.ModuleType:
    from vidcolor.pointer import copy_labels, pointer

    m = types.ModuleType("vidcolor.propagate")

    class Propagator:
        def __init__(self, window=3, temperature=0.5, **_):
            self.window, self.temperature = window, temperature

        def context(self, t):
            return list(range(max(0, t - self.window), t))

        def step(self, feats_ctx, labels_ctx, feat_tgt):                   # N D h w, N K h w, D h w -> K h w
            N, D, h, w = feats_ctx.shape
            f_ref = feats_ctx.permute(1, 0, 2, 3).reshape(1, D, -1)
            lab = labels_ctx.permute(1, 0, 2, 3).reshape(1, labels_ctx.shape[1], -1)
            A = pointer(f_ref, feat_tgt.reshape(1, D, -1), self.temperature)
            return copy_labels(A, lab).reshape(-1, h, w)

    def propagate_video(embedder, gray, labels0, propagator, progress=False):
        feats = embedder(gray[None])[0]                                    # T D h w
        labels = [labels0]
        yield labels0
        for t in range(1, len(gray)):
            ctx = propagator.context(t)
            labels.append(propagator.step(feats[ctx], torch.stack([labels[i] for i in ctx]), feats[t]))
            yield labels[-1]

    def labels_to_grid(labels, grid_hw):
        return F.interpolate(labels[None].float(), size=grid_hw, mode="area")[0]

    def grid_to_image(probs, image_hw):
        return F.interpolate(probs[None], size=image_hw, mode="bilinear", align_corners=False)[0]

    m.Propagator, m.propagate_video, m.labels_to_grid, m.grid_to_image = (
        Propagator, propagate_video, labels_to_grid, grid_to_image)
    return m


STANDINS = []
if _missing("vidcolor.data.color"):
    sys.modules["vidcolor.data.color"] = _standin_color()
    STANDINS.append("data.color")
if _missing("vidcolor.propagate"):
    sys.modules["vidcolor.propagate"] = _standin_propagate()
    STANDINS.append("propagate")

from vidcolor.data.color import rgb_to_lab  # noqa: E402
from vidcolor.errors import InputError  # noqa: E402
from vidcolor.propagate import Propagator  # noqa: E402
from vidcolor.tasks.colors import Colorizer, color_error  # noqa: E402


class PositionEmbedder(torch.nn.Module):
    """Stand-in net: the embedding of a grid cell is a scaled one-hot code of its position (D = h*w), so the
    pointer of a static video points every cell at itself, whatever the frame content."""

    stride = 8

    def __init__(self, scale: float = 6.0):
        super().__init__()
        self.scale = scale
        self.dummy = torch.nn.Parameter(torch.zeros(1))                    # so next(parameters()) works

    def forward(self, gray):                                               # B T 1 H W -> B T D h w
        B, T, _, H, W = gray.shape
        h, w = -(-H // 8), -(-W // 8)
        code = torch.eye(h * w).reshape(h * w, h, w) * self.scale          # D h w
        return code.expand(B, T, -1, -1, -1).clone()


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
    frames = np.repeat(ref[None], 6, axis=0)                               # a static video, T H W 3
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
    assert (err < 20.0).all()                    # the bilinear seams (1/2 of the pixels here) blend neighbours
    # away from the seams (4 px margin) the colors are exact
    interior = np.concatenate([np.arange(4, 12) + 16 * i for i in range(4)])
    assert np.abs(out[:, :, interior].astype(int) - frames[:, :, interior].astype(int)).max() <= 1


def test_only_lightness_of_input_is_used():
    ref = stripes_image()
    gray = np.repeat(ref.mean(-1, keepdims=True).astype(np.uint8).repeat(3, -1)[None], 4, 0)   # T H W 3, no color
    out = make_colorizer(centroids_of(STRIPES), decode="argmax")(gray, {0: ref})
    lab_out, lab_in = rgb_to_lab(out), rgb_to_lab(gray)
    np.testing.assert_allclose(lab_out[..., 0], lab_in[..., 0], atol=2.0)             # L kept from the gray frame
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
    ref3 = stripes_image(STRIPES[::-1])                                    # the same stripes in reverse order
    frames = np.repeat(ref0[None], 6, axis=0)
    cents = centroids_of(STRIPES)
    out = make_colorizer(cents, decode="argmax")(frames, {0: ref0, 3: ref3})
    got, want0, want3 = bins(out, cents), bins(ref0, cents), bins(ref3, cents)
    assert (want0 != want3).all()
    assert (got[:3] == want0).all()                                        # frames 0-2 from the first reference
    assert (got[3:] == want3).all()                                        # the second replaces it at frame 3 on


def test_reference_after_frame_zero_propagates_backwards():
    ref = stripes_image()
    frames = np.repeat(ref[None], 5, axis=0)
    out = make_colorizer(centroids_of(STRIPES), decode="argmax")(frames, {2: ref})
    assert color_error(out, frames).max() < 1.0                            # frames 0-1 colored from frame 2


def test_bad_reference_raises_input_error():
    frames = np.repeat(stripes_image()[None], 3, axis=0)
    col = make_colorizer(centroids_of(STRIPES))
    with pytest.raises(InputError, match="outside the video"):
        col(frames, {7: frames[0]})
    with pytest.raises(InputError):
        Colorizer(PositionEmbedder(), Propagator(), centroids_of(STRIPES), decode="mode")


def test_color_error_known_value():
    a = np.full((2, 4, 4, 3), 128, np.uint8)                               # gray: ab = 0
    b = a.copy()
    b[1, :2] = (200, 40, 40)                                               # half of frame 1 red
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

    def forward(self, gray):                                               # B T 1 H W -> B T D h w
        B, T = gray.shape[:2]
        L = F.avg_pool2d(gray.flatten(0, 1), 8)[:, 0] * 50.0 + 50.0        # (B T) h w, lightness per cell
        idx = ((L - self.L0) / self.step).round().long().clamp(0, self.levels - 1)
        code = F.one_hot(idx, self.levels).permute(0, 3, 1, 2).float() * self.scale
        return code.reshape(B, T, self.levels, *code.shape[-2:])


def test_moving_video_colors_follow_the_content():
    from vidcolor.data.color import lab_to_rgb

    h, w, L0, step = 4, 8, 30.0, 2.0
    cents = np.array([[20, 20], [-20, 20], [20, -20], [-20, -20]], np.float32)
    rng = np.random.default_rng(0)
    cell_L = L0 + step * rng.permutation(h * w).reshape(h, w)              # unique lightness per cell
    cell_bin = rng.integers(0, 4, (h, w))
    lab = np.concatenate([cell_L[..., None], cents[cell_bin]], -1).astype(np.float32)
    ref = lab_to_rgb(np.repeat(np.repeat(lab, 8, 0), 8, 1))                # 32 64 3
    frames = np.stack([np.roll(ref, 8 * t, axis=1) for t in range(5)])    # content moves one cell right per frame
    col = Colorizer(ContentEmbedder(h * w, L0, step), Propagator(window=3, temperature=0.5), cents, decode="argmax")
    got = bins(col(frames, {0: ref}), cents)                               # T H W
    want = bins(frames, cents)
    centres = (slice(None), slice(3, None, 8), slice(3, None, 8))          # cell centres (corners blend 4 cells)
    np.testing.assert_array_equal(got[centres], want[centres])
    assert (got == want).mean() > 0.9
    still = bins(np.repeat(ref[None], 5, 0), cents)                        # what copying in place would give
    assert (still[centres][1:] != want[centres][1:]).mean() > 0.3
