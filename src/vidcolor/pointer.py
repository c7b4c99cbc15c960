"""The pointer of the paper (Eq. 1-2): ONE implementation, used by the loss and by the propagator.

    A_ij = exp(f_i . f_j / T) / sum_k exp(f_k . f_j / T)        (Eq. 2, with the inference temperature T)
    y_j  = sum_i A_ij c_i                                       (Eq. 1)

i runs over all positions of all reference frames, j over target positions. T = 1 in training.
"""

from __future__ import annotations

import functools

import torch


def affinity_logits(f_ref: torch.Tensor, f_tgt: torch.Tensor, temperature: float = 1.0) -> torch.Tensor:
    """Pre-softmax similarities.

    f_ref: ``B D M`` reference embeddings (M = positions of all reference frames, flattened).
    f_tgt: ``B D Q`` target embeddings (Q = target positions).
    returns ``B Q M`` = f_j . f_i / T.
    """
    return torch.einsum("bdq,bdm->bqm", f_tgt, f_ref) / temperature


def pointer(f_ref: torch.Tensor, f_tgt: torch.Tensor, temperature: float = 1.0) -> torch.Tensor:
    """A: ``B Q M``, each row (one target position) a distribution over the reference positions."""
    return affinity_logits(f_ref, f_tgt, temperature).softmax(dim=-1)


def copy_labels(A: torch.Tensor, labels_ref: torch.Tensor) -> torch.Tensor:
    """Eq. 1. A: ``B Q M``; labels_ref: ``B K M`` (one-hot colors, instance or keypoint maps) -> ``B K Q``."""
    return torch.einsum("bqm,bkm->bkq", A, labels_ref)


