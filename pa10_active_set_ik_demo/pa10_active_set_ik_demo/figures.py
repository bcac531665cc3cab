# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The demo's figures, after the paper's Figures 1-5, as PNG files (Agg, no display).

What each shows: doc/design.md, "The demo's figures".
"""

from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

from matplotlib.figure import Figure
import numpy as np
from pa10_active_set_ik import ArmModel
from pa10_active_set_ik.ik.model import packaged_urdf
import pinocchio as pin

from .metrics import Summary

DPI = 100
SIZES = {'configuration': (12, 6), 'angles': (12, 8), 'velocities': (12, 8), 'error': (10, 5),
         'laps': (12, 8), 'accelerations': (12, 8)}
COLOURS = {'unconstrained': 'tab:red', 'constrained': 'tab:blue',
           'acceleration-limited': 'tab:green'}
LIMIT_STYLE = {'color': 'black', 'linestyle': '--', 'linewidth': 1.0}
BAND_STYLE = {'color': 'tab:red', 'alpha': 0.12, 'linewidth': 0}


def write_figures(pair, model: ArmModel, directory: Path) -> list:
    """
    Write the figures of one task and setting; return the file paths.

    ``pair`` holds the unconstrained and the constrained :class:`Summary` of the same task and
    setting, in that order.
    """
    run = pair[0].series.run
    stem = f'{run.task}_{run.setting.name}'
    title = f'{run.task}, {run.setting.name} setting ({run.setting.duration:g} s path)'
    files = [_configuration(pair, model, title, directory / f'{stem}_configuration.png'),
             _error(pair, title, directory / f'{stem}_error.png')]
    degrees = 180.0 / np.pi
    files += _per_joint(pair, _Quantity('angles', 'angle', 'deg', model.lower * degrees,
                                        model.upper * degrees),
                        [s.series.q * degrees for s in pair], title, directory)
    files += _per_joint(pair, _velocities(model), [s.series.velocity for s in pair], title,
                        directory)
    return files


def write_motion_figures(summary: Summary, model: ArmModel, directory: Path) -> list:
    """Write the joint velocity and joint acceleration figures of one run; return the paths."""
    run = summary.series.run
    title = (f'{run.task}, {run.setting.name} setting ({run.setting.duration:g} s path, then '
             f'{len(summary.error) - run.samples} periods to rest)')
    accelerations = _Quantity('accelerations', 'acceleration', 'rad/s^2',
                              -model.acceleration_limits, model.acceleration_limits)
    return (_per_joint([summary], _velocities(model), [summary.series.velocity], title,
                       directory)
            + _per_joint([summary], accelerations, [summary.acceleration], title, directory))


class _Quantity(NamedTuple):
    """A joint quantity of a per-joint figure: its names, unit and limits."""

    kind: str           # plural, the figure's file name: 'angles'
    quantity: str       # singular, the legend's: 'angle'
    unit: str
    lower: np.ndarray
    upper: np.ndarray


def _velocities(model: ArmModel) -> _Quantity:
    return _Quantity('velocities', 'velocity', 'rad/s', -model.velocity_limits,
                     model.velocity_limits)


def _figure(kind: str) -> Figure:
    return Figure(figsize=SIZES[kind], dpi=DPI, layout='constrained')


def _save(figure: Figure, path: Path) -> Path:
    figure.savefig(path, dpi=DPI)
    return path


def _joint_origins(q) -> np.ndarray:
    """Return the base and every joint origin of the packaged arm, (n + 1, 3) m."""
    model = _skeleton()
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    return np.array([np.zeros(3)] + [data.oMi[j].translation.copy()
                                     for j in range(1, model.njoints)])


@lru_cache(maxsize=1)
def _skeleton() -> pin.Model:
    """Load the packaged URDF's kinematic tree once, for drawing the arm."""
    return pin.buildModelFromUrdf(str(packaged_urdf()))


def _configuration(pair, model: ArmModel, title: str, path: Path) -> Path:
    figure = _figure('configuration')
    figure.suptitle(f'Final configuration and tip path: {title}')
    arms = [np.vstack([_joint_origins(s.series.q[-1]), model.position(s.series.q[-1])])
            for s in pair]
    tips = [np.array([model.position(q) for q in s.series.q]) for s in pair]
    everything = np.vstack(arms + tips + [pair[0].series.desired])
    centre = (everything.max(axis=0) + everything.min(axis=0)) / 2
    half = (everything.max(axis=0) - everything.min(axis=0)).max() / 2 + 0.05
    for column, (summary, arm, tip) in enumerate(zip(pair, arms, tips)):
        mode = summary.series.run.mode
        axes = figure.add_subplot(1, 2, column + 1, projection='3d')
        axes.plot(*summary.series.desired.T, color='black', linestyle='--', linewidth=1.5,
                  label='desired path')
        axes.plot(*tip.T, color=COLOURS[mode], linewidth=2.0, label='achieved tip path')
        axes.plot(*arm.T, color='dimgray', linewidth=4.0, marker='o', markersize=5,
                  label='arm at the end (joint origins)')
        axes.scatter(*arm[-1], color=COLOURS[mode], s=40, label='tip at the end')
        axes.set_title(f'({"ab"[column]}) {mode}, max error '
                       f'{summary.max_error * 1e3:.3g} mm')
        for axis, name in zip('xyz', ('x (m)', 'y (m)', 'z (m)')):
            getattr(axes, f'set_{axis}lim')(centre['xyz'.index(axis)] - half,
                                            centre['xyz'.index(axis)] + half)
            getattr(axes, f'set_{axis}label')(name)
        axes.set_box_aspect((1, 1, 1))
        axes.legend(loc='upper left', fontsize='small')
    return _save(figure, path)


