"""The compiled SIREN's sine and cosine against the C library's (numpy), over the arguments a layer can see."""

import numpy as np
import pytest

from fbnt_ompl.field.kernels.trig import sincos


@pytest.mark.parametrize("scale", [1.0, 10.0, 1e3, 1e6])
def test_sincos_agrees_with_the_c_library(scale):
    x = np.random.default_rng(0).uniform(-scale, scale, 20000)
    x[:9] = [0.0, -0.0, np.pi / 4, -np.pi / 4, np.pi / 2, np.pi, 3 * np.pi / 2, 1e-300, -2.5]
    s, c = np.empty_like(x), np.empty_like(x)
    sincos(x, len(x), s, c)
    tol = 3e-16  # measured: at most 2.3e-16 (one unit in the last place of values near 1) up to |x| = 1e6
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=tol)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=tol)


def test_sincos_writes_only_the_first_n():
    x = np.linspace(-3, 3, 10)
    s, c = np.full(10, 7.0), np.full(10, 7.0)
    sincos(x, 6, s, c)
    np.testing.assert_allclose(s[:6], np.sin(x[:6]), atol=4e-16)
    assert np.all(s[6:] == 7.0) and np.all(c[6:] == 7.0)
