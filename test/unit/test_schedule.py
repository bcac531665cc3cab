# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The control loop's schedule on a fake clock, in milliseconds."""

from pa10_active_set_ik.ros.schedule import PeriodSchedule


class FakeClock:
    """A clock that moves only when told, in milliseconds."""

    def __init__(self, start_ms: float = 5000.0):
        self.ms = start_ms

    def __call__(self) -> float:
        return self.ms / 1000.0


def test_each_period_starts_at_its_absolute_deadline():
    clock = FakeClock()
    schedule = PeriodSchedule(0.010, clock)
    assert abs(schedule.delay()) < 1e-12            # period 0 starts at once
    assert schedule.begin() == 0
    clock.ms += 3                                   # the cycle took 3 ms
    assert abs(schedule.delay() - 0.007) < 1e-12    # period 1 starts 10 ms after period 0
    clock.ms += 7
    assert schedule.begin() == 0
    clock.ms += 9.5
    assert abs(schedule.delay() - 0.0005) < 1e-12


def test_late_periods_are_skipped_and_counted_never_made_up():
    clock = FakeClock()
    schedule = PeriodSchedule(0.001, clock)
    schedule.begin()                                # period 0
    clock.ms += 3.5                                 # that cycle overran into period 3
    assert schedule.delay() < 0
    assert schedule.begin() == 2                    # periods 1 and 2 skipped; this is 3
    assert abs(schedule.delay() - 0.0005) < 1e-12   # period 4 starts at 4 ms
    clock.ms += 0.5
    assert schedule.begin() == 0


def test_a_cycle_that_starts_early_runs_its_own_period():
    clock = FakeClock()
    schedule = PeriodSchedule(0.010, clock)
    schedule.begin()
    clock.ms += 9.9999                              # woken a little before the deadline
    assert schedule.begin() == 0
    assert abs(schedule.delay() - 0.0100001) < 1e-9


def test_the_current_period_index_counts_skipped_periods():
    clock = FakeClock()
    schedule = PeriodSchedule(0.010, clock)
    assert schedule.current == -1 and schedule.start == 5.0
    schedule.begin()
    assert schedule.current == 0
    clock.ms += 35                                  # late: periods 1 and 2 are skipped
    assert schedule.begin() == 2 and schedule.current == 3
    clock.ms += 6
    schedule.begin()
    assert schedule.current == 4
