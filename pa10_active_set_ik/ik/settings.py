# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The solver's tuning, validated once when it is made."""

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from ..exceptions import ConfigError

# m^2/rad^2; the weight of a target orientation given while orientation_weight is 0.
DEFAULT_ORIENTATION_WEIGHT = 1.0


class Method(StrEnum):
    """The step rule: the paper's per-joint steps, or the exact coupled step."""

    PAPER = 'paper'
    COUPLED = 'coupled'


class PeriodStop(StrEnum):
    """
    What ends a control period's iterations once its tolerances are met.

    TOLERANCE: the paper's rule, "until Error < eps": the arm stands still while the target is
    within the tolerance. CONTINUOUS: the iterations go on to the period's constrained optimum,
    so the arm follows a moving target every period (doc/design.md, "One loop per job").
    """

    TOLERANCE = 'tolerance'
    CONTINUOUS = 'continuous'


@dataclass(frozen=True)
class SolverSettings:
    """
    Tuning of :class:`~pa10_active_set_ik.ActiveSetIK`, checked when it is made.

    Parameters
    ----------
    method
        ``'coupled'`` (the default, as the node's): the exact coupled step with adapted
        damping; ``'paper'``: the paper's per-joint steps. A string becomes a :class:`Method`.
    q_gain
        ``'paper'``: the weights q_i > 0 of the joint steps, one for all joints or one each.
    learning_rate
        ``'paper'``: the step size eta in (0, 1].
    position_tolerance
        m; converged below this tip position error.
    orientation_tolerance
        rad; converged below this orientation error, when a target has an orientation.
    max_iterations
        The most iterations of a solve, or of one control period.
    time_budget
        s; the default budget of ``solve`` (None: none).
    max_step
        rad; the largest step of one iteration of ``solve`` per joint (None: none).
    enforce_limits
        Keep every joint within its limits (False: the paper's unconstrained runs).
    orientation_weight
        m^2/rad^2; the weight w of a target's orientation error; 0 weighs a given orientation
        by DEFAULT_ORIENTATION_WEIGHT (doc/design.md, "An orientation given while its weight
        is 0").
    period_stop
        What ends a control period once its tolerances are met (:class:`PeriodStop`).
    posture_weight
        In [0, 1]: the fraction of the way to ``rest_positions`` the free joints move per
        control period, in the task's null space; ``solve`` then slides its answer towards
        them (0: off, the paper; doc/design.md, "The posture").
    rest_positions
        rad, one per joint (None: the middle of the joint limits, 0 for a continuous joint).

    Raises
    ------
    ConfigError
        An invalid value, named.

    """

    method: Method = Method.COUPLED
    q_gain: float | tuple[float, ...] = 1.0
    learning_rate: float = 0.5
    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    max_iterations: int = 1000
    time_budget: float | None = None
    max_step: float | None = None
    enforce_limits: bool = True
    orientation_weight: float = 0.0
    period_stop: PeriodStop = PeriodStop.TOLERANCE
    posture_weight: float = 0.0
    rest_positions: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, 'method', Method(self.method))
        except ValueError:
            raise ConfigError(f'method must be one of {tuple(m.value for m in Method)}, '
                              f'got {self.method!r}') from None
        try:
            object.__setattr__(self, 'period_stop', PeriodStop(self.period_stop))
        except ValueError:
            raise ConfigError('period_stop must be one of '
                              f'{tuple(p.value for p in PeriodStop)}, got {self.period_stop!r}'
                              ) from None
        gain = np.asarray(self.q_gain, dtype=float)
        if gain.ndim > 1 or not np.all(np.isfinite(gain)) or np.any(gain <= 0):
            raise ConfigError(f'q_gain must be positive and finite, got {self.q_gain}')
        _require(0 < self.learning_rate <= 1, 'learning_rate must be in (0, 1]',
                 self.learning_rate)
        _require(self.position_tolerance > 0, 'position_tolerance must be positive',
                 self.position_tolerance)
        _require(self.orientation_tolerance > 0, 'orientation_tolerance must be positive',
                 self.orientation_tolerance)
        _require(self.max_iterations >= 1, 'max_iterations must be at least 1',
                 self.max_iterations)
        _require(self.time_budget is None or self.time_budget > 0,
                 'time_budget must be positive or None', self.time_budget)
        _require(self.max_step is None or self.max_step > 0,
                 'max_step must be positive or None', self.max_step)
        _require(self.orientation_weight >= 0, 'orientation_weight must be >= 0',
                 self.orientation_weight)
        _require(0 <= self.posture_weight <= 1, 'posture_weight must be in [0, 1]',
                 self.posture_weight)
        if self.rest_positions is not None:
            rest = np.asarray(self.rest_positions, dtype=float)
            _require(rest.ndim == 1 and bool(np.all(np.isfinite(rest))),
                     'rest_positions must be a list of finite numbers or None',
                     self.rest_positions)
            object.__setattr__(self, 'rest_positions', tuple(rest.tolist()))

    @classmethod
    def paper(cls, **changes: object) -> 'SolverSettings':
        """Return the paper's method and Section 5 settings: q_i = 1, eta = 0.5, ||e||^2 < 1e-6."""
        values: dict = {'method': Method.PAPER, 'q_gain': 1.0, 'learning_rate': 0.5,
                        'position_tolerance': 1e-3, **changes}
        return cls(**values)


def _require(condition: bool, message: str, value: object) -> None:
    if not condition:
        raise ConfigError(f'{message}, got {value!r}')
