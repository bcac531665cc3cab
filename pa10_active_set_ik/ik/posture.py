# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
r"""
The secondary objective of the free joints: a rest posture, approached in the task's null space.

A position target leaves 4 of the PA-10's 7 joints free, a pose 1; nothing in the primary cost
decides what they do, so on a repeated path they drift. The posture stage is a second,
lexicographic least-squares problem after each primary step d1 (with the joints H whose bound
holds d1)::

    minimise    1/2 ||d - d_p||^2,          d_p = gain (rest - q)
    subject to  J d = J d1,   d_H = d1_H,   lower <= q + d <= upper

so the linearised task motion J d is exactly the primary step's, the held joints stay where the
primary step put them, and every bound of the loop (joint limits, the period's velocity
budget) still holds. For delta = d - d1 and g = d_p - d1 it is the projection of g onto the
polytope {J delta = 0, delta_H = 0, lo <= delta <= hi} with lo = lower - (q + d1) <= 0 <= hi.

Solved by the primal active-set method for bounds (as :mod:`.box_qp`): hold a working set A of
joints at bounds c_A (and H at 0); on the others S the minimiser is

    delta_S = g_S - J_S^T y,    (J_S J_S^T) y = J_S g_S + J_A c_A,

an m x m system (3 or 6 rows) built with masks (a control period's three rows on Python
floats, as the box QP's passes); it satisfies J delta = 0 exactly (up to
rounding and a 1e-13 relative regularisation, checked). A candidate that leaves the box is
walked to the first bound, which joins A; at an inside candidate a held joint whose multiplier
side_k (g_k - c_k - (J^T y)_k) is negative leaves A. Every iterate satisfies the constraints
and lowers the objective, so an early stop (at most m free joints, a singular J_S, the pass
limit) still returns a valid step.

In a control period (``shorten``) a candidate that leaves the box is instead shortened to it
along its direction (the first pass's walk to the first bound) and taken: the box is then the
period's acceleration window, which blocks several joints at 1 kHz, each one more pass, and
the posture needs a step that lowers its objective within the period, not that period's
optimum (the next period goes on from it).
"""

from functools import lru_cache
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .box_qp import first_blocking, outside
from .motion_limits import braking_reach, clipped
from .numerics import clip, gram3, solve, solve3

Array = NDArray[np.float64]
# A step whose J delta exceeds this (relative to |g|) is a numerically singular J_S: not taken.
NULL_SPACE_RESIDUAL = 1e-9
# The Gram matrix's diagonal is scaled by 1 + this, so that a singular J_S gives a finite
# answer that the residual test then refuses; relative per row, so that a regular one, however
# its rows are scaled, moves by ~1e-13 relative.
SINGULAR = 1e-13
# A posture step shorter than this (2-norm, rad) is no step: the posture is where it can be.
MIN_POSTURE_STEP = 1e-9
# A control period's posture step at a converged point may raise the cost J only up to this
# times the squared position tolerance (1e-6 of the tolerance's cost: 1e-3 of its distance).
COST_FLOOR = 5e-7
# The scale of a posture step below which a rule gives it up (after 10 halvings).
MIN_SCALE = 1e-3
# Relative to the squared lengths involved: far above the rounding of PostureStage.closer.
FARTHER_MARGIN = 1e-12


