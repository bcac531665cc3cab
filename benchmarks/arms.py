# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The arms of the multi-arm single-point table: example-robot-data's 6- and 7-DOF arms.

Each arm is written as a chain-only URDF (the links and joints from its base frame to its tip
frame, without meshes, grippers or other branches), which every solver of the table reads:
ours, TRAC-IK and Robotics Toolbox's ``ik_LM`` see the same joints, limits and frames.
Continuous joints become revolute joints with the limits their URDF gives them (Kinova's
+-2 pi), so that every solver bounds them alike. No Pinocchio: the peers' .bench_venv reads
this module too.
"""

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
import sys
import xml.etree.ElementTree as ElementTree

sys.path.insert(0, str(Path(__file__).resolve().parent))
import targets as problem  # noqa: E402  (the benchmarks folder is not a package)

DISTRIBUTION = 'example-robot-data'
# The scenarios of the multi-arm table: from either seed, at the tighter tolerance.
SCENARIOS = tuple(s for s in problem.SCENARIOS
                  if s.position_tolerance < problem.POSITION_TOLERANCE)
COUNT = 300     # targets per arm


@dataclass(frozen=True)
class Arm:
    """One arm: its URDF inside example-robot-data's robots/ folder, base and tip frames."""

    name: str
    urdf: str
    base: str
    tip: str


ARMS = (
    Arm('Panda', 'panda_description/urdf/panda.urdf', 'panda_link0', 'panda_hand_tcp'),
    Arm('UR5', 'ur_description/urdf/ur5_robot.urdf', 'base_link', 'tool0'),
    Arm('Kinova j2s6s200', 'kinova_description/robots/kinova.urdf', 'j2s6s200_link_base',
        'j2s6s200_end_effector'),
    Arm('xArm7', 'xarm_description/urdf/xarm7.urdf', 'link_base', 'link_eef'),
    Arm('Unitree Z1', 'z1_description/urdf/z1.urdf', 'link00', 'link06'),
    Arm('TALOS left arm', 'talos_data/robots/talos_left_arm.urdf', 'arm_left_1_link',
        'gripper_left_base_link'),
)


def robots_folder() -> Path:
    """Return example-robot-data's robots/ folder (its wheel installs it as data files)."""
    try:
        files = metadata.files(DISTRIBUTION) or []
    except metadata.PackageNotFoundError:
        raise SystemExit(f'{DISTRIBUTION} is not installed: pip install {DISTRIBUTION}') \
            from None
    for file in files:
        parts = file.parts
        if 'robots' in parts and parts[-1].endswith('.urdf'):
            return Path(file.locate()).parents[len(parts) - parts.index('robots') - 2]
    raise SystemExit(f'{DISTRIBUTION} has no robots/ folder')


def chain_urdf(arm: Arm, folder: Path | None = None) -> str:
    """Return the URDF text of the chain from ``arm.base`` to ``arm.tip``, joints made bounded."""
    robot = ElementTree.parse((folder or robots_folder()) / arm.urdf).getroot()
    joints = {joint.find('child').get('link'): joint for joint in robot.findall('joint')}
    chain, link = [], arm.tip
    while link != arm.base:
        if link not in joints:
            raise SystemExit(f'{arm.name}: no chain from {arm.base} to {arm.tip}')
        chain.append(joints[link])
        link = joints[link].find('parent').get('link')
    links = {arm.base} | {joint.find('child').get('link') for joint in chain}
    out = ElementTree.Element('robot', name=robot.get('name', arm.name))
    for element in robot.findall('link'):
        if element.get('name') in links:
            out.append(ElementTree.Element('link', name=element.get('name')))
    for joint in reversed(chain):
        copy = ElementTree.SubElement(out, 'joint', name=joint.get('name'),
                                      type=joint.get('type'))
        for tag in ('parent', 'child', 'origin', 'axis', 'limit'):
            found = joint.find(tag)
            if found is not None:
                ElementTree.SubElement(copy, tag, found.attrib)
        if copy.get('type') == 'continuous':
            copy.set('type', 'revolute')
    return ElementTree.tostring(out, encoding='unicode')


def write_chain_urdfs(folder: Path) -> dict[str, Path]:
    """Write every arm's chain URDF into ``folder``; return the path of each by arm name."""
    folder.mkdir(parents=True, exist_ok=True)
    robots = robots_folder()
    paths = {}
    for arm in ARMS:
        path = folder / (arm.name.replace(' ', '_') + '.urdf')
        path.write_text(chain_urdf(arm, robots))
        paths[arm.name] = path
    return paths
