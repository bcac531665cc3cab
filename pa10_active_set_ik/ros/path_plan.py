# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A path solved ahead of its playback, without ROS: the incremental plan.

Each sample is available as soon as it is solved, as :meth:`ActiveSetIK.periods` computes it;
doc/design.md, "A path that waits for its solver".
"""

from dataclasses import dataclass, field
from enum import IntEnum
import threading
import time
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..ik.bounds import Case, velocity_held
from ..ik.loop import PeriodBudget
from ..ik.results import empty_columns, Period, PERIOD_FIELDS, PeriodResult, TrackResult
from ..ik.solver import ActiveSetIK, SETTLE_PERIODS

Array = NDArray[np.float64]
END_SOLVE_BUDGET = 0.05     # s; the solve that tells whether a path's last pose is reachable
MAX_TAIL = 4096             # rows allocated for braking after a path; more grow the columns


class PathOutcome(IntEnum):
    """How a path goal ended (values match FollowPath.Result's outcomes)."""

    SUCCEEDED = 0
    ABORTED = 1
    CANCELED = 2
    PREEMPTED = 3


@dataclass(frozen=True, kw_only=True)
class PathSample(Period):
    """
    One solved period of a path, as playback takes it.

    Attributes
    ----------
    index
        Its place in the path, from 0.

    """

    index: int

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


class PathSolver(Protocol):
    """Where a plan's samples are solved when not in a thread of the plan's own."""

    def solve(self, plan: 'PathPlan') -> None:
        """Solve every sample of ``plan`` (``plan.job``), handing them to ``plan.feed``."""
        ...

    def stop(self, plan: 'PathPlan') -> None:
        """Stop solving ``plan``: it has ended."""
        ...


@dataclass(frozen=True)
class PathJob:
    """What a plan's samples are solved from: one target per period from a joint state."""

    targets: Array                  # (K, 3) m
    rotations: Array | None         # (K, 3, 3) or None
    period: float                   # s
    q0: Array
    velocity0: Array | None = None  # rad/s; None: at rest
    # time.monotonic() (every process's clock): playback starts
    created: float = field(default_factory=time.monotonic)


class PathPlan:
    """
    The samples of one path, solved in order from :meth:`start` on, while they are played.

    The periods of ``ActiveSetIK.periods`` for ``job``, as ``track`` computes them (with
    acceleration limits followed by settling and braking periods, so that the plan ends at
    rest), one at a time: by a thread of the plan's own with ``ik``, or by ``solver`` (a
    worker process), which hands them to :meth:`feed` and :meth:`finish`. Sample 0 is solved
    with ``ik`` either way (:meth:`solve_first`).
    """

    def __init__(self, ik: ActiveSetIK, job: PathJob, solver: PathSolver | None = None):
        self._ik, self.job, self._solver = ik, job, solver
        targets, rotations, self.period = job.targets, job.rotations, job.period
        self.last_pose = targets[-1], None if rotations is None else rotations[-1]
        self._periods = ik.periods(targets, job.period, job.q0, rotations, job.velocity0,
                                   budget=PeriodBudget(should_stop=self._stopping))
        self._columns = empty_columns(len(targets) + _tail(ik, job.period), ik.model.n)
        self._solved = 0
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
        self.catch_ups = 0               # samples playback waited for beyond its budget
        self._played = 0
        self.last: PathSample | None = None     # the sample played last
        self.outcome: PathOutcome | None = None
        self.reason = ''
        self.end_message = ''     # why the solved path ends off its last pose ('' if on it)

    @property
    def length(self) -> int:
        """Return the samples of the whole path, and of the braking periods solved after it."""
        return max(len(self.job.targets), self._solved)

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
        with self._changed:
            if self._solver is not None and not self._finished:
                self._solver.stop(self)
                self._finished = True         # no sample is taken any more
            self._changed.notify_all()        # playback waiting for a sample: it ends

    def solve_first(self) -> None:
        """Solve sample 0 in the calling thread: it is ready before playback first asks."""
        result = next(self._periods)
        with self._changed:
            self._write_one(result)

    def start(self) -> None:
        """Solve the samples not solved yet: in the plan's own thread, or by its solver."""
        if self._solver is None:
            self._thread.start()
        else:
            self._solver.solve(self)

    def join(self, timeout: float | None = None) -> None:
        """Wait until the samples are solved, or the solving ended."""
        with self._changed:
            self._changed.wait_for(lambda: self._finished, timeout)

    def feed(self, first: int, rows: TrackResult) -> None:
        """Take samples ``first``, ``first + 1``... from the solver (skipping those solved)."""
        with self._changed:
            skip = self._solved - first
            if 0 <= skip < len(rows.q) and not self._finished:
                self._write({name: getattr(rows, name)[skip:] for name in PERIOD_FIELDS},
                            len(rows.q) - skip)

    def finish(self, end_message: str = '', error: str = '') -> None:
        """Take the solver's end: every sample solved (why it ends off its pose), or ``error``."""
        if error:
            self.error = RuntimeError(error)
        else:
            self.end_message, self.complete = end_message, True
        with self._changed:
            self._finished = True
            self._changed.notify_all()

    def take(self, index: int, budget: float) -> PathSample | None:
        """
        Return sample ``index`` for playback, waiting for the solver as long as it solves.

        A sample not solved within ``budget`` s is counted in ``catch_ups`` and still waited
        for: a period that moved the arm meanwhile would leave it where no later sample starts
        from. None once the plan has ended without that sample (played out, or stopped).
        """
        def ready() -> bool:
            return index < self._solved or self._finished or self._stopped.is_set()
        with self._changed:
            if not self._changed.wait_for(ready, budget):
                self.catch_ups += 1
                self._changed.wait_for(ready)
            solved = self._solved
        if index >= solved:
            return None
        if index > 0 and not self._finished:     # the lead while the solver still works
            self.min_lead = min(self.min_lead, solved - index - 1)
        self._played = max(self._played, index + 1)
        columns = self._columns
        self.last = PathSample(index=index,
                               **{name: columns[name][index] for name in PERIOD_FIELDS})
        return self.last

    def result(self) -> TrackResult:
        """Return the samples solved so far, as ``track`` returns a whole path."""
        count, columns = self._solved, self._columns
        return TrackResult(**{name: columns[name][:count] for name in PERIOD_FIELDS})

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

    def _solve(self) -> None:
        try:
            for result in self._periods:
                if self._stopped.is_set():
                    return
                with self._changed:
                    self._write_one(result)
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

    def _write_one(self, result: PeriodResult) -> None:
        """Write the next sample (the lock held)."""
        self._write({name: (getattr(result, name),) for name in PERIOD_FIELDS}, 1)

    def _write(self, rows: dict, count: int) -> None:
        """Write the next ``count`` samples, by field, and make them available (the lock held)."""
        k = self._solved
        while k + count > len(self._columns['q']):      # beyond the rows allocated: twice
            self._columns = {name: np.concatenate([column, np.empty_like(column)])
                             for name, column in self._columns.items()}
        for name in PERIOD_FIELDS:
            self._columns[name][k:k + count] = rows[name]
        self.solved_at[k:k + count] = time.monotonic()
        self._solved = k + count
        self._changed.notify_all()


def _tail(ik: ActiveSetIK, period: float) -> int:
    """
    Return the rows to allocate for the periods after a path's targets: settling and braking.

    So that the plan's solver does not grow its columns while playback waits for a sample.
    """
    model = ik.model
    if not (ik.settings.enforce_limits and model.acceleration_limited):
        return 0
    with np.errstate(divide='ignore', invalid='ignore'):
        braking = np.nan_to_num(model.velocity_limits / (model.deceleration_limits * period),
                                nan=0.0, posinf=MAX_TAIL)
    return SETTLE_PERIODS + int(min(np.ceil(braking.max()) + 1, MAX_TAIL))


def path_end_message(ik: ActiveSetIK, path: TrackResult, position: Array,
                     rotation: Array | None = None) -> str:
    """
    Say why a solved path ends off its last pose (``position``, ``rotation``); '' if on it.

    The pose is reachable from where the arm stopped (a solve from there reaches it in its
    first attempt, a descent from there rather than another branch of the arm's solutions):
    the path was too fast for the joints' limits, those the last solved period held at a
    velocity or acceleration bound named. Otherwise the joints the arm stopped at a position
    limit keep it from the pose, or it is out of reach.
    """
    if path.converged[-1]:
        return ''
    model, q = ik.model, path.q[-1]
    names = model.joint_names
    solved = np.flatnonzero(path.iterations)
    cases = path.cases[solved[-1] if len(solved) else -1].tolist()
    ending = (f'path ended {path.position_error[-1]:.4g} m, {path.orientation_error[-1]:.4g} '
              'rad from its last pose: ')
    reached = ik.solve(position, q, rotation, time_budget=END_SOLVE_BUDGET)
    if reached.converged and not reached.restarts:
        limits = [f'the {kind} limits of {", ".join(joints)}' for kind, joints in (
            ('velocity', [n for n, c in zip(names, cases) if c in (Case.VELOCITY, Case.BOTH)]),
            ('acceleration', [n for n, c in zip(names, cases) if c == Case.ACCELERATION]))
            if joints]
        return (ending + 'it was too fast for ' + (' and '.join(limits) or "the joints' limits")
                + '; the pose is reachable from where the arm stopped')
    stopped = [name for name, low, high, value in zip(names, model.lower, model.upper, q)
               if value <= low or value >= high]
    if stopped:
        return ending + f'the position limits of {", ".join(stopped)} keep the arm from it'
    return ending + 'it is out of reach; the arm is at the closest point found'
