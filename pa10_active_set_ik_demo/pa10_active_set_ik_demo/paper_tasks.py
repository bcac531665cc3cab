# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's two Section 5 tasks, and the timing and start pose the demo runs them with.

Why these: doc/design.md, "The demo's tasks: duration, sampling and start".
"""

from dataclasses import dataclass

import numpy as np

from pa10_active_set_ik import ActiveSetIK, ArmModel, SolverSettings

CONTROL_PERIOD = 0.01                       # s; the node's default control_rate of 100 Hz
LINE_START = np.array([-0.2, 0.2, 0.0])     # m
LINE_END = np.array([0.4, 0.6, 0.5])        # m
CIRCLE_CENTRE = np.array([0.2, 0.2])        # m, in x-y
CIRCLE_RADIUS = 0.4                         # m
CIRCLE_HEIGHT = 0.7                         # m
TASKS = ('line', 'circle')
JOINTS = tuple(f'joint{i}' for i in range(1, 8))      # the PA-10's, as config/pa10.yaml names them
START_TOLERANCE = 1e-6                      # m; the arm starts on the path, not 1 mm off it
START_ITERATIONS = 100_000


@dataclass(frozen=True)
class Setting:
    """How fast a task is run and the pose its start configuration is solved from."""

    name: str
    duration: float          # s for the whole path
    home: tuple              # rad, one per joint


FAST = Setting('fast', 1.04, tuple(np.radians([90.0, 30.0, 0.0, -30.0, 0.0, 0.0, 0.0])))
SLOW = Setting('slow', 10.0, (0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0))
SETTINGS = (FAST, SLOW)


@dataclass(frozen=True)
class Run:
    """One task at one setting: unconstrained (the paper's Figures a), constrained (b), beyond."""

    task: str
    setting: Setting
    enforce_limits: bool
    acceleration_limited: bool = False    # the packaged YAML's setting instead of the paper's

    @property
    def mode(self) -> str:
        """Return 'unconstrained', 'constrained' or 'acceleration-limited'."""
        if self.acceleration_limited:
            return 'acceleration-limited'
        return 'constrained' if self.enforce_limits else 'unconstrained'

    @property
    def name(self) -> str:
        """Return an identifier safe in file and ROS names, e.g. line_fast_constrained."""
        return f'{self.task}_{self.setting.name}_{self.mode.replace("-", "_")}'

    @property
    def samples(self) -> int:
        """Return the number of path samples, one per control period, both ends included."""
        return int(round(self.setting.duration / CONTROL_PERIOD)) + 1


ACCELERATION_LIMITED = tuple(Run(task, FAST, True, acceleration_limited=True) for task in TASKS)


def all_runs(settings=SETTINGS) -> list:
    """Every run: per setting and task, unconstrained first, as in the paper; then the rest."""
    return [Run(task, setting, enforce) for setting in settings for task in TASKS
            for enforce in (False, True)] + list(ACCELERATION_LIMITED)


def played_targets(run: Run, count: int) -> tuple:
    """
    Return the time (s, k * dt) and the target (count, 3) of each of ``count`` played periods.

    Periods after the path's last sample (settling and braking to rest) keep its last point.
    """
    desired = path_positions(run)
    padding = np.repeat(desired[-1:], count - len(desired), axis=0)
    return CONTROL_PERIOD * np.arange(count), np.vstack([desired, padding])


def path_positions(run: Run) -> np.ndarray:
    """Return the desired tip positions (samples, 3), in m, at constant speed along the path."""
    fraction = np.linspace(0.0, 1.0, run.samples)
    if run.task == 'line':
        return LINE_START + fraction[:, None] * (LINE_END - LINE_START)
    if run.task == 'circle':
        angle = 2.0 * np.pi * fraction
        return np.column_stack([CIRCLE_CENTRE[0] + CIRCLE_RADIUS * np.cos(angle),
                                CIRCLE_CENTRE[1] + CIRCLE_RADIUS * np.sin(angle),
                                np.full(run.samples, CIRCLE_HEIGHT)])
    raise ValueError(f'unknown task {run.task!r}; the tasks are {TASKS}')


def run_settings(run: Run) -> SolverSettings:
    """Return the solver settings of a run: the paper's (eta 0.5, squared error 1e-6)."""
    return SolverSettings.paper(enforce_limits=run.enforce_limits)


def start_configuration(model: ArmModel, run: Run) -> np.ndarray:
    """Solve the setting's home pose onto the path's first point with the run's limits."""
    settings = SolverSettings.paper(enforce_limits=run.enforce_limits,
                                    position_tolerance=START_TOLERANCE,
                                    max_iterations=START_ITERATIONS)
    result = ActiveSetIK(model, settings).solve(path_positions(run)[0], run.setting.home)
    if not result.converged:
        raise RuntimeError(f'{run.name}: the start configuration did not converge '
                           f'({result.position_error:.3g} m, {result.status})')
    return result.q
