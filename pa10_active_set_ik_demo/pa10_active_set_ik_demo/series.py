# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The time series of one demo run, and its CSV form.

Online (recorded from the node's joint_states and ik_status) and offline (from
``ActiveSetIK.track``) runs produce the same :class:`Series`, so the metrics, the figures and
the online/offline comparison never need to know where a run came from. The CSV holds every
number at full precision (``repr`` of a float round-trips exactly), one row per control period,
so that anyone can recompute the results without this package.
"""

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .paper_tasks import Run


@dataclass(frozen=True)
class Series:
    """Per control period k (first axis): the target and what the arm did."""

    run: Run
    time: np.ndarray             # s from the path's first sample
    desired: np.ndarray          # (K, 3) m
    q: np.ndarray                # (K, n) rad at the end of period k
    velocity: np.ndarray         # (K, n) rad/s over period k
    reported_error: np.ndarray   # m, as the solver (or IKStatus) reported it
    iterations: np.ndarray       # inner iterations of period k
    converged: np.ndarray        # bool
    backtracked: np.ndarray      # bool: a step was shortened so the cost would not rise
    start: np.ndarray            # (n,) rad before period 0


def _columns(joints: int):
    return (['k', 't', 'x_d', 'y_d', 'z_d']
            + [f'q{i}' for i in range(1, joints + 1)]
            + [f'dq{i}' for i in range(1, joints + 1)]
            + ['reported_error', 'iterations', 'converged', 'backtracked'])


def write_csv(series: Series, path: Path):
    """Write one row per period; units m, rad, rad/s, s."""
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(_columns(len(series.start)))
        for k in range(len(series.time)):
            writer.writerow(
                [k, repr(float(series.time[k]))]
                + [repr(float(v)) for v in series.desired[k]]
                + [repr(float(v)) for v in series.q[k]]
                + [repr(float(v)) for v in series.velocity[k]]
                + [repr(float(series.reported_error[k])), int(series.iterations[k]),
                   int(bool(series.converged[k])), int(bool(series.backtracked[k]))])
