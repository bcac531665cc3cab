# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A path solved ahead of its playback, without ROS: the incremental plan.

The solver runs the path period by period, exactly as :meth:`ActiveSetIK.track` does (each
period from the previous one's joint state and velocity), in a thread of its own, and makes
each sample available as soon as it is solved. Playback takes one sample per control period
from the first period after acceptance, so the arm starts moving within one period instead of
after the whole path is solved. The plan measures the solver's lead over playback (samples
solved and not yet played) and counts the periods in which playback caught up with it.
"""

from dataclasses import dataclass
from enum import IntEnum
import threading
import time

import numpy as np
from numpy.typing import NDArray

from ..ik.bounds import Case, velocity_held
from ..ik.results import PeriodResult, TrackResult
from ..ik.solver import ActiveSetIK

Array = NDArray[np.float64]
COLUMNS = ('q', 'velocity', 'position_error', 'orientation_error', 'converged', 'iterations',
           'cases', 'backtracked', 'compute_time', 'acceleration')     # TrackResult's order
END_SOLVE_BUDGET = 0.05     # s; the solve that tells whether a path's last pose is reachable


class PathOutcome(IntEnum):
    """How a path goal ended (values match FollowPath.Result's outcomes)."""

    SUCCEEDED = 0
    ABORTED = 1
    CANCELED = 2
    PREEMPTED = 3


@dataclass(frozen=True)
class PathSample:
    """One solved period of a path, as playback takes it."""

    index: int
    q: Array
    velocity: Array
    position_error: float
    orientation_error: float
    converged: bool
    iterations: int
    cases: NDArray[np.int8]
    backtracked: bool
    compute_time: float
    acceleration: Array

    @property
    def velocity_limited(self) -> bool:
        """Return whether a velocity (or acceleration) bound held some joint back."""
        return velocity_held(self.cases)

    @property
    def position_limited(self) -> bool:
        """Return whether a position bound held some joint back in this period."""
        return bool(np.isin(self.cases, (Case.POSITION, Case.BOTH)).any())


@dataclass(frozen=True)
class PlayedSummary:
    """The tracking errors over the samples played so far."""

    played: int
    max_position_error: float
    rms_position_error: float
    max_orientation_error: float
    rms_orientation_error: float
    out_of_tolerance: int       # played samples that missed the stopping tolerance


class PathPlan:
    """
    The samples of one path, solved in order by a thread of its own from :meth:`start` on.

    ``targets`` (K, 3) and ``rotations`` (K, 3, 3) or None, one per control period ``period``,
    from the joint state ``q0`` moving at ``velocity0`` (None: at rest): the periods of
    ``ActiveSetIK.periods``, as ``track`` computes them (with acceleration limits followed by
    settling and braking periods, so that the plan ends at rest), one at a time.
    """

    def __init__(self, ik: ActiveSetIK, targets: Array, rotations: Array | None,
                 period: float, q0: Array, velocity0: Array | None = None):
        self._ik, self._targets, self._rotations = ik, targets, rotations
        self.last_pose = targets[-1], None if rotations is None else rotations[-1]
        self.period = period
        self._periods = ik.periods(targets, period, q0, rotations, velocity0,
                                   should_stop=self._stopping)
        self._columns = self._allocate(len(targets))
        self._solved = 0
        self._generation = 0        # counts insert(): a sample solved before one is dropped
        self._rebased: tuple[int, Array, Array] | None = None     # insert()'s: solve on from
        self._exhausted = False     # every sample is solved (the solver may still be ending)
        self._playback_ik: ActiveSetIK | None = None     # solve_late()'s, made when needed
        self._finished = False
        self._changed = threading.Condition()
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._solve, name='path', daemon=True)
        self.error: Exception | None = None     # what stopped the solver, if it failed
        self.complete = False        # the solver solved every sample (not stopped, no error)
        self.played_to_end = False   # the goal ended with its last sample played
        self.solved_at = np.full(len(targets), np.nan)     # time.monotonic() of each sample
        self.started_at = time.monotonic()
        self.min_lead = len(targets)     # fewest samples solved beyond the one played, k > 0
        self.catch_ups = 0               # samples playback needed before they were solved
        self._played = 0
        self.last: PathSample | None = None     # the sample played last
        self.outcome: PathOutcome | None = None
        self.reason = ''
        self.end_message = ''     # why the solved path ends off its last pose ('' if on it)

    @property
    def length(self) -> int:
        """Return the samples of the whole path, and of the braking periods solved after it."""
        return max(len(self._targets), self._solved)

    @property
    def solved(self) -> int:
        """Return how many samples are solved."""
        return self._solved

    @property
    def finished(self) -> bool:
        """Return whether the solver has solved every sample (or stopped)."""
        return self._finished

    def end(self, outcome: PathOutcome, reason: str = '', played: bool = False) -> None:
        """
        Record how the goal ended (the first call counts) and stop the solver.

        ``played``: it ended because playback reached its last sample (not stopped early).
        """
        if self.outcome is None:
            self.outcome, self.reason, self.played_to_end = outcome, reason, played
        self._stopped.set()

    def solve_first(self) -> None:
        """Solve sample 0 in the calling thread: it is ready before playback first asks."""
        result = next(self._periods)
        with self._changed:
            self._write(result)

    def start(self) -> None:
        """Solve the samples not solved yet, in the plan's own thread."""
        self._thread.start()

    def join(self, timeout: float | None = None) -> None:
        """Wait for the solver thread to end."""
        if self._thread.is_alive():
            self._thread.join(timeout)

    def target(self, index: int) -> tuple[Array, Array | None]:
        """Return the target position and rotation (or None) of sample ``index``."""
        k = min(index, len(self._targets) - 1)       # the settling periods: the last pose
        return self._targets[k], None if self._rotations is None else self._rotations[k]

    def late(self, index: int) -> bool:
        """Return whether sample ``index`` is still to be solved (not solved, not past the end)."""
        with self._changed:
            return index >= self._solved and not (self._exhausted or self._finished)

    def solve_late(self, index: int, q: Array, velocity: Array,
                   budget: float) -> PathSample | None:
        """
        Solve sample ``index`` here, from the arm's state, for playback; the solver goes on.

        For a sample playback needs before the solver has it (:meth:`late`): it is solved as
        a streamed target is, within ``budget`` s, by a solver of playback's own; the samples
        the solver had solved from there on, and the one it is solving, are dropped, and it
        solves on from this one. None if the plan has no such sample.
        """
        if self._playback_ik is None:
            self._playback_ik = ActiveSetIK(self._ik.model.with_limits(), self._ik.settings)
        position, rotation = self.target(index)
        result = self._playback_ik.step_period(q, position, self.period, rotation,
                                               compute_budget=budget, velocity=velocity)
        with self._changed:
            if index == self._solved and not (self._exhausted or self._finished):
                self._generation += 1
                self._write(result)
                self._rebased = index + 1, result.q, result.velocity
        return self.take(index, 0.0)

    def take(self, index: int, wait: float) -> PathSample | None:
        """
        Return sample ``index`` for playback, waiting up to ``wait`` s for the solver.

        None if it is not solved by then (counted in ``catch_ups``) or does not exist.
        """
        with self._changed:
            if index >= self._solved and not (self._exhausted or self._finished):
                self._changed.wait_for(
                    lambda: index < self._solved or self._exhausted or self._finished, wait)
            solved = self._solved
        if index >= solved:
            if not (self._exhausted or self._finished):
                self.catch_ups += 1
            return None
        if index > 0 and not (self._exhausted or self._finished):     # the solver's lead
            self.min_lead = min(self.min_lead, solved - index - 1)
        self._played = max(self._played, index + 1)
        columns = self._columns
        self.last = PathSample(index, *(columns[name][index] for name in COLUMNS))
        return self.last

    def result(self) -> TrackResult:
        """Return the samples solved so far, as ``track`` returns a whole path."""
        count, columns = self._solved, self._columns
        return TrackResult(*(columns[name][:count] for name in COLUMNS))

    def summary(self, played: int | None = None) -> PlayedSummary:
        """Errors over the first ``played`` samples (None: those taken for playback)."""
        count = self._played if played is None else played
        columns = self._columns
        position = columns['position_error'][:count]
        orientation = columns['orientation_error'][:count]
        if count == 0:
            return PlayedSummary(0, 0.0, 0.0, 0.0, 0.0, 0)
        return PlayedSummary(count, float(position.max()), float(np.sqrt(np.mean(position**2))),
                             float(orientation.max()), float(np.sqrt(np.mean(orientation**2))),
                             int(np.count_nonzero(~columns['converged'][:count])))

    def _allocate(self, count: int) -> dict:
        n = self._ik.model.n
        return {'q': np.empty((count, n)), 'velocity': np.empty((count, n)),
                'position_error': np.empty(count), 'orientation_error': np.empty(count),
                'converged': np.empty(count, bool), 'iterations': np.empty(count, np.int64),
                'cases': np.empty((count, n), np.int8), 'backtracked': np.empty(count, bool),
                'compute_time': np.empty(count), 'acceleration': np.empty((count, n))}

    def _solve(self) -> None:
        try:
            while True:
                with self._changed:
                    generation = self._generation
                    if self._rebased is not None:
                        self._restart(*self._rebased)
                if self._stopped.is_set():
                    return
                result = next(self._periods, None)
                with self._changed:
                    if generation != self._generation:
                        continue           # insert() meanwhile: solved from another state
                    if result is None:
                        self._exhausted = True
                        self._changed.notify_all()
                        break
                    self._write(result)
            self.end_message = path_end_message(self._ik, self.result(), *self.last_pose)
            self.complete = True
        except Exception as error:      # a solver bug: playback stops at the last sample
            self.error = error
        finally:
            with self._changed:
                self._finished = True
                self._changed.notify_all()

    def _stopping(self) -> bool:
        return self._stopped.is_set()

    def _restart(self, index: int, q: Array, velocity: Array) -> None:
        """Solve on from sample ``index`` at the state (``q``, ``velocity``) (lock held)."""
        first = min(index, len(self._targets) - 1)   # past the targets: settle on the last
        rotations = None if self._rotations is None else self._rotations[first:]
        self._periods = self._ik.periods(self._targets[first:], self.period, q, rotations,
                                         velocity, should_stop=self._stopping)
        self._rebased = None

    def _write(self, result: PeriodResult) -> None:
        """Write the next sample and make it available (the lock held)."""
        k = self._solved
        if k == len(self._columns['q']):      # a braking period beyond the path's targets
            self._columns = {name: np.concatenate([column, np.empty_like(column[:1])])
                             for name, column in self._columns.items()}
        for name in COLUMNS:
            self._columns[name][k] = getattr(result, name)
        if k < len(self.solved_at):
            self.solved_at[k] = time.monotonic()
        self._solved = k + 1
        self._changed.notify_all()


