# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Run every benchmark of ``make bench``: one combined single-point table, then streaming.

1. Export the shared target set (benchmarks/targets.py) to bench_output/targets.npz, for the
   peers' environment, which has no Pinocchio.
2. Run our solver's benchmark, benchmarks/solve_bench.py (skipped, saying so, if absent).
3. Set up .bench_venv (scripts/setup_bench_env.sh) and run there the peers
   (benchmarks/peers_bench.py: TRAC-IK, Robotics Toolbox ik_LM) and the coupled-step
   comparison (benchmarks/coupled_bench.py).
4. Print success, limit violations, median/p90/p99 ms and each median's ratio to the fastest
   peer's on the same task (all measured in this run), and write bench_output/bench_summary.json.
   Then the same for each arm of benchmarks/arms.py (example-robot-data's 6- and 7-DOF arms,
   installed in both environments), ours (``coupled``), TRAC-IK and ``ik_LM`` on the arm's
   chain URDF, with each row's median and p99 ratios to each peer's, into
   bench_output/arms_summary.json.
5. Run the streaming benchmarks, each printing its table and writing its JSON:
   benchmarks/stream_bench.py (per-period compute time of the library at 1 kHz and 100 Hz) and
   benchmarks/ros_bench.py (the installed ik_node at 1 kHz over loopback DDS), then
   benchmarks/path_latency_bench.py (path goals: acceptance to first motion, solver lead).
6. Run benchmarks/service_bench.py (solve_ik under 20 concurrent clients against a trivial
   service) and benchmarks/signal_bench.py (exit times after SIGINT / SIGTERM).
7. Run benchmarks/posture_bench.py at a reduced size (POSTURE_ARGS: 5 laps, 3 of the paper's
   circle, 200 targets, 5 s streams; its defaults take several times as long).

    scripts/with_env.sh python benchmarks/run_all.py [--count N] [--quick]
"""

import argparse
import datetime
import itertools
import json
from pathlib import Path
import subprocess
import sys

import numpy as np
from pa10_active_set_ik import Method

sys.path.insert(0, str(Path(__file__).resolve().parent))
import arms  # noqa: E402, I100  (the benchmarks folder is not a package)
import solve_bench  # noqa: E402
import targets as problem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / 'bench_output'
BENCH_PYTHON = ROOT / '.bench_venv' / 'bin' / 'python'
POSTURE_ARGS = ['--laps', '5', '--paper-laps', '3', '--count', '200', '--duration', '5']


def export_targets(path: Path, name: str, count: int) -> None:
    """Write an arm's target set and the shared settings as NPZ (numpy only to read)."""
    arm, target_set, urdf, base, tip = solve_bench.arm_problem(name, count)
    scenarios = problem.SCENARIOS if name == solve_bench.PA10 else arms.SCENARIOS
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, arm=name, configurations=target_set.configurations,
             positions=target_set.positions, rotations=target_set.rotations,
             seed=target_set.home, random_seeds=target_set.seeds, lower=arm.lower,
             upper=arm.upper, scenario_seeds=[s.seeds for s in scenarios],
             scenario_position_tolerance=[s.position_tolerance for s in scenarios],
             scenario_orientation_tolerance=[s.orientation_tolerance for s in scenarios],
             time_budget=problem.TIME_BUDGET, urdf=urdf, base_frame=base, tip_frame=tip)


def our_rows(name: str, count: int, quick: bool, json_path: Path) -> list:
    """Run solve_bench.py for one arm in this process; return its rows at the shared budget."""
    argv = ['--arm', name, '--count', str(count), '--json', str(json_path)]
    payload = solve_bench.main(argv + (['--no-unbudgeted'] if quick else []))
    budget_ms = problem.TIME_BUDGET * 1e3
    return [{**row, 'solver': f"ours ({row['method']})"} for row in payload['rows']
            if row['budget_ms'] == budget_ms]


def in_bench_venv(script: str, *args) -> None:
    """Run one benchmark script in .bench_venv, streaming its output."""
    subprocess.run([str(BENCH_PYTHON), str(ROOT / 'benchmarks' / script), *args], check=True,
                   cwd=ROOT)


def combined_table(rows: list, scenarios: tuple = problem.SCENARIOS) -> list:
    """
    Add to every row its median's ratio to the fastest peer's on the same task and scenario.

    Also, per peer, the ratios of its median and p99 to that peer's (``ratios``).
    """
    table = []
    for task, scenario in itertools.product(('3-D', '6-D'), [s.label for s in scenarios]):
        same = [r for r in rows if r['task'] == task and r['scenario'] == scenario]
        peers = [r for r in same if not r['solver'].startswith('ours')]
        fastest = min(peers, key=lambda r: r['time_ms']['median']) if peers else None
        for row in same:
            ratio = row['time_ms']['median'] / fastest['time_ms']['median'] if fastest else None
            ratios = {peer['solver']: {key: row['time_ms'][key] / peer['time_ms'][key]
                                       for key in ('median', 'p99')} for peer in peers}
            table.append({**row, 'fastest_peer': fastest and fastest['solver'],
                          'median_ratio_to_fastest_peer': ratio, 'ratios': ratios})
    return table


