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
from pa10_active_set_ik.ik.model import ArmModel, DEFAULT_BASE_FRAME, DEFAULT_TIP_FRAME

sys.path.insert(0, str(Path(__file__).resolve().parent))
import targets as problem  # noqa: E402  (the benchmarks folder is not a package)

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / 'bench_output'
BENCH_PYTHON = ROOT / '.bench_venv' / 'bin' / 'python'
POSTURE_ARGS = ['--laps', '5', '--paper-laps', '3', '--count', '200', '--duration', '5']


def export_targets(path: Path, count: int) -> None:
    """Write the target set and the shared settings as NPZ (numpy only to read)."""
    arm = ArmModel.from_urdf()
    target_set = problem.make_targets(arm, count)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, configurations=target_set.configurations, positions=target_set.positions,
             rotations=target_set.rotations, seed=problem.SEED_CONFIGURATION,
             random_seeds=target_set.seeds,
             lower=arm.lower, upper=arm.upper,
             position_tolerance=problem.POSITION_TOLERANCE,
             orientation_tolerance=problem.ORIENTATION_TOLERANCE,
             time_budget=problem.TIME_BUDGET, urdf='urdf/pa10.urdf',
             base_frame=DEFAULT_BASE_FRAME, tip_frame=DEFAULT_TIP_FRAME)


def our_rows(count: int, quick: bool) -> list:
    """Run solve_bench.py in this process; return its rows at the shared budget."""
    if not (ROOT / 'benchmarks' / 'solve_bench.py').is_file():
        print('run_all: benchmarks/solve_bench.py is not there yet: skipping our solver')
        return []
    import solve_bench
    argv = ['--count', str(count), '--json', str(OUTPUT / 'solve_bench.json')]
    payload = solve_bench.main(argv + (['--no-unbudgeted'] if quick else []))
    budget_ms = problem.TIME_BUDGET * 1e3
    return [{**row, 'solver': f"ours ({row['method']})"} for row in payload['rows']
            if row['budget_ms'] == budget_ms]


def in_bench_venv(script: str, *args) -> None:
    """Run one benchmark script in .bench_venv, streaming its output."""
    subprocess.run([str(BENCH_PYTHON), str(ROOT / 'benchmarks' / script), *args], check=True,
                   cwd=ROOT)


def combined_table(rows: list) -> list:
    """Add to every row its median's ratio to the fastest peer's on the same task and scenario."""
    table = []
    for task, scenario in itertools.product(('3-D', '6-D'),
                                            [s.label for s in problem.SCENARIOS]):
        same = [r for r in rows if r['task'] == task and r['scenario'] == scenario]
        peers = [r for r in same if not r['solver'].startswith('ours')]
        fastest = min(peers, key=lambda r: r['time_ms']['median']) if peers else None
        for row in same:
            ratio = row['time_ms']['median'] / fastest['time_ms']['median'] if fastest else None
            table.append({**row, 'fastest_peer': fastest and fastest['solver'],
                          'median_ratio_to_fastest_peer': ratio})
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
    parser.add_argument('--count', type=int, default=problem.COUNT)
    parser.add_argument('--quick', action='store_true',
                        help='skip our runs without a time budget')
    args = parser.parse_args(argv)
    machine = problem.machine()
    print(f"run_all: {datetime.date.today()}, {machine['cpu']}, {machine['cores']} cores, "
          f"Python {machine['python']}; {args.count} targets, budget "
          f'{problem.TIME_BUDGET * 1e3:g} ms, scenarios: '
          + ', '.join(s.label for s in problem.SCENARIOS))
    targets_path = OUTPUT / 'targets.npz'
    export_targets(targets_path, args.count)
    rows = our_rows(args.count, args.quick)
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
