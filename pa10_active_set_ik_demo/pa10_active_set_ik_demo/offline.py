# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The demo's runs without a ROS graph: the node's own parameters, the library's ``track``.

doc/design.md, "The demo online and offline: one description of a run".
"""

import numpy as np
from pa10_active_set_ik.ros.config import NodeConfig
from pa10_active_set_ik.ros.files import load_config

from .paper_tasks import CONTROL_PERIOD, JOINTS, path_positions, played_targets, Run
from .series import Series

NO_ACCELERATION_LIMITS = {f'joint_limits.{joint}.has_acceleration_limits': False
                          for joint in JOINTS}     # the paper's setting


def run_overrides(run: Run, start) -> dict:
    """
    Parameters a run sets on top of the packaged YAML (see online.path_message).

    The paper's runs take the paper's setting: its method and stopping rule, no acceleration
    limits. The acceleration-limited runs keep the YAML's acceleration limits and name the rest
    of what they show (the coupled method, the continuous rule) so the YAML cannot change it.
    """
    common = {'enforce_limits': run.enforce_limits,
              'initial_positions': [float(v) for v in start],
              'control_rate': 1.0 / CONTROL_PERIOD,
              'path_default_period': CONTROL_PERIOD}
    if run.acceleration_limited:
        return {'method': 'coupled', **common, 'period_stop': 'continuous'}
    return {'method': 'paper', **common, 'period_stop': 'tolerance', **NO_ACCELERATION_LIMITS}


def node_config(overrides: dict | None = None) -> NodeConfig:
    """Validate the packaged YAML plus ``overrides`` as ik_node does at start-up."""
    return load_config(overrides=overrides)


def offline_series(run: Run, start) -> Series:
    """Track the run's path with the solver the node would build for it, to rest."""
    config = node_config(run_overrides(run, start))
    result = config.make_solver().track(path_positions(run), config.period,
                                        config.initial_positions)
    time, desired = played_targets(run, len(result.q))
    return Series(run=run, time=time, desired=desired, q=result.q,
                  velocity=result.velocity, reported_error=result.position_error,
                  iterations=result.iterations, converged=result.converged,
                  backtracked=result.backtracked, start=np.asarray(start, dtype=float))
