# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The velocity commands' braking bound: a command held one period more still stops in time."""

from hypothesis import given, strategies as st
import numpy as np
from pa10_active_set_ik.ik.motion_limits import BRAKING_MARGIN, braking_reach, stopping_distance
from pa10_active_set_ik.ros.velocity_commands import held_reach


@given(st.floats(0.0, 10.0), st.floats(1e-8, 1.0))
def test_a_step_held_one_period_more_still_stops_within_the_room(room, h):
    d = held_reach(room, h)
    assert 0.0 <= d <= braking_reach(room, h)
    assert d + stopping_distance(np.array(d), np.array(h)) <= room + 1e-12 * (1 + room)
    if room > 2 * BRAKING_MARGIN:
        assert d > 0.0                      # it closes in on the limit however near


def test_without_a_position_limit_the_step_is_unbounded():
    assert held_reach(np.inf, 1e-4) == np.inf
