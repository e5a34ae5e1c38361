"""The field benchmark's numpy reference computes the same gradient as apf (so the comparison is fair)."""

import numpy as np

from apf import Box, Field
from comparisons.bench_field import numpy_gradient


def test_numpy_reference_matches_apf():
    rng = np.random.default_rng(3)
    lo = rng.uniform(0, 5, (6, 3))
    hi = lo + rng.uniform(0.3, 2, (6, 3))
    beta, gamma = rng.uniform(0.5, 2, 6), rng.uniform(3, 12, 6)
    field = Field([Box(lo[i], hi[i], beta[i], gamma[i]) for i in range(6)], 3)
    X = rng.uniform(-20, 25, (300, 3))
    np.testing.assert_allclose(numpy_gradient(lo, hi, beta, gamma, X), field.gradients(X), rtol=1e-9, atol=1e-14)
