"""Fast paths of the pointer (chunked, local) against the dense float32 reference on random inputs."""

import pytest
import torch

from vidcolor.pointer import (
    copy_labels,
    copy_labels_chunked,
    copy_labels_local,
    masked_pointer,
    pointer,
    radius_mask,
    topk_by_groups,
)


def _flat(x):
    """N C h w -> 1 C N*h*w (frame-major flattening of the context)."""
    return x.permute(1, 0, 2, 3).reshape(1, x.shape[1], -1)


@pytest.mark.parametrize("topk", [None, 1, 7])
@pytest.mark.parametrize("chunk", [1, 5, 13, None])
def test_chunked_matches_dense(topk, chunk):
    g = torch.Generator().manual_seed(0)
    f_ref, f_tgt = torch.randn(2, 8, 50, generator=g), torch.randn(2, 8, 23, generator=g)
    labels = torch.rand(2, 3, 50, generator=g)
    want = copy_labels(masked_pointer(f_ref, f_tgt, 0.5, topk=topk), labels)
    got = copy_labels_chunked(f_ref, f_tgt, labels, 0.5, topk=topk, chunk_size=chunk)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)


def test_masked_pointer_without_options_is_the_pointer():
    f_ref, f_tgt = torch.randn(1, 4, 9), torch.randn(1, 4, 5)
    torch.testing.assert_close(masked_pointer(f_ref, f_tgt, 0.3), pointer(f_ref, f_tgt, 0.3))


def test_topk_keeps_exactly_k_and_rows_sum_to_one():
    A = masked_pointer(torch.randn(1, 6, 40), torch.randn(1, 6, 11), 0.5, topk=4)
    assert ((A > 0).sum(-1) == 4).all()
    torch.testing.assert_close(A.sum(-1), torch.ones(1, 11))


def test_topk_keeps_the_largest_logits():
    f_ref, f_tgt = torch.randn(1, 6, 40), torch.randn(1, 6, 11)
    A = masked_pointer(f_ref, f_tgt, 0.5, topk=3)
    top = torch.einsum("bdq,bdm->bqm", f_tgt, f_ref).topk(3, dim=-1).indices
    assert torch.equal((A > 0), torch.zeros_like(A, dtype=torch.bool).scatter(-1, top, True))


@pytest.mark.parametrize("shape", ["square", "disc"])
def test_radius_mask_shapes(shape):
    m = radius_mask((9, 9), num_frames=2, radius=2, shape=shape)  # Q M
    centre = 4 * 9 + 4
    window = m[centre, 81:].reshape(9, 9)  # second frame, around (4, 4)
    assert window.sum() == (25 if shape == "square" else 13)  # 5x5 square / disc of r=2: 13 cells
    assert window[2, 2] == (shape == "square")  # corner (dy=dx=2): square only
    corner = m[0, :81].reshape(9, 9)  # target (0, 0): clipped at the border
    assert corner.sum() == (9 if shape == "square" else 6)


def test_radius_mask_global_frames_see_everything():
    m = radius_mask((5, 6), num_frames=3, radius=1, num_global=1)
    assert m[:, :30].all() and not m[:, 30:].all()


@pytest.mark.parametrize("topk", [None, 1, 5])  # 1: the bands of radius >= 2 are searched by groups
@pytest.mark.parametrize("shape", ["square", "disc", "disc_open"])  # disc_open: bands reach r - 1 only
@pytest.mark.parametrize("num_global", [0, 1, 3])  # 3: every context frame global (the second frame of a video)
@pytest.mark.parametrize("radius,tile", [(0, 3), (1, 4), (2, 3), (3, 8), (20, 5)])
def test_local_matches_dense_with_mask(topk, shape, num_global, radius, tile):
    # 11 x 13 grid, tiles that do not divide it: exercises every border
    if shape == "disc_open" and radius == 0 and num_global == 0:
        pytest.skip("d^2 < 0 admits no position at all: no distribution to compare (NaN in both)")
    g = torch.Generator().manual_seed(radius * 10 + tile)
    N, D, K, h, w = 3, 6, 4, 11, 13
    f_ref, f_tgt = torch.randn(N, D, h, w, generator=g), torch.randn(D, h, w, generator=g)
    labels = torch.rand(N, K, h, w, generator=g)
    mask = radius_mask((h, w), N, radius, shape, num_global)
    A = masked_pointer(_flat(f_ref), f_tgt.reshape(1, D, -1), 0.5, topk=topk, mask=mask)
    want = copy_labels(A, _flat(labels))[0].reshape(K, h, w)
    got = copy_labels_local(f_ref, f_tgt, labels, 0.5, radius, topk=topk, shape=shape, num_global=num_global, tile=tile)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("radius", [0, 1, 2, 5])
def test_radius_reach_bounds_every_admitted_offset(radius):
    from vidcolor.pointer import RADIUS_SHAPES, radius_reach, within_radius

    d = torch.arange(-radius - 2, radius + 3)
    dy, dx = torch.meshgrid(d, d, indexing="ij")
    for shape in RADIUS_SHAPES:
        near, reach = within_radius(dy, dx, radius, shape), radius_reach(radius, shape)
        assert not near[(dy.abs() > reach) | (dx.abs() > reach)].any()  # nothing beyond the band
        assert near[(dy == reach) & (dx == 0)].all() or not near.any()  # and the band is tight