def perplexity(A: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """exp(entropy) of each pointer row: ``... M`` distributions -> ``...`` (1 = one position, M = uniform).

    How many reference positions a target position effectively copies from: a diagnostic of sharpness."""
    return torch.exp(-(A * (A + eps).log()).sum(dim=-1))


# --------------------------------------------------------------------------------------------------------------
# Inference forms (the propagator). All compute y = sum_i A_ij c_i with
#     A_ij = softmax_i over the admitted context positions of f_i . f_j / T,
# optionally keeping only the k largest logits per target position ("top-k", softmax among them) and admitting only
# context positions within a radius of the target position ("local"). The dense `masked_pointer` is the reference;
# `copy_labels_chunked` and `copy_labels_local` must match it (tests/test_pointer_fast.py).
# Grid positions are flattened row-major: p = y * w + x; context positions frame-major: m = n * (h * w) + p.
# --------------------------------------------------------------------------------------------------------------

RADIUS_SHAPES = ("square", "disc", "disc_open")


def _keep_topk(logits: torch.Tensor, topk: int | None, ties: bool = False) -> torch.Tensor:
    """Set all but the `topk` largest logits of each row (last dim) to -inf (ties: torch.topk's pick; ties=True:
    every logit equal to the k-th is kept too, DINO's ``aff[aff < kth] = 0``)."""
    if topk is None or topk >= logits.shape[-1]:
        return logits
    if ties:
        kth = logits.topk(topk, dim=-1).values[..., -1:]
        return logits.masked_fill(logits < kth, float("-inf"))
    idx = logits.topk(topk, dim=-1).indices
    return torch.full_like(logits, float("-inf")).scatter(-1, idx, logits.gather(-1, idx))


def radius_mask(
    grid_hw: tuple[int, int], num_frames: int, radius: int, shape: str = "square", num_global: int = 0
) -> torch.Tensor:
    """Which context positions each target position may attend to: ``bool Q M``, Q = h*w, M = num_frames*h*w.

    square: |dy| <= r and |dx| <= r ((2r+1)^2 positions); disc: dy^2 + dx^2 <= r^2; disc_open: < r^2 (grid cells,
    row-major).
    The first `num_global` context frames are admitted everywhere (CRW's "long memory" first frame).
    """
    h, w = grid_hw
    yy, xx = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    dy = yy.reshape(-1, 1) - yy.reshape(1, -1)  # Q P
    dx = xx.reshape(-1, 1) - xx.reshape(1, -1)
    near = within_radius(dy, dx, radius, shape)  # Q P
    frames = [torch.ones_like(near)] * num_global + [near] * (num_frames - num_global)
    return torch.cat(frames, dim=1)  # Q M


def radius_reach(radius: int, shape: str) -> int:
    """The largest |dy| (= |dx|) `within_radius` admits: r, or r - 1 for the open disc (d^2 < r^2), 0 for r = 0
    there (no cell at all): how far a tile's band must reach."""
    return max(0, radius - 1) if shape == "disc_open" else radius


def within_radius(dy: torch.Tensor, dx: torch.Tensor, radius: int, shape: str) -> torch.Tensor:
    """Offsets (dy, dx) in grid cells -> bool: inside the square |dy|, |dx| <= r, the disc dy^2 + dx^2 <= r^2 or
    the open disc dy^2 + dx^2 < r^2 (CRW's test.py: Euclidean distance < r)."""
    if shape == "square":
        return (dy.abs() <= radius) & (dx.abs() <= radius)
    if shape == "disc":
        return dy * dy + dx * dx <= radius * radius
    if shape == "disc_open":
        return dy * dy + dx * dx < radius * radius
    raise ValueError(f"radius shape must be one of {RADIUS_SHAPES}, got {shape!r}")


def masked_pointer(
    f_ref: torch.Tensor,
    f_tgt: torch.Tensor,
    temperature: float = 1.0,
    topk: int | None = None,
    mask: torch.Tensor | None = None,
    ties: bool = False,
) -> torch.Tensor:
    """Dense reference A: ``B Q M`` (materializes Q x M: small inputs, tests and benchmarks only).

    f_ref ``B D M``, f_tgt ``B D Q``; mask ``bool Q M`` (False -> logit -inf, applied before top-k);
    topk: keep the k largest logits per row and softmax among them (the others get weight 0); ties: also those
    equal to the k-th.
    """
    logits = affinity_logits(f_ref, f_tgt, temperature)  # B Q M
    if mask is not None:
        logits = logits.masked_fill(~mask, float("-inf"))
    return _keep_topk(logits, topk, ties).softmax(dim=-1)


def _auto_rows(num_ref: int, budget_elems: int = 1 << 22) -> int:
    """Query rows per chunk so one chunk of logits holds about `budget_elems` floats (16 MiB in float32)."""
    return max(1, budget_elems // max(1, num_ref))


def copy_labels_chunked(
    f_ref: torch.Tensor,
    f_tgt: torch.Tensor,
    labels_ref: torch.Tensor,
    temperature: float = 1.0,
    topk: int | None = None,
    chunk_size: int | None = None,
    ties: bool = False,
) -> torch.Tensor:
    """Eq. 1-2 over query chunks, never holding Q x M: ``B K Q``.

    f_ref ``B D M``, f_tgt ``B D Q``, labels_ref ``B K M``; chunk_size = target rows per chunk (None: ~16 MiB of
    logits per chunk). Same result as ``copy_labels(masked_pointer(f_ref, f_tgt, T, topk), labels_ref)``.
    """
    B, K, M = labels_ref.shape
    rows = chunk_size or _auto_rows(M)
    out = labels_ref.new_empty(B, K, f_tgt.shape[-1])  # B K Q
    for q0 in range(0, f_tgt.shape[-1], rows):
        logits = affinity_logits(f_ref, f_tgt[:, :, q0 : q0 + rows], temperature)  # B q M
        out[:, :, q0 : q0 + rows] = copy_from_logits(logits, labels_ref, topk, ties)
    return out


def copy_from_logits(logits: torch.Tensor, labels: torch.Tensor, topk: int | None, ties: bool = False) -> torch.Tensor:
    """logits ``B q M``, labels ``B K M`` -> ``B K q``; with top-k, gather only the k kept labels (ties: every
    logit equal to the k-th kept too, through the dense form)."""
    if topk is None or topk >= logits.shape[-1]:
        return torch.einsum("bqm,bkm->bkq", logits.softmax(dim=-1), labels)
    if ties:
        return torch.einsum("bqm,bkm->bkq", _keep_topk(logits, topk, True).softmax(dim=-1), labels)
    vals, idx = logits.topk(topk, dim=-1)  # B q k
    weights = vals.softmax(dim=-1)  # B q k
    B, q, k = idx.shape
    picked = labels.gather(2, idx.reshape(B, 1, q * k).expand(-1, labels.shape[1], -1))  # B K q*k
    return (picked.reshape(B, -1, q, k) * weights.unsqueeze(1)).sum(-1)  # B K q


def copy_labels_local(
    f_ref: torch.Tensor,
    f_tgt: torch.Tensor,
    labels_ref: torch.Tensor,
    temperature: float,
    radius: int,
    topk: int | None = None,
    shape: str = "square",
    num_global: int = 0,
    tile: int = 8,
    ties: bool = False,
) -> torch.Tensor:
    """Eq. 1-2 restricted to a neighbourhood of radius r on the feature grid: ``K h w``.

    f_ref ``N D h w`` (context frames), f_tgt ``D h w``, labels_ref ``N K h w``. A target position (y, x) attends
    to context positions within the radius (see `radius_mask`) of (y, x) in every context frame, except the first
    `num_global` frames, which it attends to everywhere. Works per tile of tile x tile target positions against
    the band of context rows/columns it can reach, so the cost grows with the radius, not with the frame size.
    Same result as the dense `masked_pointer` with `radius_mask` (and top-k over the whole admitted context).

    The context is held position-major (``h w N D``): a band's rows are then contiguous ``(b_w N) x D`` blocks,
    so a tile's logits ``b_h b_w L q`` come from one batched GEMM without copying the band. With top-k, each
    tile's k best come from `topk_by_groups`, the global frames' k best from one pass over all targets
    (`global_topk`), and the k best of those 2k are kept: the top-k of the whole admitted context.

    ties (DINO's rule, no global frames): every admitted logit equal to the k-th is kept too, and the logits are
    formed as (f_i . f_j) / T, the dot product first, as DINO's script forms them: the k+1 best are searched and the
    few targets whose (k+1)-th equals their k-th are redone from their tile's logits.
    """
    if ties and num_global:
        raise ValueError("copy_labels_local: ties with radius-exempt (global) frames is not implemented")
    N, D, h, w = f_ref.shape
    K = labels_ref.shape[1]
    r = int(radius)
    reach = radius_reach(r, shape)  # band margin: the farthest admitted row
    f_ref, labels_ref = f_ref.permute(2, 3, 0, 1), labels_ref.permute(2, 3, 0, 1)  # h w N D / h w N K
    glob_f = f_ref[:, :, :num_global].reshape(-1, D)  # h*w*G D
    glob_l = labels_ref[:, :, :num_global].reshape(-1, K)  # h*w*G K
    if ties and not num_global and f_ref.is_contiguous():
        loc_f = f_ref  # h w L D already (Embeddings' memory)
    else:
        loc_f = f_ref.new_empty(h, w, N - num_global, D)  # h w L D, contiguous whatever f_ref's memory
        if ties:
            loc_f.copy_(f_ref[:, :, num_global:])  # (f_i . f_j) / T, below
        else:
            torch.div(f_ref[:, :, num_global:], temperature, out=loc_f)  # (f_i / T) . f_j, as the dense reference
    loc_l = labels_ref[:, :, num_global:].contiguous()  # h w L K
    L = loc_f.shape[2]
    if topk is not None and num_global:
        glob_v, glob_y = global_topk(glob_f, f_tgt.reshape(D, -1), glob_l, temperature, topk)
        glob_v, glob_y = glob_v.view(h, w, -1), glob_y.view(h, w, -1, K)  # h w k / h w k K
    out = labels_ref.new_empty(K, h, w)
    for y0 in range(0, h, tile):
        y1, by0, by1 = min(y0 + tile, h), max(0, y0 - reach), min(h, y0 + tile + reach)
        for x0 in range(0, w, tile):
            x1, bx0, bx1 = min(x0 + tile, w), max(0, x0 - reach), min(w, x0 + tile + reach)
            q = f_tgt[:, y0:y1, x0:x1].reshape(D, -1)  # D q
            nq, bh, bw = q.shape[1], by1 - by0, bx1 - bx0
            band = loc_f[by0:by1, bx0:bx1].reshape(bh, bw * L, D)  # a view: rows of b_w*L x D
            logits = torch.matmul(band, q).view(bh, bw, L, nq)  # b_h b_w L q
            if ties:
                logits.div_(temperature)
            logits.add_(local_tile_bias((y0, y1, x0, x1), (by0, by1, bx0, bx1), r, shape, logits.dtype))
            if topk is None:  # outside the radius: -inf
                logits = logits.view(-1, nq)  # b q
                labels = loc_l[by0:by1, bx0:bx1].reshape(-1, K)  # b K
                if num_global:
                    logits = torch.cat([glob_f @ q / temperature, logits])  # h*w*G + b, q
                    labels = torch.cat([glob_l, labels])
                y = copy_from_logits(logits.T[None], labels.T[None], None)[0]  # K q
            else:
                vals, idx = topk_by_groups(logits.view(-1, nq), topk + int(ties))  # q k: entries (r, c, f)
                if ties:
                    tied = (vals[:, topk] == vals[:, topk - 1]).nonzero()[:, 0] if vals.shape[1] > topk else []
                    vals, idx = vals[:, :topk], idx[:, :topk]
                picked = rows_at(loc_l[by0:by1, bx0:bx1], idx)  # q k K
                if num_global:
                    vals = torch.cat([glob_v[y0:y1, x0:x1].reshape(nq, -1), vals], dim=1)  # q 2k
                    picked = torch.cat([glob_y[y0:y1, x0:x1].reshape(nq, -1, K), picked], dim=1)  # q 2k K
                    vals, j = vals.topk(min(topk, vals.shape[1]), dim=-1)  # q k
                    picked = picked.gather(1, j.unsqueeze(-1).expand(-1, -1, K))  # q k K
                y = (picked.permute(2, 0, 1).contiguous() * vals.softmax(dim=-1)).sum(-1)  # K q
                if ties and len(tied):  # rare: redo them with every tie
                    band_l = loc_l[by0:by1, bx0:bx1].reshape(-1, K)  # b K
                    sub = logits.view(-1, nq)[:, tied].T[None]  # 1 t b
                    y[:, tied] = copy_from_logits(sub, band_l.T[None], topk, True)[0]
            out[:, y0:y1, x0:x1] = y.reshape(K, y1 - y0, x1 - x0)
    return out


def topk_by_groups(logits: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """``torch.topk`` of every column of ``N q`` logits (N entries of each of q targets) -> values ``q k`` and
    their entry indices ``q k`` in [0, N) (ties aside, the same k entries; rows of -inf stay -inf).

    Searched by groups: the N entries are split into N/S groups of S (group g = entries g, g + N/S, ...); the k
    largest entries lie in the k groups with the largest maxima (each group holding one of them has its maximum
    >= the k-th largest, and at most k groups do). So one max-reduction over S, a top-k over the N/S group maxima
    and a top-k over the S*k entries of the chosen groups replace a selection over all N entries. S: the largest
    divisor of N that leaves >= 64 k groups (torch.topk's faster partial-sort path); 1 (the plain top-k) if none.
    """
    N, q = logits.shape
    k = min(k, N)
    S = group_size(N, k)
    if S == 1:
        return logits.T.topk(k, dim=-1)  # q k
    G = N // S
    groups = logits.view(S, G, q)
    best = groups.amax(dim=0).T.topk(k, dim=-1).indices  # q k: the groups to search
    cand = groups.gather(1, best.T.unsqueeze(0).expand(S, k, q))  # S k q: their entries
    vals, j = cand.view(S * k, q).T.topk(k, dim=-1)  # q k
    return vals, j // k * G + best.gather(1, j % k)


@functools.lru_cache(maxsize=256)
def group_size(N: int, k: int) -> int:
    """The largest divisor S of N with N / S >= 64 k (1 if none): the group size of `topk_by_groups`."""
    return next(s for s in range(max(1, N // (64 * max(k, 1))), 0, -1) if N % s == 0)


def global_topk(
    glob_f: torch.Tensor, f_tgt: torch.Tensor, glob_l: torch.Tensor, temperature: float, topk: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Every target's k best over the global frames, in chunks of up to 256 targets (~8 MiB of logits at most):
    glob_f ``M D`` (M = h*w*G context positions), f_tgt ``D Q``, glob_l ``M K`` -> logits ``Q k`` (/ T), labels
    ``Q k K``. Selected before the division by T (which keeps the order), so only the k chosen logits are divided:
    (f_i . f_j) / T, as the dense reference computes them."""
    vals, labels = [], []
    rows = max(16, min(256, (1 << 21) // max(1, glob_f.shape[0])))
    for q0 in range(0, f_tgt.shape[1], rows):
        v, idx = topk_by_groups(glob_f @ f_tgt[:, q0 : q0 + rows], topk)  # q k: entries of M
        vals.append(v / temperature)
        labels.append(rows_at(glob_l, idx))  # q k K
    return torch.cat(vals), torch.cat(labels)


def rows_at(table: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """table ``... K`` (rows of K), idx ``q k`` flat row indices -> ``q k K`` (index_select: no advanced indexing)."""
    K = table.shape[-1]
    return table.reshape(-1, K).index_select(0, idx.reshape(-1)).view(*idx.shape, K)


@functools.lru_cache(maxsize=4096)
def local_tile_bias(
    tile: tuple[int, int, int, int], band: tuple[int, int, int, int], radius: int, shape: str, dtype: torch.dtype
) -> torch.Tensor:
    """``b_h b_w 1 q``: 0 where a target cell of `tile` (y0, y1, x0, x1) may attend to a cell of `band`, -inf
    elsewhere.

    The same for every frame of a video (it depends only on the geometry), so it is built once and cached:
    `local_tile_bias.__wrapped__` is the uncached form (benchmarks)."""
    qy, qx = grid_coords(*tile)
    cy, cx = grid_coords(*band)
    near = within_radius(cy[:, None] - qy[None], cx[:, None] - qx[None], radius, shape)  # b q
    bias = torch.zeros(len(cy), len(qy), dtype=dtype).masked_fill_(~near, float("-inf"))
    return bias.view(band[1] - band[0], band[3] - band[2], 1, len(qy))


def grid_coords(y0: int, y1: int, x0: int, x1: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Row-major (y, x) of the grid cells of [y0, y1) x [x0, x1), flattened."""
    yy, xx = torch.meshgrid(torch.arange(y0, y1), torch.arange(x0, x1), indexing="ij")
    return yy.reshape(-1), xx.reshape(-1)
