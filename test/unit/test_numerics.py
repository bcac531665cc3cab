# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The fast kernels of ik.numerics keep the public functions' results and contract."""

import warnings

from hypothesis import given, settings, strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np
from pa10_active_set_ik.ik import numerics

FINITE = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(float, st.sampled_from([3, 6]), elements=FINITE),
       st.integers(0, 2**32 - 1), st.floats(1e-12, 10.0))
def test_solve_equals_the_public_solve_on_positive_definite_systems(rhs, seed, damping):
    m = len(rhs)
    factor = np.random.default_rng(seed).normal(size=(m, 7))
    gram = factor @ factor.T + damping * np.eye(m)     # a damped Gram matrix, as the solver's
    expected = np.linalg.solve(gram, rhs)
    np.testing.assert_allclose(numerics.solve(gram, rhs), expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(numerics._public_solve(gram, rhs), expected, rtol=0, atol=0)


def test_solve_and_its_fallback_both_return_nan_for_a_singular_matrix():
    singular = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
    rhs = np.array([1.0, 1.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)    # the gufunc's 'invalid value'
        fast = numerics.solve(singular, rhs)
    assert fast.shape == (3,) and np.isnan(fast).all()
    fallback = numerics._public_solve(singular, rhs)
    assert fallback.shape == (3,) and np.isnan(fallback).all()


@settings(max_examples=300, deadline=None)
@given(hnp.arrays(float, 7, elements=st.floats(allow_nan=True)),
       hnp.arrays(float, 7, elements=st.floats(-10, 0)),
       hnp.arrays(float, 7, elements=st.floats(0, 10)))
def test_clip_equals_np_clip(values, lower, upper):
    np.testing.assert_array_equal(numerics.clip(values, lower, upper),
                                  np.clip(values, lower, upper))
