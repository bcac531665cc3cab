# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The benchmark problem set: seeded random reachable PA-10 targets, shared by every solver.

Targets are the forward kinematics of configurations drawn uniformly inside 90 % of the joint
limits, so each has an exact solution within the limits. Every benchmark (ours and the peers')
reads the same set, so their numbers compare like with like. Each target is solved in every
scenario: from the home seed or from a seed drawn uniformly over the whole joint range (where a
service user's arm may be), at the default tolerance or a ten times tighter one; acceptance is
the scenario's tolerance, checked by forward kinematics.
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
class Scenario:
    """Where the solves start and how close they must get."""

    seeds: str                   # 'home' (SEED_CONFIGURATION) or 'random' (TargetSet.seeds)
    position_tolerance: float    # m
    orientation_tolerance: float  # rad

    @property
    def label(self) -> str:
        return f'{self.seeds} seed, {self.position_tolerance:g} m'


SCENARIOS = (Scenario('home', POSITION_TOLERANCE, ORIENTATION_TOLERANCE),
             Scenario('random', POSITION_TOLERANCE, ORIENTATION_TOLERANCE),
             Scenario('home', POSITION_TOLERANCE / 10, ORIENTATION_TOLERANCE / 10),
             Scenario('random', POSITION_TOLERANCE / 10, ORIENTATION_TOLERANCE / 10))


@dataclass(frozen=True)
class TargetSet:
    """Configurations, the tip poses they reach, and a random seed for each (N first)."""

    configurations: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    seeds: np.ndarray            # uniform over the whole joint range, one per target
    home: np.ndarray             # the home seed

    def seeds_for(self, scenario: Scenario) -> np.ndarray:
        """Return the seed of every target in ``scenario``."""
        if scenario.seeds == 'home':
            return np.tile(self.home, (len(self.positions), 1))
        return self.seeds


def make_targets(arm: 'ArmModel', count: int = COUNT, seed: int = RANDOM_SEED,
                 home: np.ndarray = SEED_CONFIGURATION) -> TargetSet:
    """Draw ``count`` reachable targets from a fixed seed; ``home`` is the home seed."""
    rng = np.random.default_rng(seed)
    middle, half = (arm.upper + arm.lower) / 2, (arm.upper - arm.lower) / 2 * LIMIT_FRACTION
    configurations = rng.uniform(middle - half, middle + half, size=(count, arm.n))
    poses = np.array([arm.pose(q) for q in configurations])
    seeds = rng.uniform(arm.lower, arm.upper, size=(count, arm.n))
    return TargetSet(configurations, poses[:, :3, 3], poses[:, :3, :3], seeds, home)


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
