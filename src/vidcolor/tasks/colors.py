"""Video colorization by propagating quantized colors (paper Sec. 4.2, Fig. 4): the task the net was trained on.

The colors of one or more reference frames are quantized to the K color bins (k-means centroids in Lab ab), put
on the feature grid as one-hot distributions, carried through the gray video by the shared propagator (Eq. 1 with
the inference temperature and window), brought back to the image size and decoded to ab, then recombined with each
frame's own lightness L. Only L of the input frames is used, as in training (`gray_input`).

Several references: each frame is colored from the latest reference at or before it (its labels *replace* the
prediction at that frame and propagation restarts from it); frames before the first reference are propagated
backwards in time from it. Images are ``H W`` in (row, col) order, RGB channel order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np
import torch

from vidcolor.data.color import ColorQuantizer, lab_to_rgb, rgb_to_lab
from vidcolor.errors import InputError
from vidcolor.inference import input_kind, propagator_input
from vidcolor.propagate import grid_to_image, labels_to_grid, propagate_video

Decode = Literal["expected", "argmax"]


def reference_indices(given, num_frames: int, source=None) -> list[int]:
    """Reference frames given as indices, checked: a non-empty sequence (a list, a Hydra ListConfig, an array) or
    one value, of integers in 0..num_frames-1, else one InputError showing them as given (prefixed by `source`, the
    video, when there is one)."""
    given = list(given) if isinstance(given, (Sequence, np.ndarray)) and not isinstance(given, str) else [given]
    if not given or not all(
        isinstance(t, (int, np.integer)) and not isinstance(t, bool) and 0 <= t < num_frames for t in given
    ):
        raise InputError(
            f"{source}: " * (source is not None) + f"reference_frames={given} must be a list of frame "
            f"indices in 0..{num_frames - 1} (e.g. reference_frames=[0])"
        )
    return [int(t) for t in given]


def decode_ab(probs: torch.Tensor, quantizer: ColorQuantizer, decode: Decode = "expected") -> torch.Tensor:
    """Color-bin distributions ``K H W`` -> ab ``H W 2`` (through `ColorQuantizer.decode`, the one decoder).

    expected: sum_k p_k centroid_k (smooth, may desaturate where the pointer is unsure);
    argmax: the centroid of the most likely bin (saturated, piecewise constant).
    """
    if decode not in ("expected", "argmax"):
        raise InputError(f"decode={decode!r} is not known: use decode=expected or decode=argmax")
    p = probs / probs.sum(dim=0, keepdim=True).clamp_min(1e-8)  # K H W, sums to 1 per pixel
    return quantizer.decode(p, argmax=decode == "argmax").permute(1, 2, 0)  # H W 2


class Colorizer:
    """Colorize a gray video from color reference frames through the shared propagator.

    embedder: an EmbeddingNet (``gray B T 1 H W -> B T D h w``) or a 2D embedder with ``embed_frames`` and
    ``stride`` (see `vidcolor.inference`, which decides how frames are embedded at inference);
    propagator: a `vidcolor.propagate.Propagator` (window N, temperature T, ...);
    centroids: ``K 2`` Lab ab color-bin centres (the k-means bins the net was trained with).
    """

    def __init__(self, embedder, propagator, centroids, decode: Decode = "expected", progress: bool = False):
        if decode not in ("expected", "argmax"):
            raise InputError(f"decode={decode!r} is not known: use decode=expected or decode=argmax")
        if input_kind(embedder) != "gray":  # it would see the colors it is asked to predict
            raise InputError(
                "colorization needs an embedder fed gray frames (embedder.input=gray): an rgb "
                "embedder sees the colors it is to predict"
            )
        self.embedder = embedder
        self.propagator = propagator
        self.centroids = torch.as_tensor(np.asarray(centroids), dtype=torch.float32)  # K 2
        self.quantizer = ColorQuantizer(self.centroids)
        self.decode = decode
        self.progress = progress

    def encode(self, reference: np.ndarray, grid_hw: tuple[int, int]) -> torch.Tensor:
        """A color reference ``uint8 H W 3`` -> one-hot color-bin labels on the feature grid ``K h w``."""
        ab = torch.from_numpy(np.ascontiguousarray(rgb_to_lab(reference)[..., 1:]))  # H W 2
        onehot = self.quantizer.one_hot(ab.permute(2, 0, 1)[None])[0].float()  # K H W
        return labels_to_grid(onehot, grid_hw)  # K h w (area down)

    def propagate(self, frames: np.ndarray, references: Mapping[int, np.ndarray] | None = None) -> torch.Tensor:
        """Color-bin distributions at the feature grid for every frame: ``T K h w``."""
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise InputError(f"frames must be uint8 T H W 3, got {frames.dtype} {frames.shape}")
        T, H, W = frames.shape[:3]
        refs = dict(references) if references else {0: frames[0]}
        for t, ref in refs.items():
            if not 0 <= t < T:
                raise InputError(f"reference frame {t} is outside the video (0..{T - 1}): fix reference_frames")
            if np.asarray(ref).shape != (H, W, 3):
                raise InputError(f"reference frame {t} is {np.asarray(ref).shape}, the video is {(H, W, 3)}")
        gray, grid_hw = propagator_input(self.embedder, frames, self.propagator)  # T 1 H' W' in [-1, 1]
        starts = sorted(refs)
        out: list[torch.Tensor | None] = [None] * T
        with torch.no_grad():
            # backwards from the first reference to frame 0
            if starts[0] > 0:
                idx = list(range(starts[0], -1, -1))
                self._run(gray, idx, self.encode(refs[starts[0]], grid_hw), out)
            # forwards from each reference up to the next one (exclusive)
            for i, s in enumerate(starts):
                end = starts[i + 1] if i + 1 < len(starts) else T
                self._run(gray, list(range(s, end)), self.encode(refs[s], grid_hw), out)
        return torch.stack(out)  # T K h w

    def _run(self, gray: torch.Tensor, idx: list[int], labels0: torch.Tensor, out: list) -> None:
        """Propagate ``labels0`` (the labels of frame idx[0]) along the frames ``idx`` (in that order)."""
        segment = gray[idx]  # t 1 H W
        for t, labels in zip(
            idx, propagate_video(self.embedder, segment, labels0, self.propagator, progress=self.progress)
        ):
            out[t] = labels.detach().float().cpu()  # K h w

    def __call__(self, frames: np.ndarray, references: Mapping[int, np.ndarray] | None = None) -> np.ndarray:
        """frames ``uint8 T H W 3`` (only their L is used); references {frame index: ``uint8 H W 3``}, default
        {0: frames[0]}. Returns the colorized video ``uint8 T H W 3`` (each frame's own L, propagated ab)."""
        probs = self.propagate(frames, references)  # T K h w
        T, H, W = frames.shape[:3]
        L = rgb_to_lab(frames)[..., :1]  # T H W 1
        out = np.empty_like(frames)
        for t in range(T):
            ab = decode_ab(grid_to_image(probs[t], (H, W)), self.quantizer, self.decode)  # H W 2
            out[t] = lab_to_rgb(np.concatenate([L[t], ab.cpu().numpy()], axis=-1).astype(np.float32))
        return out
