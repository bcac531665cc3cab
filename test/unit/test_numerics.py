# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The small kernels of ik.numerics keep numpy's results and their NaN contract."""

from hypothesis import given, settings, strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np
from pa10_active_set_ik.ik import numerics
import pytest

FINITE = st.floats(-1e3, 1e3, allow_nan=False)


KERNELS = [numerics.PUBLIC] + ([] if numerics.PRIVATE is None else [numerics.PRIVATE])


def test_numpys_private_kernels_are_found_on_this_numpy():
    # The fallback exists for a numpy that moves them; the one the project pins has them.
    assert numerics.PRIVATE is not None
    assert (numerics.clip, numerics.solve, numerics.solve_rows,
            numerics.concatenate) == tuple(numerics.PRIVATE)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(KERNELS), st.sampled_from([3, 6]), st.integers(0, 5),
       st.integers(0, 2**32 - 1), st.floats(1e-12, 10.0), st.booleans())
def test_solve_equals_numpys_on_positive_definite_systems(kernels, m, k, seed, damping,
                                                          stacked):
    rng = np.random.default_rng(seed)
    factor = rng.normal(size=(m, 7))
    gram = factor @ factor.T + damping * np.eye(m)     # a damped Gram matrix, as the solver's
    rhs = rng.uniform(-1e3, 1e3, size=(k, m) if stacked else m)
    expected = np.array([np.linalg.solve(gram, row) for row in rhs]).reshape(rhs.shape) \
        if stacked else np.linalg.solve(gram, rhs)
    solved = (kernels.solve_rows if stacked else kernels.solve)(gram, rhs)
    assert solved.shape == rhs.shape
    scale = np.abs(expected).max(initial=0.0)
    np.testing.assert_allclose(solved, expected, rtol=1e-9, atol=1e-9 * scale)
    residual = (gram @ solved.reshape(-1, m).T).T - rhs.reshape(-1, m)
    assert np.abs(residual).max(initial=0.0) <= 1e-9 * (1.0 + np.abs(rhs).max(initial=0.0))


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([3, 6]), st.integers(0, 2**32 - 1), st.sampled_from(
    ['definite', 'singular', 'zero', 'nan', 'inf']), st.booleans())
def test_private_and_public_kernels_agree_bit_for_bit(m, seed, kind, stacked):
    if numerics.PRIVATE is None:
        return
    rng = np.random.default_rng(seed)
    factor = rng.normal(size=(m, 7))
    matrix = factor @ factor.T + rng.uniform(1e-12, 1.0) * np.eye(m)
    if kind == 'singular':          # two equal rows and columns
        i, j = rng.choice(m, 2, replace=False)
        matrix[j], matrix[:, j] = matrix[i], matrix[:, i]
    elif kind == 'zero':
        matrix[:] = 0.0
    elif kind in ('nan', 'inf'):
        matrix[rng.integers(m), rng.integers(m)] = np.nan if kind == 'nan' else np.inf
    rhs = rng.uniform(-1e3, 1e3, size=(2, m) if stacked else m)
    with np.errstate(invalid='ignore'):     # numpy's kernel may warn where it gives NaN
        private = (numerics.PRIVATE.solve_rows if stacked else numerics.PRIVATE.solve)(matrix, rhs)
    public = (numerics.PUBLIC.solve_rows if stacked else numerics.PUBLIC.solve)(matrix, rhs)
    assert private.shape == public.shape == rhs.shape
    # Bit for bit, NaN where they are NaN: the same LAPACK solve, or NaN where it fails.
    np.testing.assert_array_equal(private, public)
    if kind in ('zero', 'nan'):
        assert not np.isfinite(private).all()
    values = rng.normal(size=7) * 3
    values[rng.integers(7)] = np.nan
    lower, upper = -rng.uniform(0, 2, 7), rng.uniform(0, 2, 7)
    np.testing.assert_array_equal(numerics.PRIVATE.clip(values, lower, upper),
                                  numerics.PUBLIC.clip(values, lower, upper))


@pytest.mark.parametrize('kernels', KERNELS)
def test_solve_returns_nan_for_a_singular_matrix(kernels):
    with np.errstate(invalid='ignore'):
        for m in (3, 6):
            singular = np.zeros((m, m))
            assert np.isnan(kernels.solve(singular, np.ones(m))).all()
            stacked = kernels.solve_rows(singular, np.ones((2, m)))
            assert stacked.shape == (2, m) and np.isnan(stacked).all()
        rank_two = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
        assert not np.isfinite(kernels.solve(rank_two, np.ones(3))).all()


@given(hnp.arrays(float, (3, 3), elements=FINITE))
def test_solve3_returns_nan_for_a_matrix_that_is_not_positive_definite(half):
    symmetric = half + half.T
    indefinite = symmetric - (np.linalg.eigvalsh(symmetric).max() + 1.0) * np.eye(3)
    # Not positive definite at the first pivot, the second and the third.
    for matrix in (indefinite, np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]]),
                   np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]])):
        assert np.isnan(numerics.solve3(matrix.tolist(), 1.0, 1.0, 1.0)).all()


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(float, 7, elements=st.floats(allow_nan=True)),
       hnp.arrays(float, 7, elements=st.floats(-10, 0)),
       hnp.arrays(float, 7, elements=st.floats(0, 10)))
def test_clip_equals_np_clip(values, lower, upper):
    for kernels in KERNELS:
        np.testing.assert_array_equal(kernels.clip(values, lower, upper),
                                      np.clip(values, lower, upper))


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(float, 3, elements=st.floats(allow_nan=True)),
       hnp.arrays(float, st.integers(0, 7), elements=st.floats(allow_nan=True)))
def test_concatenate_equals_np_concatenate(first, second):
    # NaN, infinities and -0.0 included: a copy of the bits, as the task errors are joined.
    for kernels in KERNELS:
        joined = kernels.concatenate((first, second))
        assert joined.dtype == np.float64
        np.testing.assert_array_equal(joined.view(np.uint64),
                                      np.concatenate((first, second)).view(np.uint64))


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
