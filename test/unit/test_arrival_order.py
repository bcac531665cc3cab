# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The order in which the control loop follows what several polled subscriptions took."""

from hypothesis import given, strategies as st
from pa10_active_set_ik.ros.polled import in_arrival_order

ARRIVAL = st.integers(0, 5)          # few values: ties, and 0 (a middleware that gives none)


@given(st.lists(st.lists(ARRIVAL, max_size=4), min_size=1, max_size=3))
def test_oldest_first_and_ties_in_the_order_of_the_takes(arrivals):
    takes = [[(f'{index}.{k}', arrival) for k, arrival in enumerate(taken)]
             for index, taken in enumerate(arrivals)]
    merged = in_arrival_order(*takes)
    assert sorted(msg for _, _, msg in merged) == sorted(
        msg for taken in takes for msg, _ in taken)
    for (arrival, index, msg), (later, later_index, later_msg) in zip(merged, merged[1:]):
        assert arrival < later or (arrival == later and (index, msg) < (later_index, later_msg))
    assert all(msg.startswith(f'{index}.') for _, index, msg in merged)
