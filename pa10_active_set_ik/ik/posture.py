# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The secondary objective of the free joints: a rest posture, approached in the task's null space.

After each primary step d1 the posture step solves
minimise 1/2 ||d - gain (rest - q)||^2 subject to J d = J d1, d_H = d1_H and the loop's box
(doc/design.md, "The posture").
"""

from functools import lru_cache
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .box_qp import first_blocking, outside
from .motion_limits import braking_reach, clipped
from .numerics import Array, clip, gram3, solve, solve3

# A step whose J delta exceeds this (relative to |g|) is a numerically singular J_S: not taken.
NULL_SPACE_RESIDUAL = 1e-9
# The Gram matrix's diagonal is scaled by 1 + this, so that a singular J_S gives a finite
# answer that the residual test then refuses; relative per row, so that a regular one, however
# its rows are scaled, moves by ~1e-13 relative.
SINGULAR = 1e-13
# A posture step shorter than this (2-norm, rad) is no step: the posture is where it can be.
MIN_POSTURE_STEP = 1e-9
# The scale of a posture step below which a rule gives it up (after 10 halvings).
MIN_SCALE = 1e-3
# Relative to the squared lengths involved: far above the rounding of PostureStage.closer.
FARTHER_MARGIN = 1e-12


class Posture:
    """
    A rest configuration and the fraction of the way to it asked per step.

    Parameters
    ----------
    rest
        The rest configuration (n,), rad.
    gain
        The fraction in (0, 1] of the way to the rest asked per step.
    relative
        A posture trial must be closer to the rest than its primary trial alone
        (a control period), not than q (the slide of ``solve``).
    braking
        With acceleration limits, per joint b dt^2: each joint asks for no more
        than it can brake from at its rest (:func:`.motion_limits.braking_reach`).
    shorten
        A step that leaves the box is shortened to it, not re-solved (a control
        period).

    """

    def __init__(self, rest: ArrayLike, gain: float, relative: bool = False,
                 braking: Array | None = None, shorten: bool = False):
        self.rest = np.asarray(rest, dtype=float)
        self.gain = float(gain)
        self.relative = relative
        self.braking = braking
        self.shorten = shorten
        self._pull = self.gain * self.rest          # gain rest, once
        self._keep = 1.0 - self.gain

    def step(self, jacobian: Array, q: Array, trial: Array, held: NDArray[np.bool_] | None,
             lower: Array, upper: Array) -> Array:
        """
        Return delta: the posture's change to the primary trial q + d1.

        Parameters
        ----------
        jacobian
            The task's Jacobian (m, n).
        q
            The iterate the primary step is from (n,).
        trial
            The primary trial q + d1 (n,), inside the box.
        held
            The joints H that a bound holds in the primary step, or None: none.
        lower, upper
            The box on configurations (n,).

        Returns
        -------
        Array
            delta (n,), 0 where no posture step is possible (no null space, or a singular
            J_S); trial + delta is inside the box and J delta = 0 to rounding.

        """
        goal = self._goal(q, trial)
        if self.shorten:
            return _shortened_step(jacobian, goal, trial, held, lower, upper)
        if held is None:       # most steps: the projection of g alone, if trial + it is inside
            jt = jacobian.T
            candidate = goal - jt.dot(solve(_regularised(jacobian.dot(jt)), jacobian.dot(goal)))
            if (_in_null_space(jacobian, candidate, _tolerance(goal))
                    and not outside(trial + candidate, lower, upper)):
                return candidate
        return _exact(jacobian, goal, held, lower - trial, upper - trial)

    def _goal(self, q: Array, trial: Array) -> Array:
        """Return g = d_p - d1, d_p = gain (rest - q), each joint's part braked if asked."""
        if self.braking is None:
            return self._keep * q + self._pull - trial     # gain (rest - q) - (trial - q)
        pulls = []
        for away, h in zip((self.rest - q).tolist(), self.braking.tolist()):
            reach = braking_reach(abs(away), h)
            pulls.append(clipped(self.gain * away, -reach, reach))
        return np.array(pulls) + (q - trial)


def _shortened_step(jacobian: Array, goal: Array, trial: Array, held: NDArray[np.bool_] | None,
                    lower: Array, upper: Array) -> Array:
    """Return the projection of g onto the null space on S, shortened to the box."""
    n, m = len(goal), jacobian.shape[0]
    if held is not None and np.count_nonzero(held) >= n - m:    # no null space on S
        return np.zeros(n)
    candidate = (_on_free3(jacobian, goal, held) if m == 3 else _on_free(
        jacobian, goal, np.ones(n, bool) if held is None else ~held, np.zeros(n))[0])
    if not _in_null_space(jacobian, candidate, _tolerance(goal)):       # a singular J_S
        return np.zeros(n)
    if held is None and not outside(trial + candidate, lower, upper):
        return candidate    # whole: a rounding-sized part at a bound is absorbed
    return _shortened(candidate, trial, lower, upper)


