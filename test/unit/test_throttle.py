# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The node's throttle of log messages and its later log, on a fake clock."""

import itertools

from hypothesis import given, strategies as st
from pa10_active_set_ik.ros.throttle import LaterLog, Throttle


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


@given(st.lists(st.tuples(st.floats(0.0, 0.5), st.booleans()), min_size=1, max_size=60),
       st.floats(0.1, 1.0))
def test_the_later_log_logs_the_newest_note_at_most_once_per_interval(events, interval):
    """Notes (True) and flushes (False) at increasing times: what is logged, and when."""
    clock, logged = FakeClock(), []
    log = LaterLog(lambda message: logged.append((clock.now, message)),
                   Throttle(interval, clock))
    pending = None
    for number, (step, is_note) in enumerate(events):
        clock.now += step
        if is_note:
            log.note(f'note {number}')
            pending = f'note {number}'
            continue
        before = logged[:]
        log.flush()
        if pending is None or (before and clock.now < before[-1][0] + interval):
            assert logged == before          # nothing new, or within the interval
        else:
            assert logged[-1] == (clock.now, pending)      # the newest note, once
            pending = None
    times = [at for at, _ in logged]
    assert all(later >= earlier + interval for earlier, later in zip(times, times[1:]))
    assert len({message for _, message in logged}) == len(logged)


def test_a_forced_flush_logs_the_note_the_throttle_holds_back():
    """The node's stop: what the loop noted last is logged, once."""
    clock, logged = FakeClock(), []
    log = LaterLog(logged.append, Throttle(1.0, clock))
    log.note('first')
    log.flush()
    log.note('second')
    log.flush()
    assert logged == ['first']
    log.flush(force=True)
    log.flush(force=True)
    assert logged == ['first', 'second']
