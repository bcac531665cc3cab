# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node's parameters on an rclpy node: declared from :mod:`.config`'s specs, with ranges.

rclpy first declares whatever a ``--params-file`` or ``-p`` gave (the node is created with
``automatically_declare_parameters_from_overrides``); those names are checked against the
specs, so that a typo is refused with the closest valid name instead of silently ignored,
then undeclared and declared again with their descriptors.
"""

import array

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from .config import build_config, joint_specs, load_model, NODE_SPECS, NodeConfig, \
    range_error, ROBOT_SPECS, ROS_PARAMETERS, unknown_parameters
from ..exceptions import ConfigError
from ..ik.model import ArmModel


def declare_parameters(node: Node) -> tuple[ArmModel, dict, NodeConfig]:
    """Declare every parameter; return the URDF's model, the values and the configuration."""
    given = _given_parameters(node)
    robot = _declare(node, ROBOT_SPECS, given)
    urdf = load_model(robot)
    unknown = unknown_parameters(given, urdf)
    if unknown:
        raise ConfigError(f'unknown parameters: {unknown}')
    values = {**robot, **_declare(node, joint_specs(urdf) + NODE_SPECS, given)}
    return urdf, values, build_config(values, urdf)


def integers_as_doubles(node: Node, parameters: list[Parameter]) -> list[Parameter]:
    """Let `ros2 param set ... learning_rate 1` set a double parameter to 1.0."""
    coerced = []
    for parameter in parameters:
        declared = (Parameter.Type(node.describe_parameter(parameter.name).type)
                    if node.has_parameter(parameter.name) else None)
        if declared == Parameter.Type.DOUBLE and parameter.type_ == Parameter.Type.INTEGER:
            parameter = Parameter(parameter.name, declared, float(parameter.value))
        elif (declared == Parameter.Type.DOUBLE_ARRAY
              and parameter.type_ == Parameter.Type.INTEGER_ARRAY):
            parameter = Parameter(parameter.name, declared, [float(v) for v in parameter.value])
        coerced.append(parameter)
    return coerced


def plain_value(parameter: Parameter):
    """Return a parameter's value as the node keeps it: a list where rclpy gives an array."""
    value = parameter.value
    return list(value) if isinstance(value, array.array) else value


def _given_parameters(node: Node) -> dict:
    """Return the overrides rclpy declared (name -> value), undeclared for _declare."""
    names = [name for name in node.list_parameters([], 0).names if name not in ROS_PARAMETERS]
    given = {name: node.get_parameter(name).value for name in names}
    for name in names:
        node.undeclare_parameter(name)
    return given


def _declare(node: Node, specs, given: dict) -> dict:
    values = {}
    for spec in specs:
        descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                                         additional_constraints=spec.constraints)
        if spec.bounds and isinstance(spec.bounds[0], int):
            descriptor.integer_range = [IntegerRange(
                from_value=spec.bounds[0], to_value=spec.bounds[1], step=1)]
        elif spec.bounds:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=spec.bounds[0], to_value=spec.bounds[1], step=0.0)]
        try:
            declared = node.declare_parameter(
                spec.name, Parameter.Type.DOUBLE_ARRAY if spec.unset_array else spec.default,
                descriptor)
            values[spec.name] = (spec.default if declared.type_ is Parameter.Type.NOT_SET
                                 else declared.value)
        except InvalidParameterValueException as error:    # outside the descriptor's range
            raise ConfigError(range_error(spec, given.get(spec.name))
                              or f'{spec.name}: {error.args[0]}') from error
        except InvalidParameterTypeException as error:
            raise ConfigError(f'{spec.name}: {error.args[0]}') from error
    return values
