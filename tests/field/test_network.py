"""The stacked subdomain encoders: one padded block or blocks of similar counts give the same embedding."""

import numpy as np
import pytest
import torch

from fbnt_ompl.field import network
from fbnt_ompl.field.config import ModelConfig
from fbnt_ompl.field.network import SubdomainEncoders


def _uneven_pairs(n_sub: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Normalised points ``[P, 2]`` in subdomains ``[P]`` with very uneven counts (some subdomains empty)."""
    rng = np.random.default_rng(seed)
    counts = (rng.pareto(1.2, n_sub) * 6).astype(int)  # heavy-tailed: a few full subdomains, many near-empty
    counts[rng.choice(n_sub, n_sub // 5, replace=False)] = 0
    sub = torch.as_tensor(rng.permutation(np.repeat(np.arange(n_sub), counts)))
    xhat = torch.as_tensor(rng.uniform(-0.5, 0.5, (len(sub), 2)))
    return xhat, sub


@pytest.mark.parametrize("seed", [0, 1])
def test_blocks_give_the_one_block_embedding_and_gradients(seed, monkeypatch):
    enc = SubdomainEncoders(60, 2, ModelConfig()).double()
    xhat, sub = _uneven_pairs(60, seed)
    counts = torch.bincount(sub, minlength=60)
    assert 60 * int(counts.max()) > 3 * len(sub)  # padding one block would waste most of its rows
    blocks = enc._blocks(counts, int(counts.max()), len(sub))
    assert blocks is not None and 2 <= len(blocks) <= network.MAX_BLOCKS
    assert sorted(torch.cat([b[0] for b in blocks]).tolist()) == torch.nonzero(counts)[:, 0].tolist()
    assert sum(len(subs) * mb for subs, _, _, mb in blocks) < 0.6 * 60 * int(counts.max())

    def run(split: float):
        monkeypatch.setattr(network, "SPLIT_PADDING", split)
        x = xhat.clone().requires_grad_(True)
        out = enc.forward_grouped(x, sub)  # [P, k]
        loss = (out * torch.linspace(-1, 1, out.shape[1], dtype=out.dtype)).sum() + (out ** 2).sum()
        grads = torch.autograd.grad(loss, [x, *enc.parameters()])
        return out.detach(), grads

    one, g_one = run(float("inf"))  # never split
    split, g_split = run(1.0)  # always split
    np.testing.assert_allclose(split.numpy(), one.numpy(), rtol=1e-12, atol=1e-12)
    for a, b in zip(g_split, g_one):
        np.testing.assert_allclose(a.numpy(), b.numpy(), rtol=1e-10, atol=1e-12)


def test_even_counts_keep_one_block():
    enc = SubdomainEncoders(8, 2, ModelConfig())
    counts = torch.full((8,), 50)
    assert enc._blocks(counts, 50, 400) is None
    assert enc._blocks(torch.zeros(8, dtype=torch.long), 0, 0) is None
