# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
From the Pinocchio model of a whole URDF to the serial chain that ``ArmModel`` computes on.

Which frames and joints a chain may have: doc/design.md, "Any serial chain of a URDF: the
chain's own model" and the three sections after it.
"""

from collections.abc import Mapping
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError

# What Pinocchio raises (Boost.Python translates the C++ exceptions to these).
PINOCCHIO_ERRORS = (RuntimeError, ValueError, IndexError, OverflowError)
# Pinocchio's continuous joints (two coordinates), and the one-coordinate joint of each axis.
_CONTINUOUS = {'JointModelRUBX': pin.JointModelRX, 'JointModelRUBY': pin.JointModelRY,
               'JointModelRUBZ': pin.JointModelRZ}
_CONTINUOUS_UNALIGNED = 'JointModelRevoluteUnboundedUnaligned'
# The URDF names of Pinocchio's multi-coordinate joints, for the error message.
_KINDS = {'JointModelFreeFlyer': 'floating', 'JointModelPlanar': 'planar',
          'JointModelSpherical': 'spherical', 'JointModelSphericalZYX': 'spherical'}


def mimic_joints(urdf: str) -> dict[str, str]:
    """Return {joint: the joint it mimics} of the URDF XML text ``urdf``."""
    try:
        root = ElementTree.fromstring(urdf)
    except ElementTree.ParseError as error:
        raise ModelError(f'cannot parse the URDF XML: {error}') from error
    mimics = {}
    for joint in root.iter('joint'):
        mimic = joint.find('mimic')
        if mimic is not None:
            mimics[joint.get('name', '')] = mimic.get('joint', '')
    return mimics


def frame_id(model: pin.Model, name: str) -> int:
    """Return the index of the frame called ``name``: a link's (BODY) frame first."""
    candidates = [i for i, frame in enumerate(model.frames) if frame.name == name]
    bodies = [i for i in candidates if model.frames[i].type == pin.FrameType.BODY]
    if len(bodies) == 1:
        return bodies[0]
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise ModelError(f'unknown frame {name!r}; the URDF has '
                         f'{sorted({f.name for f in model.frames})}')
    described = ', '.join(f'{model.frames[i].type.name} frame {i} on joint '
                          f'{model.names[model.frames[i].parentJoint]!r}' for i in candidates)
    raise ModelError(f'frame name {name!r} is ambiguous: {len(candidates)} frames have it '
                     f'({described}) and {"none" if not bodies else "more than one"} is a '
                     "link's BODY frame; rename the frames so that the one meant is unique")


def serial_chain(model: pin.Model, base_frame: str, tip_frame: str,
                 mimic: Mapping[str, str]) -> tuple[pin.Model, int]:
    """
    Return the chain's own model, rooted at the base frame, and the index of its tip frame.

    The chain's joints keep their names, placements, inertias and velocity limits; the first
    one is placed in the base frame, so the model's world is the base frame, and every other
    joint of the URDF is left out (locked: the base frame is fixed to the joint it is on).
    ``mimic`` maps a mimic joint's name to its leader's (:func:`mimic_joints`). Raises
    ModelError when the frames do not make a serial chain of supported joints.
    """
    base = model.frames[frame_id(model, base_frame)]
    tip = model.frames[frame_id(model, tip_frame)]
    chain = _joint_path(model, tip.parentJoint)
    if base.parentJoint not in (0, *chain):
        raise ModelError(f'base frame {base_frame!r} is not on the path from the root '
                         f'to tip frame {tip_frame!r}: not a serial chain')
    chain = chain[chain.index(base.parentJoint) + 1:] if base.parentJoint else chain
    if not chain:
        raise ModelError(f'no joint between {base_frame!r} and {tip_frame!r}')
    for j in chain:
        _check_joint(model, j, mimic)
    arm = pin.Model()
    arm.name = model.name
    lower, upper, velocity = [], [], []
    parent = 0
    for j in chain:
        # The first joint hangs from the base frame's joint, as the base frame does.
        placement = (model.jointPlacements[j] if parent
                     else base.placement.inverse() * model.jointPlacements[j])
        joint, bounded = _one_coordinate(model.joints[j])
        parent = arm.addJoint(parent, joint, placement, model.names[j])
        arm.appendBodyToJoint(parent, model.inertias[j], pin.SE3.Identity())
        q, v = model.idx_qs[j], model.idx_vs[j]
        lower.append(model.lowerPositionLimit[q] if bounded else -np.inf)
        upper.append(model.upperPositionLimit[q] if bounded else np.inf)
        velocity.append(model.velocityLimit[v])
    tip_id = arm.addFrame(pin.Frame(tip.name, parent, tip.placement, tip.type), False)
    arm.lowerPositionLimit = np.array(lower)
    arm.upperPositionLimit = np.array(upper)
    arm.velocityLimit = np.array(velocity)
    return arm, tip_id


def _check_joint(model: pin.Model, j: int, mimic: Mapping[str, str]) -> None:
    """Raise ModelError unless joint ``j`` is a supported chain joint."""
    name, kind = model.names[j], model.joints[j].shortname()
    if name in mimic:
        raise ModelError(f'joint {name!r} mimics {mimic[name]!r} (URDF <mimic>) and is between '
                         'the base and tip frames: mimic joints are supported off the chain '
                         '(locked) only; choose frames that leave it out')
    if model.nvs[j] == 1 and (model.nqs[j] == 1 or kind in _CONTINUOUS
                              or kind == _CONTINUOUS_UNALIGNED):
        return
    raise ModelError(f'joint {name!r} is a {_KINDS.get(kind, "multi-DoF")} joint ({kind}, '
                     f'{model.nqs[j]} position coordinates); only revolute, continuous and '
                     'prismatic joints are supported between the base and tip frames')


def _one_coordinate(joint: pin.JointModel) -> tuple[pin.JointModel, bool]:
    """
    Return the joint model to build a chain joint with, and whether it has position limits.

    A continuous joint (two coordinates, cos and sin) becomes the revolute joint of its axis.
    """
    kind = joint.shortname()
    if kind in _CONTINUOUS:
        return _CONTINUOUS[kind](), False
    if kind == _CONTINUOUS_UNALIGNED:
        return pin.JointModelRevoluteUnaligned(_axis(joint)), False
    return joint, True


def _axis(joint: pin.JointModel) -> np.ndarray:
    """Return the rotation axis of a revolute joint model: its motion subspace's angular part."""
    data = joint.createData()
    joint.calc(data, np.array([1.0, 0.0]))    # (cos, sin) of angle 0; S is the same at any
    return np.array(data.S).reshape(6)[3:]


def _joint_path(model: pin.Model, joint: int) -> list[int]:
    """Joint indices from the root (excluded) down to ``joint`` (included)."""
    path = []
    while joint:
        path.append(joint)
        joint = model.parents[joint]
    return path[::-1]
