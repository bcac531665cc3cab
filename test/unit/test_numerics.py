# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The small kernels of ik.numerics keep numpy's results and their NaN contract."""

from hypothesis import given, settings, strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np
from pa10_active_set_ik.ik import numerics

FINITE = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([3, 6]), st.integers(0, 5), st.integers(0, 2**32 - 1),
       st.floats(1e-12, 10.0), st.booleans())
def test_solve_equals_numpys_on_positive_definite_systems(m, k, seed, damping, stacked):
    rng = np.random.default_rng(seed)
    factor = rng.normal(size=(m, 7))
    gram = factor @ factor.T + damping * np.eye(m)     # a damped Gram matrix, as the solver's
    rhs = rng.uniform(-1e3, 1e3, size=(k, m) if stacked else m)
    expected = np.array([np.linalg.solve(gram, row) for row in rhs]).reshape(rhs.shape) \
        if stacked else np.linalg.solve(gram, rhs)
    solved = numerics.solve(gram, rhs)
    assert solved.shape == rhs.shape
    scale = np.abs(expected).max(initial=0.0)
    np.testing.assert_allclose(solved, expected, rtol=1e-9, atol=1e-9 * scale)
    residual = (gram @ solved.reshape(-1, m).T).T - rhs.reshape(-1, m)
    assert np.abs(residual).max(initial=0.0) <= 1e-9 * (1.0 + np.abs(rhs).max(initial=0.0))


@given(hnp.arrays(float, (3, 3), elements=FINITE))
def test_solve_returns_nan_for_a_matrix_that_is_not_positive_definite(half):
    symmetric = half + half.T
    indefinite = symmetric - (np.linalg.eigvalsh(symmetric).max() + 1.0) * np.eye(3)
    # Not positive definite at the first pivot, the second and the third.
    for matrix in (indefinite, np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]]),
                   np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]])):
        solved = numerics.solve(matrix, np.ones(3))
        assert solved.shape == (3,) and np.isnan(solved).all()
        assert np.isnan(numerics.solve3(matrix.tolist(), 1.0, 1.0, 1.0)).all()
    singular = np.zeros((6, 6))
    assert np.isnan(numerics.solve(singular, np.ones(6))).all()
    assert numerics.solve(singular, np.ones((2, 6))).shape == (2, 6)


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(float, 7, elements=st.floats(allow_nan=True)),
       hnp.arrays(float, 7, elements=st.floats(-10, 0)),
       hnp.arrays(float, 7, elements=st.floats(0, 10)))
def test_clip_equals_np_clip(values, lower, upper):
    np.testing.assert_array_equal(numerics.clip(values, lower, upper),
                                  np.clip(values, lower, upper))


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(float, (3, 7), elements=FINITE), hnp.arrays(bool, 7),
       hnp.arrays(float, 7, elements=FINITE), hnp.arrays(float, 3, elements=FINITE),
       st.floats(1e-6, 10.0))
def test_gram3_and_solve3_are_the_working_set_systems(jacobian, held, values, base, damping):
    gram, rhs = numerics.gram3(jacobian.T.tolist(), held.tolist(), values.tolist(),
                               base.tolist())
    free = jacobian[:, ~held]
    expected = free @ free.T
    scale = 1.0 + np.abs(jacobian).max() ** 2
    np.testing.assert_allclose(gram, expected[np.tril_indices(3)], atol=1e-12 * 7 * scale)
    np.testing.assert_allclose(rhs, base + jacobian @ values,
                               atol=1e-12 * (np.abs(base).max() + 7 * scale
                                             * (1.0 + np.abs(values).max())))
    g00, g10, g11, g20, g21, g22 = gram
    matrix = np.array([[g00, g10, g20], [g10, g11, g21], [g20, g21, g22]]) + damping * np.eye(3)
    solved = numerics.solve3(matrix.tolist(), *rhs)
    np.testing.assert_allclose(matrix @ solved, rhs, atol=1e-8 * (1.0 + np.abs(rhs).max())
                               * np.linalg.cond(matrix))
