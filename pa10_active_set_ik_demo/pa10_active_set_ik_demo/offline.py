# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The demo's runs without a ROS graph: the node's own parameters, the library's ``track``.

The online and the offline demo must compute the same thing, so both start from the same
description of a run: the packaged config/pa10.yaml that ik_node is started with, plus the
few parameters a run overrides (:func:`run_overrides`; the online demo passes them to the node
as ``-p name:=value``). Offline, those values go through the node's own validation
(``load_config``) and the resulting solver tracks the path exactly as the node
does when a ``nav_msgs/Path`` arrives: one sample per control period from the initial positions.
"""

import numpy as np
from pa10_active_set_ik.ros.config import load_config, NodeConfig

from .paper_tasks import CONTROL_PERIOD, JOINTS, path_positions, path_times, Run
from .series import Series


def run_overrides(run: Run, start) -> dict:
    """
    Parameters a run sets on top of the packaged YAML (see online.path_message).

    The paper's runs take the paper's setting: its stopping rule, no acceleration limits.
    """
    return {'method': 'paper', 'enforce_limits': run.enforce_limits,
            'initial_positions': [float(v) for v in start],
            'control_rate': 1.0 / CONTROL_PERIOD,
            'path_default_period': CONTROL_PERIOD,
            'period_stop': 'tolerance',
            **{f'joint_limits.{joint}.has_acceleration_limits': False for joint in JOINTS}}


def node_config(overrides: dict | None = None) -> NodeConfig:
    """Validate the packaged YAML plus ``overrides`` as ik_node does at start-up."""
    return load_config(overrides=overrides)


def offline_series(run: Run, start) -> Series:
    """Track the run's path with the solver the node would build for it."""
    config = node_config(run_overrides(run, start))
    desired = path_positions(run)
    result = config.make_solver().track(desired, config.period, config.initial_positions)
    return Series(run=run, time=path_times(run), desired=desired, q=result.q,
                  velocity=result.velocity, reported_error=result.position_error,
                  iterations=result.iterations, converged=result.converged,
                  backtracked=result.backtracked, start=np.asarray(start, dtype=float))
