"""The natural cubic spline of the paths (preshape.paths._cubic) against scipy's CubicSpline."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from preshape.paths._cubic import natural_cubic


@pytest.mark.parametrize("n", [2, 3, 4, 7, 40])
@pytest.mark.parametrize("dim", [1, 3])
def test_natural_cubic_is_scipys_natural_cubic_spline(n, dim):
    rng = np.random.default_rng(2345 + 10 * n + dim)
    x = np.cumsum(rng.uniform(0.05, 2.0, n))
    y = rng.normal(size=(n, dim))
    ours = natural_cubic(x, y)
    ref = CubicSpline(x, y, bc_type="natural")
    scale = max(1.0, np.abs(ref.c).max())
    np.testing.assert_allclose(ours.c, ref.c, rtol=0, atol=1e-12 * scale)
    u = np.concatenate([np.linspace(x[0] - 0.5, x[-1] + 0.5, 301), x])  # incl. knots, outside
    for nu in (0, 1, 2):
        np.testing.assert_allclose(ours.derivative(nu)(u) if nu else ours(u), ref(u, nu),
                                   rtol=0, atol=1e-11 * scale * (1 + np.abs(u).max()) ** 3)


def test_natural_cubic_interpolates_with_zero_end_curvature():
    x = np.array([0.0, 0.3, 1.1, 1.5, 2.6])
    y = np.column_stack([np.sin(x), x**2])
    sp = natural_cubic(x, y)
    np.testing.assert_allclose(sp(x), y, atol=1e-14)
    np.testing.assert_allclose(sp.derivative(2)(x[[0, -1]]), 0.0, atol=1e-12)
    # C2: the second derivative is continuous at the interior knots
    eps = 1e-9
    d2 = sp.derivative(2)
    np.testing.assert_allclose(d2(x[1:-1] - eps), d2(x[1:-1] + eps), atol=1e-6)