class Posture:
    """
    A rest configuration and the fraction ``gain`` of the way to it asked per step.

    ``relative``: a posture trial must be closer to the rest than its primary trial alone (a
    control period, whose primary step may follow the task away from the rest), not than q
    (the slide of ``solve``, which descends on the distance to the rest). ``braking`` (per
    joint b dt^2, with acceleration limits): each joint's part of d_p is at most the distance
    from which it can still brake to a stop at its rest (:func:`.motion_limits.braking_reach`),
    so the posture never asks for a speed that carries the joint past the rest; without it,
    gain (rest - q) per period at 1 kHz asks for speeds the acceleration limits then take
    many periods to undo, and the task's steps are left to a moving null space.
    ``shorten``: a step that leaves the box is shortened to it (the module docstring).
    """

    def __init__(self, rest: ArrayLike, gain: float, relative: bool = False,
                 braking: Array | None = None, shorten: bool = False):
        """Take the rest configuration (n,), the gain in (0, 1] and what a trial must beat."""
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
        Return delta: the posture's change to the primary trial q + d1 (see the module docstring).

        ``jacobian`` (m, n) is the task's, ``held`` marks H (None: none), [``lower``,
        ``upper``] is the box on configurations, which must contain ``trial``.
        """
        if self.braking is None:
            goal = self._keep * q + self._pull - trial     # gain (rest - q) - (trial - q)
        else:
            pulls = []
            for away, h in zip((self.rest - q).tolist(), self.braking.tolist()):
                reach = braking_reach(abs(away), h)
                pulls.append(clipped(self.gain * away, -reach, reach))
            goal = np.array(pulls) + (q - trial)
        jt = jacobian.T
        tolerance = NULL_SPACE_RESIDUAL * (1.0 + math.sqrt(goal.dot(goal)))
        n = len(q)
        m = jacobian.shape[0]
        if self.shorten:          # the first pass of the loop below, shortened to the box
            if held is not None and np.count_nonzero(held) >= n - m:    # no null space on S
                return np.zeros(n)
            candidate = (_on_free3(jacobian, goal, held) if m == 3 else _on_free(   # 3: floats
                jacobian, jt, goal, np.ones(n, bool) if held is None else ~held, np.zeros(n))[0])
            if not _exact(jacobian, candidate, tolerance):       # a singular J_S
                return np.zeros(n)
            if held is None and not outside(trial + candidate, lower, upper):
                return candidate    # whole: a rounding-sized part at a bound is absorbed
            return _shortened(candidate, trial, lower, upper)
        if held is None:          # most steps: the projection of g alone is inside the box
            candidate = goal - jt.dot(solve(_regularised(jacobian.dot(jt)), jacobian.dot(goal)))
            if _exact(jacobian, candidate, tolerance) and not outside(trial + candidate, lower,
                                                                      upper):
                return candidate
        free = np.ones(n, bool) if held is None else np.logical_not(held)
        lo, hi = lower - trial, upper - trial
        side = np.zeros(n, np.int8)
        values = np.zeros(n)               # delta on the working set, 0 elsewhere
        current = np.zeros(n)              # feasible: delta = 0
        for _ in range(4 * n + 4):
            if np.count_nonzero(free) <= m:     # no null space left on S
                break
            candidate, y = _on_free(jacobian, jt, goal, free, values)
            if not _exact(jacobian, candidate, tolerance):       # a singular J_S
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
            pull = side * (goal - values - jt.dot(y))     # multipliers of the held bounds
            leaving = int(pull.argmin())
            if pull[leaving] >= 0.0:
                break
            side[leaving] = 0
            free[leaving] = True
            values[leaving] = 0.0
        return current


def _on_free(jacobian: Array, jt: Array, goal: Array, free: NDArray[np.bool_],
             values: Array) -> tuple[Array, Array]:
    """
    Return (delta, y) of the working set: held joints at ``values``, the others (``free``, S).

    delta_S = g_S - J_S^T y with (J_S J_S^T) y = J_S g_S + J_A c_A (the module docstring).
    """
    y = solve(_regularised((jacobian * free).dot(jt)), jacobian.dot(free * goal + values))
    return free * (goal - jt.dot(y)) + values, y


def _on_free3(jacobian: Array, goal: Array, held: NDArray[np.bool_] | None) -> Array:
    """
    Return :func:`_on_free`'s delta with no joint held at a value, for three task rows.

    On Python floats, as the box QP's passes (:mod:`.box_qp`): numpy's per-call overhead is
    most of the work at this size. ``held`` marks the joints outside S (None: none).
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


def _exact(jacobian: Array, delta: Array, tolerance: float) -> bool:
    """Return whether |J delta| <= tolerance (False for NaN): the step is in the null space."""
    residual = jacobian.dot(delta)
    return bool(residual.dot(residual) <= tolerance * tolerance)


class PostureStage:
    """
    The posture part of a rule's trial at a converged point: added to the primary step there.

    A posture step scaled by s in (0, 1] is still a valid one (the box contains 0 and the
    constraints are linear). The scale halves after each cost rise (or a trial past the
    tolerances), doubles back towards 1 after each taken trial, and below MIN_SCALE the stage
    gives up; it lasts one loop, like its rule. A trial must also be closer to the rest (than q,
    or than the primary trial if ``relative``): the linearised step may overshoot along a
    curved self-motion, so it is halved until it is. The squared distance is a quadratic in the
    scale, so the halvings it puts farther by more than FARTHER_MARGIN (relative) are skipped
    without building their trials: the same trial, found without testing each.
    """

    def __init__(self, posture: Posture):
        """Act towards ``posture``."""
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
            if (a * s + b) * s + c > margin:     # farther for certain: no trial to test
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
