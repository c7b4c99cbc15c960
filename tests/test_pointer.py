import pytest
import torch

from vidcolor.pointer import copy_labels, pointer


def test_rows_sum_to_one():
    f_ref, f_tgt = torch.randn(2, 8, 30), torch.randn(2, 8, 12)
    A = pointer(f_ref, f_tgt, temperature=0.7)
    assert A.shape == (2, 12, 30)
    torch.testing.assert_close(A.sum(-1), torch.ones(2, 12))


def test_one_hot_embeddings_copy_exactly():
    # each target position j has the embedding of reference position perm[j], scaled so the softmax is a hard pick
    M, K = 10, 4
    f_ref = torch.eye(M).unsqueeze(0) * 50.0  # B D M with D = M
    perm = torch.randperm(M)
    f_tgt = f_ref[:, :, perm]  # B D Q
    labels = torch.nn.functional.one_hot(torch.randint(0, K, (M,)), K).T.float().unsqueeze(0)  # B K M
    y = copy_labels(pointer(f_ref, f_tgt), labels)
    torch.testing.assert_close(y, labels[:, :, perm], atol=1e-6, rtol=0)


def test_perplexity_counts_positions():
    from vidcolor.pointer import perplexity

    uniform = torch.full((2, 3, 8), 1 / 8)
    assert torch.allclose(perplexity(uniform), torch.full((2, 3), 8.0))
    onehot = torch.nn.functional.one_hot(torch.tensor([[1, 4]]), 8).float()
    assert torch.allclose(perplexity(onehot), torch.ones(1, 2))
    half = torch.tensor([0.5, 0.5, 0.0, 0.0])
    assert perplexity(half).item() == pytest.approx(2.0)
