# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The demo's runs without a ROS graph: the node's own parameters, the library's ``track``.

The online and the offline demo must compute the same thing, so both start from the same
description of a run: the packaged config/pa10.yaml that ik_node is started with, plus the
few parameters a run overrides (:func:`run_overrides`; the online demo passes them to the node
as ``-p name:=value``). Offline, those values go through the node's own validation
(:func:`config.build_config`) and the resulting solver tracks the path exactly as the node
does when a ``nav_msgs/Path`` arrives: one sample per control period from the initial positions.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import numpy as np
import yaml

from .config import build_config, joint_specs, load_model, NodeConfig, ROBOT_SPECS, \
    SETTINGS_SPECS
from .demo_series import Series
from .paper_tasks import CONTROL_PERIOD, path_positions, path_times, Run

PACKAGE = 'pa10_active_set_ik'
NODE_NAME = 'pa10_ik'


def packaged_parameters_file() -> Path:
    """Return the installed config/pa10.yaml, the file ik_node is started with."""
    return Path(get_package_share_directory(PACKAGE)) / 'config' / 'pa10.yaml'


def run_overrides(run: Run, start) -> dict:
    """Parameters a run sets on top of the packaged YAML (see demo_online.path_message)."""
    return {'method': 'paper', 'enforce_limits': run.enforce_limits,
            'initial_positions': [float(v) for v in start],
            'control_rate': 1.0 / CONTROL_PERIOD,
            'path_default_period': CONTROL_PERIOD}


def node_config(overrides=None) -> NodeConfig:
    """Validate the packaged YAML plus ``overrides`` as ik_node does at start-up."""
    with open(packaged_parameters_file()) as stream:
        document = yaml.safe_load(stream) or {}
    given = {}
    for key in ('/**', NODE_NAME, '/' + NODE_NAME):
        given.update(_flatten((document.get(key) or {}).get('ros__parameters', {})))
    given.update(overrides or {})
    robot = {spec.name: given.get(spec.name, spec.default) for spec in ROBOT_SPECS}
    urdf = load_model(robot)
    values = {**robot, **{spec.name: given.get(spec.name, spec.default)
                          for spec in joint_specs(urdf) + SETTINGS_SPECS}}
    return build_config(values, urdf)


def offline_series(run: Run, start) -> Series:
    """Track the run's path with the solver the node would build for it."""
    config = node_config(run_overrides(run, start))
    desired = path_positions(run)
    result = config.make_solver().track(desired, config.period, config.initial_positions)
    return Series(run=run, time=path_times(run), desired=desired, q=result.q,
                  velocity=result.velocity, reported_error=result.position_error,
                  iterations=result.iterations, converged=result.converged,
                  backtracked=result.backtracked, start=np.asarray(start, dtype=float))


def _flatten(parameters: dict, prefix: str = '') -> dict:
    """Nested YAML mappings as ROS parameter names: joint_limits.joint1.max_velocity."""
    flat = {}
    for name, value in parameters.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f'{prefix}{name}.'))
        else:
            flat[f'{prefix}{name}'] = value
    return flat