def _tolerance(goal: Array) -> float:
    """Return the largest |J delta| of a step in the null space, relative to |g|."""
    return NULL_SPACE_RESIDUAL * (1.0 + math.sqrt(goal.dot(goal)))


def _exact(jacobian: Array, goal: Array, held: NDArray[np.bool_] | None, lo: Array,
           hi: Array) -> Array:
    """
    Return the posture step by the primal active-set method for bounds, lo <= delta <= hi.

    An early stop (at most m free joints, a singular J_S, the pass limit) still returns a
    valid step: every iterate keeps the constraints and lowers the objective.
    """
    n, m = len(goal), jacobian.shape[0]
    tolerance = _tolerance(goal)
    free = np.ones(n, bool) if held is None else np.logical_not(held)
    side = np.zeros(n, np.int8)
    values = np.zeros(n)               # delta on the working set, 0 elsewhere
    current = np.zeros(n)              # feasible: delta = 0
    for _ in range(4 * n + 4):
        if np.count_nonzero(free) <= m:     # no null space left on S
            break
        candidate, y = _on_free(jacobian, goal, free, values)
        if not _in_null_space(jacobian, candidate, tolerance):       # a singular J_S
            break
        if outside(candidate, lo, hi):
            k, bound, alpha, bound_side = first_blocking(
                current.tolist(), candidate.tolist(), lo.tolist(), hi.tolist())
            current += alpha * (candidate - current)
            current[k] = values[k] = bound
            side[k] = bound_side
            free[k] = False
            continue
        current = candidate
        pull = side * (goal - values - jacobian.T.dot(y))     # multipliers of the held bounds
        leaving = int(pull.argmin())
        if pull[leaving] >= 0.0:
            break
        side[leaving] = 0
        free[leaving] = True
        values[leaving] = 0.0
    return current


def _on_free(jacobian: Array, goal: Array, free: NDArray[np.bool_],
             values: Array) -> tuple[Array, Array]:
    """
    Return (delta, y) of the working set: held joints at ``values``, the others (``free``, S).

    delta_S = g_S - J_S^T y with (J_S J_S^T) y = J_S g_S + J_A c_A.
    """
    jt = jacobian.T
    y = solve(_regularised((jacobian * free).dot(jt)), jacobian.dot(free * goal + values))
    return free * (goal - jt.dot(y)) + values, y


def _on_free3(jacobian: Array, goal: Array, held: NDArray[np.bool_] | None) -> Array:
    """
    Return :func:`_on_free`'s delta with no joint held at a value, for three task rows.

    The same solve to rounding, on Python floats (benchmarks/README.md, "Fast paths kept").
    ``held`` marks the joints outside S (None: none).
    """
    goals = goal.tolist()
    flags = [False] * len(goals) if held is None else held.tolist()
    columns = jacobian.T.tolist()
    # J_S J_S^T and J_S g_S
    (g00, g10, g11, g20, g21, g22), (r0, r1, r2) = gram3(
        columns, flags, [0.0 if h else g for h, g in zip(flags, goals)], (0.0, 0.0, 0.0))
    scale, tiny = 1.0 + SINGULAR, 1e-300              # as _regularised
    y0, y1, y2 = solve3(((g00 * scale + tiny, g10, g20), (g10, g11 * scale + tiny, g21),
                         (g20, g21, g22 * scale + tiny)), r0, r1, r2)
    return np.array([0.0 if h else g - (a * y0 + b * y1 + c * y2)
                     for (a, b, c), h, g in zip(columns, flags, goals)])


def _shortened(candidate: Array, trial: Array, lower: Array, upper: Array) -> Array:
    """Return ``candidate`` walked from 0 to the first bound of the box it leaves, or whole."""
    k, bound, alpha, _ = first_blocking([0.0] * len(candidate), candidate.tolist(),
                                        (lower - trial).tolist(), (upper - trial).tolist())
    if k < 0:
        return candidate
    shortened = alpha * candidate
    shortened[k] = bound
    return shortened


def _regularised(gram: Array) -> Array:
    """Return the Gram matrix with its diagonal scaled by 1 + SINGULAR (plus 1e-300)."""
    scale, tiny = _regularisers(len(gram))
    return gram * scale + tiny


