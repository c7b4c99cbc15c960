"""The pointer of the paper (Eq. 1-2): ONE implementation, used by the loss and by the propagator.

    A_ij = exp(f_i . f_j / T) / sum_k exp(f_k . f_j / T)        (Eq. 2, with the inference temperature T)
    y_j  = sum_i A_ij c_i                                       (Eq. 1)

i runs over all positions of all reference frames, j over target positions. T = 1 in training.
"""

from __future__ import annotations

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


def log_copy_labels(f_ref: torch.Tensor, f_tgt: torch.Tensor, labels_ref: torch.Tensor,
                    temperature: float = 1.0, eps: float = 1e-8) -> torch.Tensor:
    """log y_j for the loss: ``B K Q`` (clamped at eps so a bin with no mass gives a finite loss)."""
    y = copy_labels(pointer(f_ref, f_tgt, temperature), labels_ref)
    return y.clamp_min(eps).log()
