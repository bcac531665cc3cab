# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
paper_demo: the paper's two Section 5 tasks through ik_node (``--offline``: the library).

Writes results.md, summary.json, series/, figures/ and, online, logs/ to the output
directory; the tasks are doc/design.md's "The demo's tasks: duration, sampling and start".
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

from .figures import write_figures, write_laps_figure, write_motion_figures
from .metrics import summarise
from .offline import node_config, offline_series, run_overrides
from .paper_tasks import all_runs, FAST, start_configuration
from .repeated import repeated_laps, REPEATED_WEIGHT, write_laps_csv
from .report import markdown, summary_json
from .ros_domain import isolate
from .series import write_csv


def _arguments(argv):
    parser = argparse.ArgumentParser(
        prog='paper_demo', description="Run the paper's line and circle tasks, unconstrained "
        'and constrained, through ik_node (or the library with --offline), and write tables, '
        'CSV series and figures.')
    parser.add_argument('--offline', action='store_true',
                        help='call the solver library directly; no ROS graph, no node')
    parser.add_argument('--output', type=Path, default=Path('demo_output'),
                        help='directory for results.md, summary.json, series/, figures/, '
                        'logs/ (default: %(default)s)')
    return parser.parse_args(argv)


def _progress(done, total):
    print(f'    played {done}/{total} samples', flush=True)


def _run_all(runs, model, online: bool, output: Path):
    """Return the series of every run, printing progress."""
    if online:
        from .online import record_run   # imports rclpy: only when a ROS graph is used
    series = []
    for number, run in enumerate(runs, 1):
        print(f'[{number}/{len(runs)}] {run.task} task, {run.setting.name} setting '
              f'({run.setting.duration:g} s, {run.samples} samples), {run.mode}', flush=True)
        start = start_configuration(model, run)
        print('    start (deg): ' + ', '.join(f'{v:.1f}' for v in np.degrees(start)),
              flush=True)
        if online:
            series.append(record_run(run, start, run_overrides(run, start), model.joint_names,
                                     output / 'logs' / f'{run.name}.log', _progress))
        else:
            series.append(offline_series(run, start))
    return series


def _closed_loop(model, output: Path):
    """Run the fast line on a lagging mock_arm with ik_node's feedback on."""
    from . import closed_loop      # imports rclpy: online only
    run = closed_loop.RUN
    print(f'[closed loop] {run.task} task, {run.setting.name} setting, ik_node with feedback '
          f'on a mock_arm lagging {closed_loop.LAG:g} s', flush=True)
    return closed_loop.record(start_configuration(model, run), output / 'logs')


def _write_closed_loop(loop, model, output: Path) -> tuple:
    """Write the closed loop's CSV and figure; return its results.md section and figure."""
    from . import closed_loop
    closed_loop.write_csv(loop, output / 'series' / 'closed_loop.csv')
    tolerance = node_config({'feedback': True}).feedback.resync_tolerance
    return (closed_loop.markdown(loop, model, tolerance),
            closed_loop.write_figure(loop, output / 'figures' / 'closed_loop.png'))


def _write_results(series: list, loop, config, output: Path) -> tuple[str, list]:
    """Write results.md, summary.json, the CSV series and the figures; return the table."""
    model, settings = config.model, config.settings
    summaries = [summarise(s, model, settings.position_tolerance) for s in series]
    for s in series:
        write_csv(s, output / 'series' / f'{s.run.name}.csv')
    table = markdown(summaries, model, settings)
    figures = []
    if loop is not None:
        section, figure = _write_closed_loop(loop, model, output)
        table += '\n' + section
        figures.append(figure)
    (output / 'results.md').write_text(table)
    (output / 'summary.json').write_text(summary_json(summaries))
    print('writing figures', flush=True)
    paper = [s for s in summaries if not s.series.run.acceleration_limited]
    for pair in zip(paper[::2], paper[1::2]):
        figures += write_figures(pair, model, output / 'figures')
    for summary in summaries:
        if summary.series.run.acceleration_limited:
            figures += write_motion_figures(summary, model, output / 'figures')
    print('repeating the slow circle, posture off and on', flush=True)
    laps = [repeated_laps(weight) for weight in (0.0, REPEATED_WEIGHT)]
    write_laps_csv(laps, output / 'series' / 'circle_repeated_laps.csv')
    figures.append(write_laps_figure(laps, model, output / 'figures' / 'circle_repeated_laps.png'))
    return table, figures


def main(argv=None) -> int:
    """Run every task and write the results; return the exit code."""
    arguments = _arguments(argv)
    began = time.monotonic()
    output = arguments.output
    online = not arguments.offline
    for sub in ('series', 'figures') + (('logs',) if online else ()):
        (output / sub).mkdir(parents=True, exist_ok=True)
    config = node_config()
    model = config.model
    if model.n != len(FAST.home):
        print(f"paper_demo: the paper's tasks are for the 7-joint PA-10; the configured arm "
              f'has {model.n} joints ({", ".join(model.joint_names)})', file=sys.stderr)
        return 2
    if online:
        import rclpy
        domain = isolate()
        print(f'paper_demo: one ik_node process per run, ROS_DOMAIN_ID={domain}, '
              'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST', flush=True)
        rclpy.init()
    else:
        print('paper_demo --offline: the solver library, no ROS graph', flush=True)
    try:
        series = _run_all(all_runs(), model, online, output)
        loop = _closed_loop(model, output) if online else None
    except RuntimeError as error:
        print(f'paper_demo: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('paper_demo: interrupted', file=sys.stderr)
        return 130
    finally:
        if online:
            rclpy.try_shutdown()
    table, figures = _write_results(series, loop, config, output)
    print('\n' + table)
    print(f'paper_demo: wrote {output}/results.md, summary.json, '
          f'{len(series) + (loop is not None)} series/*.csv, '
          f'{len(figures)} figures/*.png in {time.monotonic() - began:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
