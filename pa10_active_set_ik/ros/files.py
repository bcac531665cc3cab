# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The files ik_node reads (its parameters files) and where the package installs them."""

from pathlib import Path
import re

import yaml

from .config import build_config, joint_specs, load_model, NODE_NAME, NODE_SPECS, NodeConfig, \
    ROBOT_SPECS, unknown_parameters
from ..exceptions import ConfigError
from ..ik.model import PACKAGE, packaged_file

EXECUTABLE = 'ik_node'
# What a --params-file or -p giving [] is told (parameters_file_error).
EMPTY_LIST = ('an empty list is no ROS parameter value (rcl reads it as unset); leave the '
              'parameter out for its default')


def executable_path() -> Path:
    """Return the installed ik_node, where ``ros2 run`` looks: <prefix>/lib/<package>/."""
    from ament_index_python.packages import get_package_prefix   # the only ROS look-up
    return Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / EXECUTABLE


def packaged_parameters_file() -> Path:
    """Return config/pa10.yaml, the parameters file ik_node is started with."""
    return packaged_file('config', 'pa10.yaml')


def read_parameters_file(path: Path, namespace: str = '') -> dict:
    """
    Return the parameters a --params-file gives this node, by their ROS names.

    Sections for every node ('/**') and for this node's name (in ``namespace``, if given)
    are merged in that order, and nested mappings are flattened: joint_limits: {joint1:
    {max_velocity: 1}} gives 'joint_limits.joint1.max_velocity'.
    """
    document = yaml.safe_load(Path(path).read_text()) or {}
    given: dict = {}
    name = '/'.join(filter(None, (namespace.strip('/'), NODE_NAME)))
    for key in dict.fromkeys(('/**', NODE_NAME, '/' + NODE_NAME, name, '/' + name)):
        given.update(_flatten((document.get(key) or {}).get('ros__parameters', {})))
    return given


def load_config(parameters_file: Path | None = None, overrides: dict | None = None) -> NodeConfig:
    """
    Return the NodeConfig ik_node would start with, without ROS.

    From a parameters file (default: the packaged one) plus ``overrides``, validated as at
    start-up.
    """
    return build_config(*_values_and_model(parameters_file, overrides))


def load_values(parameters_file: Path | None = None, overrides: dict | None = None) -> dict:
    """Return the parameter values (name -> value) of :func:`load_config`, not validated."""
    return _values_and_model(parameters_file, overrides)[0]


def _values_and_model(parameters_file: Path | None, overrides: dict | None) -> tuple:
    given = {**read_parameters_file(parameters_file or packaged_parameters_file()),
             **(overrides or {})}
    robot = {spec.name: given.get(spec.name, spec.default) for spec in ROBOT_SPECS}
    urdf = load_model(robot)
    unknown = unknown_parameters(given, urdf)
    if unknown:
        raise ConfigError(f'unknown parameters: {unknown}')
    return {**robot, **{spec.name: given.get(spec.name, spec.default)
                        for spec in joint_specs(urdf) + NODE_SPECS}}, urdf


def _flatten(parameters: dict, prefix: str = '') -> dict:
    """Nested YAML mappings as ROS parameter names."""
    flat = {}
    for name, value in parameters.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f'{prefix}{name}.'))
        else:
            flat[f'{prefix}{name}'] = value
    return flat


def parameters_file_error(args) -> str:
    """
    Say why a ``--params-file`` or ``-p`` among command-line ``args`` cannot be taken; '' if none.

    A file that is no YAML, or an empty list ([]) for this node: rcl reads an empty list as a
    parameter without a value, which rclpy then refuses to declare (with a traceback).
    """
    for flag, value, read in _argument_pairs(args):
        if not read:
            continue
        if flag == '--params-file':
            try:
                given = read_parameters_file(Path(value))
            except (OSError, yaml.YAMLError) as error:
                return f'--params-file {value}: ' + ' '.join(str(error).split())
            except AttributeError:       # not a parameters file's layout: rcl's own error
                continue
            empty = [name for name, given_value in given.items() if given_value == []]
            if empty:
                return f'--params-file {value}: {", ".join(empty)}: {EMPTY_LIST}'
        elif flag in ('-p', '--param') and ':=' in value:
            try:
                if yaml.safe_load(value.split(':=', 1)[1]) == []:
                    return f'-p {value}: {EMPTY_LIST}'
            except yaml.YAMLError:
                pass                # rcl's own error (rclpy.init) says more
    return ''


def parameters_files_missing(args, node: str) -> list[str]:
    """
    Say which ``--params-file`` among command-line ``args`` has no section for ``node``.

    ``node`` is the node's fully qualified name. rcl takes a section whose key matches it, a
    ``*`` for one name and ``**`` for any number; a misspelt key leaves every parameter at
    its default without a word, and a file shared by several nodes may hold none for this one.
    """
    said = []
    for flag, value, read in _argument_pairs(args):
        if flag != '--params-file':
            continue
        if not read:
            said.append(f'--params-file {value} is outside --ros-args: rcl does not read it, '
                        'its parameters are not used')
            continue
        try:
            sections = list(_sections(yaml.safe_load(Path(value).read_text())))
        except (OSError, yaml.YAMLError):
            continue               # parameters_file_error's, or rcl's, to say
        if not any(_names(key, node) for key in sections):
            said.append(f'--params-file {value} has no section for {node} (only '
                        f'{", ".join(sections) or "none"}): its parameters are not used')
    return said


def _sections(document, prefix: str = ''):
    """Yield the node keys of a parameters file, as names from the root: '/ns/node'."""
    if not isinstance(document, dict):
        return
    for key, value in document.items():
        name = f'{prefix}/{str(key).strip("/")}'
        if isinstance(value, dict) and 'ros__parameters' in value:
            yield name
        else:
            yield from _sections(value, name)


def _names(key: str, node: str) -> bool:
    """Say whether a section's ``key`` (``*`` one name, ``**`` any number) names ``node``."""
    pattern = ''.join('(/[^/]+)*' if part == '**' else '/[^/]+' if part == '*'
                      else '/' + re.escape(part) for part in key.strip('/').split('/'))
    return re.fullmatch(pattern, node) is not None


def _argument_pairs(args):
    """Yield each argument with the next and whether rcl reads it: after --ros-args, before --."""
    read = False
    for flag, value in zip(args, args[1:]):
        if flag in ('--ros-args', '--'):
            read = flag == '--ros-args'
        else:
            yield flag, value, read