def _error(pair, title: str, path: Path) -> Path:
    figure = _figure('error')
    axes = figure.add_subplot(1, 1, 1)
    tolerance_mm = pair[0].tolerance * 1e3
    for summary in pair:
        mode = summary.series.run.mode
        axes.semilogy(summary.series.time, np.maximum(summary.error * 1e3, 1e-6),
                      color=COLOURS[mode], label=f'{mode} (max {summary.max_error * 1e3:.3g} mm)')
    _shade_bound(axes, pair[1])
    axes.axhline(tolerance_mm, **LIMIT_STYLE, label=f'stopping tolerance {tolerance_mm:g} mm')
    axes.set_title(f'Tracking error: {title}')
    axes.set_xlabel('time (s)')
    axes.set_ylabel('|tip - desired| (mm, log scale)')
    axes.grid(True, which='major', alpha=0.3)
    axes.legend(loc='best', fontsize='small')
    return _save(figure, path)


def _shade_bound(axes, summary: Summary):
    """Shade the periods where a velocity limit binds in the constrained run."""
    bound = summary.velocity_bound
    if not bound.any():
        return
    time = summary.series.time
    step = time[1] - time[0] if len(time) > 1 else 1.0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bound.astype(int), [0]])))
    for number, (first, end) in enumerate(zip(edges[::2], edges[1::2])):
        axes.axvspan(time[first] - step / 2, time[end - 1] + step / 2, color='tab:orange',
                     alpha=0.2, linewidth=0,
                     label='constrained: a velocity limit binds' if number == 0 else None)


def _per_joint(pair, shown: _Quantity, values, title: str, directory: Path) -> list:
    """One figure per mode: a panel per joint, its limits as dashed lines and shaded bands."""
    kind, quantity, unit, lower, upper = shown
    low = np.minimum(lower, np.min([v.min(axis=0) for v in values], axis=0))
    high = np.maximum(upper, np.max([v.max(axis=0) for v in values], axis=0))
    margin = 0.08 * (high - low)
    files = []
    for summary, series_values in zip(pair, values):
        run = summary.series.run
        figure = _figure(kind)
        figure.suptitle(f'Joint {kind}, {run.mode} (enforce_limits: '
                        f'{str(run.enforce_limits).lower()}): {title}')
        panels = figure.subplots(4, 2, sharex=True).ravel()
        for joint, axes in enumerate(panels[:len(lower)]):
            bottom, top = low[joint] - margin[joint], high[joint] + margin[joint]
            axes.axhspan(upper[joint], top, **BAND_STYLE)
            axes.axhspan(bottom, lower[joint], **BAND_STYLE, label='beyond the limit')
            axes.axhline(upper[joint], **LIMIT_STYLE, label='limit')
            axes.axhline(lower[joint], **LIMIT_STYLE)
            axes.plot(summary.series.time, series_values[:, joint],
                      color=COLOURS[run.mode], linewidth=1.5, label=f'joint {quantity}')
            axes.set_ylim(bottom, top)
            axes.set_ylabel(f'joint {joint + 1} ({unit})')
            axes.set_title(f'joint {joint + 1}: limits {lower[joint]:.4g} to {upper[joint]:.4g} '
                           f'{unit}', fontsize='medium')
            axes.grid(True, alpha=0.3)
        for axes in panels[len(lower) - 2:len(lower)]:     # the lowest panel of each column
            axes.set_xlabel('time (s)')
            axes.xaxis.set_tick_params(labelbottom=True)
        legend = panels[-1]
        legend.axis('off')
        legend.legend(*panels[0].get_legend_handles_labels(), loc='center', fontsize='large')
        files.append(_save(figure, directory / f'{run.name}_{kind}.png'))
    return files


def write_laps_figure(runs: list, model: ArmModel, path: Path) -> Path:
    """Draw each joint's lap-start angle over the laps of ``runs`` (posture off, then on)."""
    figure = _figure('laps')
    figure.suptitle(f'circle, slow setting, repeated {len(runs[0].starts)} laps: '
                    'configuration at the start of each lap')
    panels = figure.subplots(4, 2, sharex=True).ravel()
    laps = np.arange(1, len(runs[0].starts) + 1)
    colours = ('tab:red', 'tab:blue')
    for run, colour in zip(runs, colours):
        label = (f'posture_weight {run.posture_weight:g}'
                 + (' (off, the paper)' if not run.posture_weight else ''))
        for joint, axes in enumerate(panels[:model.n]):
            axes.plot(laps, np.degrees(run.starts[:, joint]), 'o-', color=colour,
                      markersize=3, linewidth=1.2, label=label)
        panels[model.n].semilogy(laps, run.worst_error * 1e3, 'o-', color=colour,
                                 markersize=3, linewidth=1.2, label=label)
    for joint, axes in enumerate(panels[:model.n]):
        axes.set_ylabel(f'joint {joint + 1} (deg)')
        axes.grid(True, alpha=0.3)
    errors = panels[model.n]
    errors.set_ylabel('largest error in the lap (mm)')
    errors.grid(True, alpha=0.3)
    errors.legend(loc='best', fontsize='small')
    for axes in panels[-2:]:
        axes.set_xlabel('lap')
        axes.xaxis.set_tick_params(labelbottom=True)
    return _save(figure, path)
