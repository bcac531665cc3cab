# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The node's throttle of log messages, on a fake clock."""

import itertools

from hypothesis import given, strategies as st
from pa10_active_set_ik.ros.throttle import Throttle


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@given(st.lists(st.floats(0.0, 3.0), min_size=1, max_size=40), st.floats(0.1, 2.0))
def test_one_message_per_interval_and_the_first_after_it(steps, interval):
    clock = FakeClock()
    throttle = Throttle(interval, clock)
    times = list(itertools.accumulate(steps))
    passed = []
    for now in times:
        clock.now = now
        if throttle():
            passed.append(now)
    assert passed[0] == times[0]
    assert all(later >= earlier + interval for earlier, later in zip(passed, passed[1:]))
    # Every message held back falls within the interval of the last one let through.
    for now in times:
        last = max(t for t in passed if t <= now)
        assert now in passed or now < last + interval


def test_the_clock_decides_not_the_calls():
    clock = FakeClock()
    throttle = Throttle(1.0, clock)
    assert throttle() and not throttle() and not throttle()
    clock.now = 0.999
    assert not throttle()
    clock.now = 1.0
    assert throttle() and not throttle()
