"""Plain-torch transcriptions of the two label-propagation loops the field copies, kept in one place.

Slow on purpose: they are the references that the `dino` and `crw` presets of the one `Propagator` are tested
(tests/test_protocols.py) and benchmarked (scripts/bench_protocols.py) against. Each follows its script's loop step
by step (our own rewrite, in its own naive form: dense affinities over every pair of positions, Python loops where
the script has them), on features given as ``T D h w`` (frame t's feature map, row-major positions) and soft label
maps ``K h w`` on the same grid.

* DINO (facebookresearch/dino, eval_video_segmentation.py, after UVC): `dino_first_labels`, `dino_loop`,
  `dino_mask`, `dino_frame_input`.
* CRW (ajabri/videowalk, code/test.py with utils/test_utils.py): `crw_loop`, `crw_mask`.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch
import torch.nn.functional as F

# ---------------------------------------------------------------------------------------------------------------
# DINO
# ---------------------------------------------------------------------------------------------------------------


def dino_size(image_hw: tuple[int, int], short: int = 480, multiple: int = 64) -> tuple[int, int]:
    """(th, tw) of DINO's read_frame: the short side `short`, the other floor(short * long / short_px / 64) * 64."""
    h, w = image_hw
    if h > w:
        return int((short * h / w) // multiple * multiple), short
    return short, int((short * w / h) // multiple * multiple)


def dino_frame_input(
    frame_rgb: np.ndarray, short: int = 480, multiple: int = 64, mean=(0.485, 0.456, 0.406), std=(0.229, 0.224, 0.225)
) -> torch.Tensor:
    """read_frame: ``uint8 H W 3`` RGB -> ``float32 3 th tw``: cv2.resize (bilinear) of the BGR image as read, /255,
    back to RGB, minus mean, over std, channel by channel (DINO itself passes std 0.228 for red)."""
    import cv2

    bgr = np.ascontiguousarray(frame_rgb[:, :, ::-1])
    th, tw = dino_size(bgr.shape[:2], short, multiple)
    img = cv2.resize(bgr, (tw, th)).astype(np.float32) / 255.0
    img = torch.from_numpy(np.transpose(img[:, :, ::-1].copy(), (2, 0, 1))).float()
    for c in range(3):
        img[c].sub_(mean[c])
        img[c].div_(std[c])
    return img


def dino_first_labels(mask: np.ndarray, grid_hw: tuple[int, int]) -> torch.Tensor:
    """read_seg: the first mask (object ids ``H W``) resized to the grid by PIL's nearest neighbour, then one-hot:
    ``float32 K h w`` with K = the largest id left on the grid + 1."""
    from PIL import Image

    small = np.array(Image.fromarray(mask.astype(np.uint8)).resize((grid_hw[1], grid_hw[0]), 0))
    small = torch.from_numpy(small.copy()).long()
    K = int(small.max()) + 1
    one_hot = torch.zeros(small.numel(), K).scatter_(1, small.view(-1, 1), 1)
    return one_hot.view(*grid_hw, K).permute(2, 0, 1)


def dino_neighbourhood(h: int, w: int, size: int) -> torch.Tensor:
    """restrict_neighborhood: ``(h*w) x (h*w)`` ones where the source lies in the (2*size+1)^2 square of the query,
    filled cell by cell in four Python loops, as the script does."""
    mask = torch.zeros(h, w, h, w)
    for i in range(h):
        for j in range(w):
            for p in range(2 * size + 1):
                for q in range(2 * size + 1):
                    y, x = i - size + p, j - size + q
                    if y < 0 or y >= h or x < 0 or x >= w:
                        continue
                    mask[i, j, y, x] = 1
    return mask.reshape(h * w, h * w)


def dino_loop(
    feats: torch.Tensor,
    first_labels: torch.Tensor,
    n_last_frames: int = 7,
    size: int = 12,
    topk: int = 5,
    temperature: float = 0.1,
) -> Iterator[torch.Tensor]:
    """eval_video_tracking_davis + label_propagation: yields the soft map ``K h w`` of frames 1 .. T-1.

    feats ``T D h w`` as extracted (not normalized: each step normalizes, as the script), taken as the script's
    tokens (``hw D`` per frame, contiguous), so that its normalizations run in its memory order: the target's over
    contiguous dims, the stacked sources' (``n D hw``) over strided ones; first_labels ``K h w``.
    Context: the first frame and a queue of the n previous frames with their soft maps; affinity exp(cos / 0.1) in
    every context frame, times the neighbourhood mask, the k largest jointly over all context positions kept (all
    values >= the k-th), normalized to sum 1 per query, labels = segs @ aff."""
    T, D, h, w = feats.shape

    def extract_feature(t: int) -> torch.Tensor:
        # the tokens as DINO's extract_feature returns them: ``hw D``, contiguous (out[0].reshape(h, w, dim)
        # .reshape(-1, dim)); the memory order decides the float order of the normalizations below
        return feats[t].permute(1, 2, 0).reshape(h * w, D).contiguous()

    frame1_feat = extract_feature(0).T  # D hw (a view), as the script
    queue: list[tuple[torch.Tensor, torch.Tensor]] = []
    mask = None
    for t in range(1, T):
        used_feats = [frame1_feat] + [f for f, _ in queue]
        used_segs = [first_labels[None]] + [s for _, s in queue]
        feat_tar = extract_feature(t)  # hw D
        return_feat_tar = feat_tar.T  # D hw, kept unnormalized
        n = len(used_feats)
        sources = F.normalize(torch.stack(used_feats), dim=1, p=2)  # n D hw (contiguous)
        tar = F.normalize(feat_tar, dim=1, p=2).unsqueeze(0).repeat(n, 1, 1)  # n hw D
        aff = torch.exp(torch.bmm(tar, sources) / temperature)  # n hw (query) x hw (source)
        if size > 0:
            if mask is None:
                mask = dino_neighbourhood(h, w, size).unsqueeze(0)
            aff *= mask
        aff = aff.transpose(2, 1).reshape(-1, h * w)  # n*hw (source) x hw (query)
        tk_val, _ = torch.topk(aff, dim=0, k=topk)
        tk_val_min, _ = torch.min(tk_val, dim=0)
        aff[aff < tk_val_min] = 0
        aff = aff / torch.sum(aff, keepdim=True, axis=0)
        segs = torch.cat(used_segs)  # n K h w
        K = segs.shape[1]
        segs = segs.reshape(n, K, -1).transpose(2, 1).reshape(-1, K).T  # K n*hw
        seg_tar = torch.mm(segs, aff).reshape(1, K, h, w)
        if len(queue) == n_last_frames:
            queue.pop(0)
        queue.append((return_feat_tar, seg_tar.clone()))
        yield seg_tar[0]


def dino_mask(seg: torch.Tensor, patch_size: int, frame_hw: tuple[int, int]) -> np.ndarray:
    """The output of one frame: ``K h w`` -> ``uint8 H W`` ids: bilinear up by the patch size, norm_mask (each
    channel with max > 0 shifted by its min and divided by its new max), torch.max over channels, PIL nearest resize
    to the frame size."""
    from PIL import Image

    up = F.interpolate(
        seg[None], scale_factor=patch_size, mode="bilinear", align_corners=False, recompute_scale_factor=False
    )[0]
    for c in range(up.shape[0]):
        ch = up[c, :, :]
        if ch.max() > 0:
            ch = ch - ch.min()
            ch = ch / ch.max()
            up[c, :, :] = ch
    _, ids = torch.max(up, dim=0)
    ids = np.array(ids.squeeze().cpu(), dtype=np.uint8)
    return np.array(Image.fromarray(ids).resize((frame_hw[1], frame_hw[0]), 0))


# ---------------------------------------------------------------------------------------------------------------
# CRW
# ---------------------------------------------------------------------------------------------------------------


def crw_radius_mask(h: int, w: int, radius: float) -> torch.Tensor:
    """MaskedAttention.make, flattened: ``(h*w) x (h*w)`` 0 where the Euclidean distance of the two cells is < radius,
    -1e10 elsewhere (the additive form test.py makes of it)."""
    gx, gy = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    dist = ((gx[None, None] - gx[:, :, None, None]) ** 2 + (gy[None, None] - gy[:, :, None, None]) ** 2).float() ** 0.5
    near = (dist < radius).float().reshape(h * w, h * w)
    near[near == 0] = -1e10
    near[near == 1] = 0
    return near


def crw_loop(
    feats: torch.Tensor,
    first_labels: torch.Tensor,
    n_context: int = 20,
    topk: int = 10,
    radius: float = 12,
    temperature: float = 0.05,
    query_chunk: int = 100,
) -> Iterator[torch.Tensor]:
    """test.py's propagation: yields the soft map ``K h w`` of frames 1 .. T-1.

    All features L2-normalized first; the video padded in front with n_context copies of frame 0 (labels too); the
    keys of target t: the first frame (long memory, no radius) + the n_context frames before it in the padded video
    (radius mask added); logits (f_key . f_query + mask) / T over every key position, in chunks of query positions
    (mem_efficient_batched_affinity); top-k over all key positions of all key frames together, softmax among them;
    the prediction (a weighted sum of the k labels) is the target's label from then on."""
    T, D, h, w = feats.shape
    K = first_labels.shape[0]
    feats = F.normalize(feats, dim=1)
    padded = torch.cat([feats[:1].repeat(n_context, 1, 1, 1), feats]).reshape(n_context + T, D, h * w)
    lbls = torch.zeros(n_context + T, h, w, K)
    lbls[: n_context + 1] = first_labels.permute(1, 2, 0)
    mask = crw_radius_mask(h, w, radius)  # hw (key) x hw (query)
    for t in range(1, T):
        key_idx = [0] + [t + i for i in range(n_context)]  # padded indices
        keys = padded[key_idx]  # n D hw
        query = padded[n_context + t]  # D hw
        ws, ids = [], []
        for q0 in range(0, h * w, query_chunk):
            A = torch.einsum("ndm,dq->nmq", keys, query[:, q0 : q0 + query_chunk])  # n hw_key q
            A[1:] += mask[:, q0 : q0 + query_chunk]
            A = A.reshape(-1, A.shape[-1])
            A /= temperature
            weights, idx = torch.topk(A, topk, dim=0)
            ws.append(F.softmax(weights, dim=0))
            ids.append(idx)
        W, idx = torch.cat(ws, dim=-1), torch.cat(ids, dim=-1)  # k hw
        ctx = lbls[key_idx].flatten(0, 2).transpose(0, 1)  # K n*hw
        pred = (ctx[:, idx] * W[None]).sum(1).view(K, h, w)
        lbls[n_context + t] = pred.permute(1, 2, 0)
        yield pred


def crw_mask(pred: torch.Tensor, frame_hw: tuple[int, int]) -> np.ndarray:
    """dump_predictions: ``K h w`` -> ``uint8 H W``: cv2.resize (bilinear) of the h w K map to the frame size,
    arg-max."""
    import cv2

    dist = cv2.resize(np.ascontiguousarray(pred.permute(1, 2, 0).numpy()), (frame_hw[1], frame_hw[0]))
    if dist.ndim == 2:
        dist = dist[:, :, None]
    return np.argmax(dist, axis=-1).astype(np.uint8)
