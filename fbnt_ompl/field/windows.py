"""Window functions of the subdomains: pure functions of box-normalised offsets.

A window is a product over axes of a 1D profile of ``u = (x - centre) / half_width``: positive for
``|u| < 1`` and exactly zero outside the box. ``gaussian`` is a Gaussian of standard deviation
``sigma`` (in half-widths) shifted down by its edge value so it is continuous at ``|u| = 1``;
``cosine`` is ``cos(pi u / 2)``. Both are raised to ``power`` (2 gives a C^1 edge). The embedding
normalises the windows of the boxes containing a point (partition of unity, paper Sec. III-C).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import torch


def _profile_np(u: np.ndarray, kind: str, sigma: float, power: float) -> tuple[np.ndarray, np.ndarray]:
    """1D profile and its derivative d/du, numpy."""
    inside = np.abs(u) < 1
    if kind == "gaussian":
        g1 = math.exp(-0.5 / sigma**2)
        g = np.exp(-0.5 * u**2 / sigma**2)
        base = (g - g1) / (1 - g1)
        dbase = -u / sigma**2 * g / (1 - g1)
    else:
        base = np.cos(0.5 * np.pi * u)
        dbase = -0.5 * np.pi * np.sin(0.5 * np.pi * u)
    base = np.where(inside, np.maximum(base, 0.0), 0.0)
    dbase = np.where(inside, dbase, 0.0)
    val = base**power
    dval = power * base ** (power - 1) * dbase if power != 1 else dbase
    return val, np.where(inside, dval, 0.0)


def window_np(x: np.ndarray, centre: np.ndarray, half: np.ndarray, kind: str = "gaussian", sigma: float = 0.5,
              power: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Window value ``[...]`` and gradient ``[..., d]`` (per metre) at points ``x [..., d]`` for boxes ``centre, half [..., d]``."""
    u = (x - centre) / half  # [..., d]
    p, dp = _profile_np(u, kind, sigma, power)  # [..., d]
    d = x.shape[-1]
    ones = np.ones(p.shape[:-1] + (1,))
    before = np.concatenate([ones, np.cumprod(p[..., :-1], axis=-1)], axis=-1)  # prod of axes < j
    after = np.concatenate([np.cumprod(p[..., :0:-1], axis=-1)[..., ::-1], ones], axis=-1)  # prod of axes > j
    val = before[..., -1] * p[..., -1]  # [...]
    grad = dp / half * before * after  # [..., d]
    del d
    return val, grad


def window_torch(x: torch.Tensor, centre: torch.Tensor, half: torch.Tensor, kind: str = "gaussian",
                 sigma: float = 0.5, power: float = 2.0) -> torch.Tensor:
    """Window value ``[...]`` at points ``x [..., d]`` for boxes ``centre, half [..., d]``; differentiable in ``x``."""
    import torch

    u = (x - centre) / half  # [..., d]
    inside = u.abs() < 1
    if kind == "gaussian":
        g1 = math.exp(-0.5 / sigma**2)
        base = (torch.exp(-0.5 * u**2 / sigma**2) - g1) / (1 - g1)
    else:
        base = torch.cos(0.5 * math.pi * u)
    base = torch.where(inside, base.clamp_min(0.0), torch.zeros_like(base))
    return (base**power).prod(dim=-1)