@pytest.mark.parametrize("radius,tile", [(2, 3), (4, 5)])
def test_local_ties_on_position_major_context_equal_dense(radius, tile):
    """topk_ties with a context already in position-major memory (as Embeddings stacks it: read in place, not
    copied) gives the same labels as with a plain N D h w context, and the dense reference's."""
    g = torch.Generator().manual_seed(radius)
    N, D, K, h, w = 4, 6, 3, 10, 12
    f_ref, f_tgt = torch.randn(N, D, h, w, generator=g), torch.randn(D, h, w, generator=g)
    f_ref[2] = f_ref[1]  # exact ties at the k-th
    labels = torch.rand(N, K, h, w, generator=g)
    pos_major = f_ref.permute(2, 3, 0, 1).contiguous().permute(2, 3, 0, 1)  # N D h w view of h w N D memory
    got = copy_labels_local(pos_major, f_tgt, labels, 0.1, radius, topk=3, tile=tile, ties=True)
    plain = copy_labels_local(f_ref, f_tgt, labels, 0.1, radius, topk=3, tile=tile, ties=True)
    assert torch.equal(got, plain)
    A = masked_pointer(
        _flat(f_ref), f_tgt.reshape(1, D, -1), 0.1, topk=3, mask=radius_mask((h, w), N, radius), ties=True
    )
    torch.testing.assert_close(got, copy_labels(A, _flat(labels))[0].reshape(K, h, w), rtol=1e-5, atol=1e-6)


def test_local_recovers_the_masked_pointer_exactly():
    # identity labels (one channel per context position) make the output the pointer itself: A[q, m] = y[m, q]
    N, D, h, w, r = 2, 5, 6, 7, 1
    f_ref, f_tgt = torch.randn(N, D, h, w), torch.randn(D, h, w)
    M = N * h * w
    labels = torch.eye(M).reshape(M, N, h, w).permute(1, 0, 2, 3)  # N M h w
    got = copy_labels_local(f_ref, f_tgt, labels, 0.5, r, topk=4, tile=3).reshape(M, -1).T  # Q M
    assert ((got > 0).sum(-1) == 4).all()  # top-k keeps exactly k
    assert not (got > 0)[~radius_mask((h, w), N, r)].any()  # nothing outside the radius
    torch.testing.assert_close(got.sum(-1), torch.ones(h * w))  # rows sum to one


@pytest.mark.parametrize("k,N", [(1, 64), (2, 384), (3, 960), (3, 97), (5, 5), (4, 3)])  # 97: prime, no groups
def test_topk_by_groups_is_torch_topk(k, N):
    q = 6
    g = torch.Generator().manual_seed(k * 1000 + N)
    logits = torch.randn(N, q, generator=g)
    logits[:, 0] = float("-inf")  # a target with nothing admitted
    logits[1:, 1] = float("-inf")  # one entry admitted: fewer than k
    if N >= 64:
        logits[N // 2 : N // 2 + k, 2] = 9.0 + torch.arange(float(k))  # the k best side by side
        logits[:: N // k, 3][:k] = 9.0 + torch.arange(float(k))  # the k best in k different groups
    vals, idx = topk_by_groups(logits, k)
    want_vals, want_idx = logits.T.topk(min(k, N), dim=-1)
    assert torch.equal(vals, want_vals)
    assert torch.equal(logits.T.gather(1, idx), vals)  # the indices point at those values
    finite = want_vals.isfinite()
    assert torch.equal(idx[finite].sort().values, want_idx[finite].sort().values)  # no ties: the same entries


def test_group_size_leaves_enough_groups():
    from vidcolor.pointer import group_size

    assert group_size(6420, 10) == 10 and group_size(20480, 10) == 32  # the CRW preset's global / local sizes
    assert group_size(97, 1) == 1 and group_size(640, 10) == 1  # prime / too few entries: no groups
    assert group_size(0, 0) == 1  # no local frame yet: nothing to search
    for N, k in ((6420, 10), (12800, 10), (1 << 16, 7), (3000, 3)):
        S = group_size(N, k)
        assert N % S == 0 and 64 * k <= N // S and not any(N % s == 0 for s in range(S + 1, N // (64 * k) + 1))


def test_local_top_k_with_the_k_best_in_the_global_frame_and_spread_over_band_rows():
    """The merge of the global frames' k best with a tile's local k best, where the k best are all global, all
    local, or both, through copy_labels_local at sizes where both searches go by groups."""
    from vidcolor.pointer import group_size

    g = torch.Generator().manual_seed(7)
    N, D, K, h, w, r, k = 6, 5, 3, 16, 20, 3, 2
    assert group_size(h * w, k) > 1 and group_size((4 + 2 * r) ** 2 * (N - 1), k) > 1  # grouped, not plain
    f_ref, f_tgt = torch.randn(N, D, h, w, generator=g), torch.randn(D, h, w, generator=g)
    labels = torch.rand(N, K, h, w, generator=g)
    for scale in (5.0, 0.2, 1.0):  # global frame dominant / weak / mixed
        f = f_ref.clone()
        f[0] *= scale
        mask = radius_mask((h, w), N, r, "disc", 1)
        want = copy_labels(masked_pointer(_flat(f), f_tgt.reshape(1, D, -1), 0.5, topk=k, mask=mask), _flat(labels))
        got = copy_labels_local(f, f_tgt, labels, 0.5, r, topk=k, shape="disc", num_global=1, tile=4)
        torch.testing.assert_close(got, want[0].reshape(K, h, w), rtol=1e-5, atol=1e-6)