@lru_cache(maxsize=8)
def _regularisers(m: int) -> tuple[Array, Array]:
    """Return the factors of :func:`_regularised` for m rows: 1 + SINGULAR I, 1e-300 I."""
    return 1.0 + SINGULAR * np.eye(m), 1e-300 * np.eye(m)


def _in_null_space(jacobian: Array, delta: Array, tolerance: float) -> bool:
    """Return whether |J delta| <= tolerance (False for NaN): the step is in the null space."""
    residual = jacobian.dot(delta)
    return bool(residual.dot(residual) <= tolerance * tolerance)


class PostureStage:
    """
    The posture part of a rule's trial at a converged point, for one loop.

    The step's scale halves after each refused trial and doubles back after each taken one;
    a trial must also be closer to the rest (doc/design.md, "The posture").

    Parameters
    ----------
    posture
        The objective.

    """

    def __init__(self, posture: Posture):
        self.posture = posture
        self.scale = 1.0
        self._primary = self._delta = self._lower = self._upper = np.empty(0)
        self._distance = 0.0
        self._quadratic = (0.0, 0.0, 0.0, 0.0)

    def propose(self, jacobian: Array, q: Array, primary: Array,
                held: NDArray[np.bool_] | None, lower: Array, upper: Array) -> Array | None:
        """Return the primary trial plus the posture step, or None if there is none to take."""
        away = (primary if self.posture.relative else q) - self.posture.rest
        self._distance = float(away.dot(away))
        delta = self.posture.step(jacobian, q, primary, held, lower, upper)
        a = float(delta.dot(delta))
        if a < MIN_POSTURE_STEP ** 2:
            self._delta = np.empty(0)        # nothing for shrink() to shorten
            return None
        self._primary, self._delta, self._lower, self._upper = primary, delta, lower, upper
        # |primary + s delta - rest|^2 - reference = a s^2 + b s + c, for _trial's scales s.
        if self.posture.relative:
            offset, squared = away, self._distance
        else:
            offset = primary - self.posture.rest
            squared = float(offset.dot(offset))
        self._quadratic = (a, 2.0 * float(offset.dot(delta)), squared - self._distance,
                           FARTHER_MARGIN * (a + squared + self._distance
                                             + float(primary.dot(primary))))
        return self._trial()

    def shrink(self) -> Array | None:
        """Return the trial with half the posture step's scale, or None below MIN_SCALE."""
        self.scale *= 0.5
        return self._trial()

    def closer(self, trial: Array | None) -> Array | None:
        """Return ``trial`` if it is closer to the rest than the last proposal's reference."""
        if trial is None:
            return None
        away = trial - self.posture.rest
        return trial if away.dot(away) < self._distance else None

    def accepted(self) -> None:
        """Record a taken posture trial: the next may be longer."""
        self.scale = min(1.0, 2.0 * self.scale)

    def _trial(self) -> Array | None:
        """Return the primary trial plus the scaled posture step, halved until it descends."""
        a, b, c, margin = self._quadratic
        while self.scale >= MIN_SCALE and self._delta.size:
            s = self.scale
            if (a * s + b) * s + c > margin:     # farther for certain: the test would refuse
                self.scale *= 0.5
                continue
            step = self._delta if s == 1.0 else s * self._delta
            trial = clip(self._primary + step, self._lower, self._upper)
            if self.closer(trial) is not None:
                return trial
            self.scale *= 0.5
        return None


class PostureSteps:
    """
    The posture bookkeeping both step rules share: which trial carries a posture part.

    A rule sets ``_posture`` (its stage, or None), ``_primary`` (the trial under a posture
    trial), ``_posture_part`` (the current trial has one) and ``_refining`` (a step at a
    converged point); a cost rise there backs off the posture first.
    """

    _posture: PostureStage | None
    _primary: Array | None
    _posture_part: bool
    _refining: bool

    def _posture_retry(self) -> tuple[bool, Array | None]:
        """Return (True, the next trial) if the posture answers a cost rise, else (False, None)."""
        if not self._refining:
            return False, None
        assert self._posture is not None     # a shorter posture step, then the primary alone
        trial = self._posture.shrink()
        if trial is None and self._posture_part:
            self._posture_part = False
            return True, self._posture.closer(self._primary)
        return True, trial

    def _posture_accepted(self) -> None:
        """Record an accepted trial at a converged point: the next posture step may be longer."""
        if self._refining:
            assert self._posture is not None
            self._posture.accepted()
            self._refining = False