def path_end_message(ik: ActiveSetIK, path: TrackResult, position: Array,
                     rotation: Array | None = None) -> str:
    """
    Say why a solved path ends off its last pose (``position``, ``rotation``); '' if on it.

    The pose is reachable from where the arm stopped (a solve from there reaches it): the path
    was too fast for the joints' limits, those the last solved period held at a velocity or
    acceleration bound named. Otherwise the position limits that held joints keep the arm from
    it, or it is out of reach.
    """
    if path.converged[-1]:
        return ''
    names = ik.model.joint_names
    solved = np.flatnonzero(path.iterations)
    cases = path.cases[solved[-1] if len(solved) else -1].tolist()
    ending = (f'path ended {path.position_error[-1]:.4g} m, {path.orientation_error[-1]:.4g} '
              'rad from its last pose: ')
    reached = ik.solve(position, path.q[-1], rotation, time_budget=END_SOLVE_BUDGET)
    if reached.converged:
        limits = [f'the {kind} limits of {", ".join(joints)}' for kind, joints in (
            ('velocity', [n for n, c in zip(names, cases) if c in (Case.VELOCITY, Case.BOTH)]),
            ('acceleration', [n for n, c in zip(names, cases) if c == Case.ACCELERATION]))
            if joints]
        return (ending + 'it was too fast for ' + (' and '.join(limits) or "the joints' limits")
                + '; the pose is reachable from where the arm stopped')
    stopped = [name for name, case in zip(names, cases) if case in (Case.POSITION, Case.BOTH)]
    if stopped:
        return ending + f'the position limits of {", ".join(stopped)} keep the arm from it'
    return ending + 'it is out of reach; the arm is at the closest point found'
