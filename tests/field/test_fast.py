"""The compiled inference path gives the same values as the slow numpy reference (tests/field/numpy_reference.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import numpy_reference as ref
from helpers import small_config

from fbnt_ompl.field.kernels.fbnt import FastField
from fbnt_ompl.train.trainer import build_model


def _two_levels():
    cfg = small_config()
    cfg.decomposition.subdomains = (4, 4)
    cfg.decomposition.coarse_width = 2.5  # a 2 x 2 coarse level under the 4 x 4 subdomains
    return cfg


@pytest.mark.parametrize("levels", [1, 2])
def test_fast_field_matches_the_model(world, levels):
    model = build_model(world, small_config() if levels == 1 else _two_levels())
    if levels == 2:  # the last layers start small and the coarse level's biases at 0: give both levels values
        gen = torch.Generator().manual_seed(1)
        with torch.no_grad():
            for _, enc in model.levels():
                for p in (enc.weights[-1], enc.biases[-1]):
                    p.copy_(torch.randn(p.shape, generator=gen, dtype=p.dtype))
    fast = FastField(model)
    rng = np.random.default_rng(0)
    x = rng.uniform(world.lo - 0.5, world.hi + 0.5, size=(300, 2))  # inside, between and outside boxes
    y = rng.uniform(world.lo, world.hi, size=(300, 2))
    e_ref, de_ref = ref.embed_np(model, x)
    e, de = fast.embed_np(x)
    np.testing.assert_allclose(e, e_ref, atol=1e-12)
    np.testing.assert_allclose(de, de_ref, atol=1e-10)
    for got, want in zip(fast.both_grads(x, y), ref.both_grads(model, x, y)):
        np.testing.assert_allclose(got, want, atol=1e-10)
