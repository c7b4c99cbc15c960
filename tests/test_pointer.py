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
    f_ref = torch.eye(M).unsqueeze(0) * 50.0                     # B D M with D = M
    perm = torch.randperm(M)
    f_tgt = f_ref[:, :, perm]                                    # B D Q
    labels = torch.nn.functional.one_hot(torch.randint(0, K, (M,)), K).T.float().unsqueeze(0)  # B K M
    y = copy_labels(pointer(f_ref, f_tgt), labels)
    torch.testing.assert_close(y, labels[:, :, perm], atol=1e-6, rtol=0)