def print_arms_table(table: list) -> None:
    """Print the multi-arm table: every row's median and p99 ratios to each peer's."""
    names = ('TRAC-IK', 'RTB ik_LM')
    print(f"\n{'arm':16} {'solver':16} {'task':4} {'scenario':22} {'success':>8} {'ms p50':>7} "
          f"{'ms p90':>7} {'ms p99':>7} " + ' '.join(f'{n + " p50/p99":>19}' for n in names))
    for row in table:
        t = row['time_ms']
        shown = [f"{row['ratios'][n]['median']:.2f} / {row['ratios'][n]['p99']:.2f}"
                 if n in row['ratios'] else '-' for n in names]
        print(f"{row['arm']:16} {row['solver']:16} {row['task']:4} {row['scenario']:22} "
              f"{row['success_rate']:8.1%} {t['median']:7.3f} {t['p90']:7.3f} {t['p99']:7.3f} "
              + ' '.join(f'{s:>19}' for s in shown))


def arm_tables(count: int) -> list:
    """Run ours and the peers on every arm of benchmarks/arms.py; return the combined rows."""
    table = []
    for arm in arms.ARMS:
        stem = arm.name.replace(' ', '_')
        targets_path, peers_path = OUTPUT / f'targets_{stem}.npz', OUTPUT / f'peers_{stem}.json'
        export_targets(targets_path, arm.name, count)
        rows = our_rows(arm.name, count, True, OUTPUT / f'solve_{stem}.json')
        in_bench_venv('peers_bench.py', '--targets', str(targets_path), '--json',
                      str(peers_path))
        rows += json.loads(peers_path.read_text())['rows']
        table += combined_table(rows, arms.SCENARIOS)
    return table


def print_table(table: list) -> None:
    """Print the combined single-point table."""
    print(f"\n{'solver':16} {'task':4} {'scenario':22} {'success':>8} {'viol':>5} {'ms p50':>8} "
          f"{'ms p90':>8} {'ms p99':>8} {'p50 / fastest peer':>19}")
    for row in table:
        t, ratio = row['time_ms'], row['median_ratio_to_fastest_peer']
        shown = '-' if ratio is None else f"{ratio:.2f} ({row['fastest_peer']})"
        print(f"{row['solver']:16} {row['task']:4} {row['scenario']:22} "
              f"{row['success_rate']:8.1%} "
              f"{row['limit_violations']:5d} {t['median']:8.3f} {t['p90']:8.3f} "
              f"{t['p99']:8.3f} {shown:>19}")


def main(argv=None) -> dict:
    """Run everything, print the combined table, write bench_output/bench_summary.json."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--count', type=int, default=problem.COUNT, help='PA-10 targets')
    parser.add_argument('--quick', action='store_true',
                        help='skip our runs without a time budget')
    args = parser.parse_args(argv)
    machine = problem.machine()
    print(f"run_all: {datetime.date.today()}, {machine['cpu']}, {machine['cores']} cores, "
          f"Python {machine['python']}; {args.count} targets, budget "
          f'{problem.TIME_BUDGET * 1e3:g} ms, scenarios: '
          + ', '.join(s.label for s in problem.SCENARIOS))
    targets_path = OUTPUT / 'targets.npz'
    export_targets(targets_path, solve_bench.PA10, args.count)
    rows = our_rows(solve_bench.PA10, args.count, args.quick, OUTPUT / 'solve_bench.json')
    subprocess.run([str(ROOT / 'scripts' / 'setup_bench_env.sh')], check=True)
    peers_path = OUTPUT / 'peers_bench.json'
    in_bench_venv('peers_bench.py', '--targets', str(targets_path), '--json', str(peers_path))
    in_bench_venv('coupled_bench.py', '--targets', str(targets_path),
                  '--json', str(OUTPUT / 'coupled_bench.json'))
    rows += json.loads(peers_path.read_text())['rows']
    table = combined_table(rows)
    print_table(table)
    payload = {'date': str(datetime.date.today()), 'machine': machine, 'count': args.count,
               'rows': table}
    problem.write_json(OUTPUT / 'bench_summary.json', payload)
    print(f"wrote {OUTPUT / 'bench_summary.json'}")
    tighter = {s.label for s in arms.SCENARIOS}
    arms_table = [{**row, 'arm': solve_bench.PA10} for row in table if row['scenario'] in tighter
                  and row['solver'] != f'ours ({Method.PAPER})'] + arm_tables(arms.COUNT)
    print_table(table)
    print_arms_table(arms_table)
    problem.write_json(OUTPUT / 'arms_summary.json', {
        'date': str(datetime.date.today()), 'machine': machine, 'count': arms.COUNT,
        'rows': arms_table})
    print(f"wrote {OUTPUT / 'arms_summary.json'}")
    import path_latency_bench
    import ros_bench
    import stream_bench
    print('\nstreaming, library level (benchmarks/stream_bench.py)')
    stream_bench.main(['--json', str(OUTPUT / 'stream_bench.json')])
    print('\nstreaming, ROS level (benchmarks/ros_bench.py)')
    ros_bench.main(['--json', str(OUTPUT / 'ros_bench.json')])
    print('\npath goals, acceptance to first motion (benchmarks/path_latency_bench.py)')
    path_latency_bench.main(['--json', str(OUTPUT / 'path_latency.json')])
    import service_bench
    import signal_bench
    print('\nsolve_ik under 20 concurrent clients (benchmarks/service_bench.py)')
    service_bench.main(['--json', str(OUTPUT / 'service_bench.json')])
    print('\nexit after SIGINT / SIGTERM (benchmarks/signal_bench.py)')
    signal_bench.main(['--json', str(OUTPUT / 'signal_bench.json')])
    import posture_bench
    print('\nthe posture objective (benchmarks/posture_bench.py ' + ' '.join(POSTURE_ARGS) + ')')
    posture_bench.main(POSTURE_ARGS + ['--json', str(OUTPUT / 'posture_bench.json')])
    return payload


if __name__ == '__main__':
    main()
