"""The natural cubic spline of the paths (preshape.paths._cubic) against scipy's CubicSpline.

The same floating-point operations as scipy's (its tridiagonal system, LAPACK dgtsv's
elimination with partial pivoting, CubicHermiteSpline's coefficients, PPoly's
evaluation), so the comparison is exact: the paths give the numbers they gave with scipy.
"""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from preshape.paths._cubic import natural_cubic


@pytest.mark.parametrize("seed", range(40))
def test_natural_cubic_is_scipys_natural_cubic_spline_exactly(seed):
    rng = np.random.default_rng(2345 + seed)
    n = int(rng.integers(2, 30))
    dim = int(rng.integers(1, 4))
    # uneven spacing: neighbours up to ~1000 times apart, so rows get interchanged
    x = np.cumsum(rng.uniform(0.01, 3.0, n) ** rng.uniform(0.5, 3.0))
    y = rng.normal(size=(n, dim))
    ours = natural_cubic(x, y)
    ref = CubicSpline(x, y, bc_type="natural")
    np.testing.assert_array_equal(ours.c, ref.c)
    u = np.concatenate([np.linspace(x[0] - 0.5, x[-1] + 0.5, 301), x])  # incl. knots, outside
    np.testing.assert_array_equal(ours(u), ref(u))
    for nu in (1, 2, 3):
        np.testing.assert_array_equal(ours.derivative(nu)(u), ref.derivative(nu)(u))


def test_natural_cubic_interpolates_with_zero_end_curvature():
    x = np.array([0.0, 0.3, 1.1, 1.5, 2.6])
    y = np.column_stack([np.sin(x), x**2])
    sp = natural_cubic(x, y)
    np.testing.assert_allclose(sp(x), y, atol=1e-14)
    d2 = sp.derivative(2)
    np.testing.assert_allclose(d2(x[[0, -1]]), 0.0, atol=1e-12)
    # C2: the second derivative is continuous at the interior knots
    eps = 1e-9
    np.testing.assert_allclose(d2(x[1:-1] - eps), d2(x[1:-1] + eps), atol=1e-6)
    # two knots: the straight line
    line = natural_cubic(np.array([0.0, 2.0]), np.array([[1.0], [5.0]]))
    np.testing.assert_array_equal(line(np.array([0.0, 0.5, 2.0])), [[1.0], [2.0], [5.0]])
