"""Fast paths of the pointer (chunked, local) against the dense float32 reference on random inputs."""

import pytest
import torch

from vidcolor.pointer import (copy_labels, copy_labels_chunked, copy_labels_local, masked_pointer, pointer,
                              radius_mask)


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
    m = radius_mask((9, 9), num_frames=2, radius=2, shape=shape)          # Q M
    centre = 4 * 9 + 4
    window = m[centre, 81:].reshape(9, 9)                                  # second frame, around (4, 4)
    assert window.sum() == (25 if shape == "square" else 13)              # 5x5 square / disc of r=2: 13 cells
    assert window[2, 2] == (shape == "square")                             # corner (dy=dx=2): square only
    corner = m[0, :81].reshape(9, 9)                                       # target (0, 0): clipped at the border
    assert corner.sum() == (9 if shape == "square" else 6)


def test_radius_mask_global_frames_see_everything():
    m = radius_mask((5, 6), num_frames=3, radius=1, num_global=1)
    assert m[:, :30].all() and not m[:, 30:].all()


@pytest.mark.parametrize("topk", [None, 5])
@pytest.mark.parametrize("shape", ["square", "disc"])
@pytest.mark.parametrize("num_global", [0, 1])
@pytest.mark.parametrize("radius,tile", [(0, 3), (1, 4), (2, 3), (3, 8), (20, 5)])
def test_local_matches_dense_with_mask(topk, shape, num_global, radius, tile):
    # 11 x 13 grid, tiles that do not divide it: exercises every border
    g = torch.Generator().manual_seed(radius * 10 + tile)
    N, D, K, h, w = 3, 6, 4, 11, 13
    f_ref, f_tgt = torch.randn(N, D, h, w, generator=g), torch.randn(D, h, w, generator=g)
    labels = torch.rand(N, K, h, w, generator=g)
    mask = radius_mask((h, w), N, radius, shape, num_global)
    A = masked_pointer(_flat(f_ref), f_tgt.reshape(1, D, -1), 0.5, topk=topk, mask=mask)
    want = copy_labels(A, _flat(labels))[0].reshape(K, h, w)
    got = copy_labels_local(f_ref, labels, f_tgt, 0.5, radius, topk=topk, shape=shape, num_global=num_global,
                            tile=tile)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-6)


def test_local_recovers_the_masked_pointer_exactly():
    # identity labels (one channel per context position) make the output the pointer itself: A[q, m] = y[m, q]
    N, D, h, w, r = 2, 5, 6, 7, 1
    f_ref, f_tgt = torch.randn(N, D, h, w), torch.randn(D, h, w)
    M = N * h * w
    labels = torch.eye(M).reshape(M, N, h, w).permute(1, 0, 2, 3)         # N M h w
    got = copy_labels_local(f_ref, labels, f_tgt, 0.5, r, topk=4, tile=3).reshape(M, -1).T   # Q M
    assert ((got > 0).sum(-1) == 4).all()                                 # top-k keeps exactly k
    assert not (got > 0)[~radius_mask((h, w), N, r)].any()                # nothing outside the radius
    torch.testing.assert_close(got.sum(-1), torch.ones(h * w))           # rows sum to one
