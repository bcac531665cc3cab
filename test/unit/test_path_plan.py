# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The incremental plan: solved ahead of playback, in order, as track() solves a path."""

import threading

from hypothesis import given, settings, strategies as st
import numpy as np
from pa10_active_set_ik import ActiveSetIK, ArmModel
from pa10_active_set_ik.ik.results import PERIOD_FIELDS, TrackResult
from pa10_active_set_ik.ros.path_plan import PathJob, PathOutcome, PathPlan

MODEL = ArmModel.from_urdf()
HOME = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
PERIOD = 0.001


def circle(count: int, seconds_per_turn: float = 10.0) -> np.ndarray:
    """Return a horizontal circle of radius 0.1 m from the tip at HOME, a target per period."""
    angle = 2 * np.pi * PERIOD * np.arange(count) / seconds_per_turn
    start = MODEL.position(HOME)
    return start + 0.1 * np.column_stack([np.cos(angle) - 1, np.sin(angle), 0 * angle])


def test_the_samples_are_those_of_track_bit_for_bit():
    targets = circle(60)
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(targets, None, PERIOD, HOME))
    plan.start()
    plan.join(30.0)
    expected = ActiveSetIK(MODEL).track(targets, PERIOD, HOME)
    for name, column in zip(expected.__dataclass_fields__, plan.result().__dict__.values()):
        if name != 'compute_time':
            np.testing.assert_array_equal(column, getattr(expected, name), err_msg=name)


class RowsSolver:
    """A PathSolver that hands the plan a track's rows in the slices it is given."""

    def __init__(self, rows, slices):
        self.rows, self.slices = rows, slices

    def solve(self, plan):
        for first, end in self.slices:
            plan.feed(first, TrackResult(**{name: getattr(self.rows, name)[first:end]
                                            for name in PERIOD_FIELDS}))

    def stop(self, plan):
        pass


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 40), st.integers(1, 12)), max_size=12))
def test_rows_fed_in_any_slices_take_only_the_next_samples_in_order(slices):
    targets = circle(40)
    rows = ActiveSetIK(MODEL).track(targets, PERIOD, HOME, come_to_rest=False)
    pieces = [(first, min(first + size, len(targets))) for first, size in slices]
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(targets, None, PERIOD, HOME),
                    solver=RowsSolver(rows, pieces))
    plan.solve_first()
    plan.start()
    solved = 1                          # sample 0, solved by solve_first
    for first, end in pieces:           # a slice starting beyond the solved ones is a gap
        solved = max(solved, end) if first <= solved < end else solved
    assert plan.solved == solved
    for name in set(PERIOD_FIELDS) - {'compute_time'}:
        np.testing.assert_array_equal(getattr(plan.result(), name),
                                      getattr(rows, name)[:solved], err_msg=name)


def test_the_first_sample_is_played_while_a_100000_period_path_is_still_being_solved():
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(circle(100_000), None, PERIOD, HOME))
    plan.start()
    first = plan.take(0, budget=30.0)
    solved = plan.solved
    plan.end(PathOutcome.PREEMPTED)
    plan.join(10.0)
    assert first is not None and first.index == 0
    assert solved < 100_000          # playback did not wait for the whole path


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(0.0, 2e-4), min_size=30, max_size=80))
def test_playback_waits_for_every_sample_in_order(budgets):
    """Every taken sample is the solver's, in order; one not ready within its budget counts."""
    targets = circle(len(budgets))
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(targets, None, PERIOD, HOME))
    plan.start()
    taken = []
    for index, budget in enumerate(budgets):
        sample = plan.take(index, budget)
        assert sample.index == index and index < plan.solved
        taken.append(sample)
    plan.join(30.0)
    expected = ActiveSetIK(MODEL).track(targets, PERIOD, HOME)
    np.testing.assert_array_equal(np.array([s.q for s in taken]), expected.q[:len(taken)])
    assert 0 <= plan.catch_ups <= len(budgets)
    assert plan.take(len(targets), 0.0) is None


def test_playback_waiting_for_a_sample_ends_with_the_plan():
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(circle(100), None, PERIOD, HOME))
    plan.solve_first()          # the solver's thread never starts: sample 1 never comes
    waiting = threading.Thread(target=lambda: taken.append(plan.take(1, budget=0.01)))
    taken = []
    waiting.start()
    waiting.join(0.2)
    assert waiting.is_alive() and plan.catch_ups == 1
    plan.end(PathOutcome.PREEMPTED, 'newer goal')
    waiting.join(5.0)
    assert taken == [None]


def test_ending_the_plan_stops_the_solver_at_once():
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(circle(100_000), None, PERIOD, HOME))
    plan.start()
    plan.take(5, budget=30.0)
    plan.end(PathOutcome.PREEMPTED, 'newer goal')
    plan.join(1.0)
    stopped_at = plan.solved
    assert plan.finished and stopped_at < 100_000
    assert plan.outcome == PathOutcome.PREEMPTED and plan.reason == 'newer goal'
    plan.end(PathOutcome.SUCCEEDED)                  # the first end counts
    assert plan.outcome == PathOutcome.PREEMPTED and plan.solved == stopped_at


def test_the_summary_is_the_max_and_rms_over_the_samples_played():
    targets = circle(40)
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(targets, None, PERIOD, HOME))
    plan.start()
    for k in range(25):
        assert plan.take(k, budget=30.0) is not None
    plan.join(30.0)
    errors = np.array([np.linalg.norm(MODEL.position(q) - t)
                       for q, t in zip(plan.result().q[:25], targets)])
    summary = plan.summary()
    assert summary.played == 25
    assert np.isclose(summary.max_position_error, errors.max(), rtol=0, atol=1e-12)
    assert np.isclose(summary.rms_position_error, np.sqrt(np.mean(errors**2)), atol=1e-12)
    assert summary.out_of_tolerance == int(np.sum(errors > 1e-3 + 1e-12))


def test_with_acceleration_limits_the_plan_ends_at_rest_as_track_does():
    model = MODEL.with_limits(acceleration_limits=np.full(MODEL.n, 2.0))
    targets = circle(40)
    plan = PathPlan(ActiveSetIK(model), PathJob(targets, None, PERIOD, HOME))
    plan.start()
    plan.join(60.0)
    expected = ActiveSetIK(model).track(targets, PERIOD, HOME)
    assert plan.length == len(expected.q) > len(targets)
    np.testing.assert_array_equal(plan.result().q, expected.q)
    assert not plan.result().velocity[-1].any()


def test_the_lead_is_measured_only_while_the_solver_works():
    targets = circle(30)
    plan = PathPlan(ActiveSetIK(MODEL), PathJob(targets, None, PERIOD, HOME))
    plan.start()
    plan.join(30.0)
    for k in range(len(targets)):
        assert plan.take(k, budget=0.0).index == k
    assert plan.min_lead == len(targets) and plan.catch_ups == 0
