# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The benchmark problem set: seeded random reachable PA-10 targets, shared by every solver.

Targets are the forward kinematics of configurations drawn uniformly inside 90 % of the joint
limits, so each has an exact solution within the limits. Every benchmark (ours and the peers')
reads the same set, so their numbers compare like with like.
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path
import platform
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # only the product's venv has Pinocchio; the peers' .bench_venv reads this too
    from pa10_active_set_ik import ArmModel

SEED_CONFIGURATION = np.array([0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0])
COUNT = 1000
RANDOM_SEED = 20261212
LIMIT_FRACTION = 0.9
POSITION_TOLERANCE = 1e-4    # m
ORIENTATION_TOLERANCE = 1e-3  # rad
TIME_BUDGET = 5e-3           # s per solve


@dataclass(frozen=True)
class TargetSet:
    """Configurations and the tip poses they reach (positions (N, 3), rotations (N, 3, 3))."""

    configurations: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray


def make_targets(arm: 'ArmModel', count: int = COUNT, seed: int = RANDOM_SEED) -> TargetSet:
    """Draw ``count`` reachable targets from a fixed seed."""
    rng = np.random.default_rng(seed)
    middle, half = (arm.upper + arm.lower) / 2, (arm.upper - arm.lower) / 2 * LIMIT_FRACTION
    configurations = rng.uniform(middle - half, middle + half, size=(count, arm.n))
    poses = np.array([arm.pose(q) for q in configurations])
    return TargetSet(configurations, poses[:, :3, 3], poses[:, :3, :3])


def machine() -> dict:
    """Describe the machine a benchmark ran on."""
    model = platform.processor() or 'unknown'
    cpuinfo = Path('/proc/cpuinfo')
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    return {'cpu': model, 'cores': len(os.sched_getaffinity(0)),
            'python': platform.python_version(), 'platform': platform.platform()}


def percentiles(values) -> dict:
    """Median, p90 and p99 of ``values``."""
    values = np.asarray(values, dtype=float)
    return {'median': float(np.median(values)), 'p90': float(np.percentile(values, 90)),
            'p99': float(np.percentile(values, 99))}


def write_json(path: Path, payload: dict) -> None:
    """Write ``payload`` as indented JSON, creating the folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2) + '\n')
