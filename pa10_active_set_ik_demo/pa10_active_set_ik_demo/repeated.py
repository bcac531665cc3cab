# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The paper's circle repeated lap after lap, with the posture objective off and on.

doc/design.md, "The demo's tasks: duration, sampling and start".
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .offline import NO_ACCELERATION_LIMITS, node_config
from .paper_tasks import path_positions, Run, SLOW, start_configuration

LAPS = 20
REPEATED_WEIGHT = 0.1
REPEATED_RUN = Run('circle', SLOW, True)


@dataclass(frozen=True)
class Laps:
    """Each lap's first configuration (laps, n: at its first sample) and largest error (m)."""

    posture_weight: float
    starts: np.ndarray
    worst_error: np.ndarray


def repeated_laps(weight: float, laps: int = LAPS) -> Laps:
    """Track ``laps`` laps of the slow constrained circle with ``posture_weight`` = weight."""
    lap = path_positions(REPEATED_RUN)[:-1]          # the last sample closes the circle
    base = node_config()
    start = start_configuration(base.model, REPEATED_RUN)
    config = node_config({'posture_weight': weight, **NO_ACCELERATION_LIMITS,
                          'initial_positions': [float(v) for v in start]})
    track = config.make_solver().track(np.tile(lap, (laps, 1)), config.period,
                                       config.initial_positions)
    return Laps(weight, track.q[::len(lap)],
                track.position_error.reshape(laps, len(lap)).max(axis=1))


def write_laps_csv(runs: list, path: Path) -> Path:
    """Write one row per run and lap: weight, lap, lap-start joint angles (rad), worst error."""
    n = runs[0].starts.shape[1]
    header = ['posture_weight', 'lap'] + [f'q{i + 1}' for i in range(n)] + ['worst_error']
    rows = [','.join(header)]
    for run in runs:
        for lap, (q, error) in enumerate(zip(run.starts, run.worst_error), 1):
            rows.append(','.join([repr(run.posture_weight), str(lap)]
                                 + [repr(float(v)) for v in q] + [repr(float(error))]))
    path.write_text('\n'.join(rows) + '\n')
    return path
