# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node of two source trees under ros_bench.py's loads, interleaved over rounds.

Each round runs every row of PLAN for both trees in turn (the order alternating between
rounds): ros_bench.py's run, the node built in that tree (``make build``), in that tree's
environment, with that tree's packaged YAML; then stream_bench.py's 1 kHz acceleration-limited
period cost with each tree's package. A row with solver worker counts runs the after tree once
per count (``-p solver_workers:=N``; the before tree has no such parameter). Prints the medians
over the rounds: per run, node / bare loop, period-start lateness against the bare loop's,
solve_ik throughput and round trips, the node's compute time; per tree, start-up times and
memory over all its runs; then the ratios the targets are stated in, each the median of the
rounds' ratios. Writes every run and the medians to JSON (after every run).

    scripts/with_env.sh python benchmarks/ros_rounds.py --before TREE [--after TREE]
        [--scenarios stream path] [--rounds N] [--duration S] [--json PATH]
"""

import argparse
import json
from pathlib import Path
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ros_bench  # noqa: E402, I100  (benchmarks/ is not a package)
from ros_bench import Calls, Scenario, Setup  # noqa: E402
from stream_bench import load  # noqa: E402
import targets as problem  # noqa: E402

HERE = Path(__file__).resolve().parent
# (control rate Hz, scenario, calls, the after tree's solver_workers: None = the YAML's)
PLAN = ((1000.0, Scenario.STREAM, Calls.REACHABLE, (None,)),
        (1000.0, Scenario.PATH, Calls.REACHABLE, (None,)),
        (100.0, Scenario.STREAM, Calls.REACHABLE, (None,)),
        (100.0, Scenario.PATH, Calls.REACHABLE, (None,)),
        (1000.0, Scenario.STREAM, Calls.SEARCHING, (1, 2)))
STREAM_BENCH = ('--methods', 'coupled', '--rates', '1000', '--acceleration-limits', 'on')
METHOD = 'coupled'         # the packaged YAML's


def figures(row: dict) -> dict:
    """Return the figures of one run that the table reports, flat."""
    late, bare, srv = row['lateness_ms'], row['baseline']['lateness_ms'], row['solve_ik']
    diagnostics, path = row['diagnostics'] or {}, row['path'] or {}
    return {
        'joint_states': row['joint_states']['rate'], 'bare_loop': row['baseline']['rate'],
        'node_vs_bare': row['node_vs_baseline'], 'skipped': row['joint_states']['overruns'],
        'largest_gap_ms': row['joint_states']['largest_gap_ms'],
        'lateness_p50_ms': late['median'], 'lateness_p99_ms': late['p99'],
        'bare_p50_ms': bare['median'], 'bare_p99_ms': bare['p99'],
        'p99_beyond_bare_ms': late['p99'] - bare['p99'],
        'diagnostics_p50_ms': diagnostics.get('lateness_p50_ms', np.nan),
        'diagnostics_p99_ms': diagnostics.get('lateness_p99_ms', np.nan),
        'calls_per_s': srv['per_second'], 'success': srv['success_rate'],
        'round_trip_p50_ms': srv['round_trip_ms']['median'],
        'round_trip_p99_ms': srv['round_trip_ms']['p99'],
        'compute_p99_us': row['node_compute_ms']['p99'] * 1e3,
        'path_first_period_s': path.get('first_period_s', np.nan),
        'intake_node_vs_bare': path['intake']['node_vs_baseline'] if path else np.nan,
        'first_joint_state_s': row['startup_s']['first_joint_state'],
        'solve_ik_available_s': row['startup_s']['solve_ik_available'],
        'solve_ik_answered_s': row['startup_s']['solve_ik_answered'],
        'rss_started_mb': row['memory']['started']['rss_mb'],
        'rss_loaded_mb': row['memory']['loaded']['rss_mb'],
        'pss_loaded_mb': row['memory']['loaded']['pss_mb'],
        'processes': row['memory']['loaded']['processes'],
        'load_average': row['load']['before']['load_average'][0]}


def medians(runs: list) -> dict:
    """Return each figure's median over the runs (a cell's rounds) that have it."""
    keys = runs[0].keys()
    return {key: float(np.nanmedian([run[key] for run in runs]))
            if any(np.isfinite(run[key]) for run in runs) else None for key in keys}


def period_cost(tree: Path, duration: float, output: Path) -> dict:
    """Run stream_bench.py's 1 kHz acceleration-limited rows with ``tree``'s package."""
    subprocess.run(['python', str(HERE / 'stream_bench.py'), *STREAM_BENCH, '--duration',
                    str(duration), '--json', str(output)], check=True, stdout=subprocess.DEVNULL,
                   env=ros_bench.tree_environment(tree))
    return {f"{r['mode']} {r['target']}": r['time_us']
            for r in json.loads(output.read_text())['rows']}


def cells(plans) -> list:
    """Return (plan row, tree, solver_workers) of every run of a round, before first."""
    return [(plan, version, workers) for plan in plans
            for version in ('before', 'after')
            for workers in (plan[3] if version == 'after' else (None,))]


def name(plan, version: str, workers) -> str:
    """Return a cell's name in the table."""
    rate, scenario, calls, _ = plan
    suffix = '' if workers is None else f', {workers} workers'
    return f'{scenario} + {calls} calls, {rate:g} Hz | {version}{suffix}'


def print_tables(runs: dict, costs: dict, rounds: int):
    """Print the medians: the loop and the service per run, start-up and memory per tree."""
    print(f'\nmedians over {rounds} rounds\n')
    print('| run | tree | JointStates | bare loop | node / bare | skipped | lateness p50 / p99 '
          'ms | bare loop p50 / p99 ms | /diagnostics p50 / p99 ms | solve_ik calls/s | '
          'round trip p50 / p99 ms | compute p99 us | load |')
    print('| --- ' * 13 + '|')
    for key, by_round in runs.items():
        values = list(by_round.values())
        if not values:
            continue
        m = medians(values)
        run, tree = key.split(' | ')
        diagnostics = ('' if m['diagnostics_p50_ms'] is None else
                       f"{m['diagnostics_p50_ms']:.3f} / {m['diagnostics_p99_ms']:.3f}")
        print(f"| {run} | {tree} ({len(values)}) | {m['joint_states']:.1%} | "
              f"{m['bare_loop']:.1%} | {m['node_vs_bare']:.3f} | {m['skipped']:.0f} | "
              f"{m['lateness_p50_ms']:.3f} / {m['lateness_p99_ms']:.3f} | "
              f"{m['bare_p50_ms']:.3f} / {m['bare_p99_ms']:.3f} | {diagnostics} | "
              f"{m['calls_per_s']:.1f} | {m['round_trip_p50_ms']:.2f} / "
              f"{m['round_trip_p99_ms']:.1f} | {m['compute_p99_us']:.0f} | "
              f"{m['load_average']:.1f} |")
    print('\n| tree | runs | first JointState s | solve_ik available s | first answer s | '
          'RSS after start-up MB | RSS loaded MB | PSS loaded MB | processes |')
    print('| --- ' * 9 + '|')
    for tree in ('before', 'after', 'after, 2 workers'):
        values = [v for key, by_round in runs.items() for v in by_round.values()
                  if key.split(' | ')[1] == tree or (tree == 'after' and key.endswith(
                      'after, 1 workers'))]
        if values:
            m = medians(values)
            print(f"| {tree} | {len(values)} | {m['first_joint_state_s']:.2f} | "
                  f"{m['solve_ik_available_s']:.2f} | {m['solve_ik_answered_s']:.2f} | "
                  f"{m['rss_started_mb']:.0f} | {m['rss_loaded_mb']:.0f} | "
                  f"{m['pss_loaded_mb']:.0f} | {m['processes']:.0f} |")
    print('\nstream_bench.py, coupled, 1 kHz, acceleration limits on: us p50 / p99')
    for version, rows in costs.items():
        if rows:
            print(f'{version}: ' + '; '.join(
                f"{task} {np.median([r[task]['median'] for r in rows]):.0f} / "
                f"{np.median([r[task]['p99'] for r in rows]):.0f}" for task in rows[0]))


def ratios(runs: dict, plans) -> dict:
    """Return the targets' ratios, each the median over the rounds that have both runs."""
    def per_round(key, figure, other=None):
        """Return the median over rounds of ``figure`` of ``key``, or of its ratio to other's."""
        ours, theirs = runs[key], runs[other or key]
        values = [ours[r][figure] / (theirs[r][figure] if other else 1.0)
                  for r in ours if r in theirs]
        return float(np.median(values)) if values else None
    result = {}
    for plan in plans:
        before, after = name(plan, 'before', None), name(plan, 'after', plan[3][0])
        result[name(plan, 'after', plan[3][0]).split(' | ')[0]] = {
            'node_vs_bare_after': per_round(after, 'node_vs_bare'),
            'node_vs_bare_before': per_round(before, 'node_vs_bare'),
            'lateness_p99_beyond_bare_ms_after': per_round(after, 'p99_beyond_bare_ms'),
            'lateness_p99_beyond_bare_ms_before': per_round(before, 'p99_beyond_bare_ms'),
            'round_trip_p50_after_vs_before': per_round(after, 'round_trip_p50_ms', before),
            **({'calls_per_s_2_vs_1_workers': per_round(
                name(plan, 'after', 2), 'calls_per_s', name(plan, 'after', 1))}
               if 2 in plan[3] else {})}
    return result


def main(argv=None) -> dict:
    """Run the rounds; print the tables and the ratios; write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--before', type=Path, required=True, help='a built source tree')
    parser.add_argument('--after', type=Path, default=HERE.parent, help='(default: this one)')
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--duration', type=float, default=10.0, help='s of each window')
    parser.add_argument('--cost-duration', type=float, default=4.0,
                        help='s of each stream_bench.py run')
    parser.add_argument('--json', type=Path, default=Path('bench_output/ros_rounds.json'))
    parser.add_argument('--scenarios', nargs='+', type=Scenario, choices=list(Scenario),
                        default=list(Scenario), help="PLAN's rows of these scenarios only")
    parser.add_argument('--domain-id', type=int,
                        help='ROS_DOMAIN_ID (default: one no other process here has claimed)')
    args = parser.parse_args(argv)
    trees = {'before': args.before.resolve(), 'after': args.after.resolve()}
    domain = ros_bench.use_domain(args.domain_id)
    bench = ros_bench.parser().parse_args(['--duration', str(args.duration)])
    machine = problem.machine()
    print(f"ros_rounds: {machine['cpu']}, {machine['cores']} cores, {load()}; before "
          f"{trees['before']}, after {trees['after']}; {args.rounds} rounds, "
          f'{args.duration:g} s windows; ROS_DOMAIN_ID {domain}', flush=True)
    plans = [plan for plan in PLAN if plan[1] in args.scenarios]
    runs = {name(*cell): {} for cell in cells(plans)}    # round -> figures
    rows, costs = [], {version: [] for version in trees}
    with tempfile.TemporaryDirectory(prefix='ros_rounds_') as folder:
        for round_ in range(args.rounds):
            order = cells(plans) if round_ % 2 == 0 else [
                cell for plan in plans for cell in reversed(
                    [c for c in cells(plans) if c[0] == plan])]
            for plan, version, workers in order:
                rate, scenario, calls, _ = plan
                setup = Setup(trees[version], rate, METHOD, scenario, calls, workers)
                try:
                    row = ros_bench.run(setup, bench, Path(folder))
                except (RuntimeError, subprocess.TimeoutExpired) as error:
                    print(f'round {round_ + 1}: {name(plan, version, workers)} failed: {error}',
                          flush=True)
                    continue
                rows.append({**row, 'round': round_, 'version': version})
                f = runs[name(plan, version, workers)][round_] = figures(row)
                print(f'round {round_ + 1}: {name(plan, version, workers)}: node / bare '
                      f"{f['node_vs_bare']:.3f}, lateness p99 {f['lateness_p99_ms']:.3f} ms "
                      f"(bare {f['bare_p99_ms']:.3f}), {f['calls_per_s']:.1f} calls/s, "
                      f"round trip p50 {f['round_trip_p50_ms']:.2f} ms, load "
                      f"{f['load_average']:.1f}", flush=True)
                problem.write_json(args.json, {'machine': machine, 'rows': rows})
            for version in (('before', 'after') if round_ % 2 == 0 else ('after', 'before')):
                costs[version].append(period_cost(trees[version], args.cost_duration,
                                                  Path(folder) / f'cost_{version}.json'))
    print_tables(runs, costs, args.rounds)
    summary = ratios(runs, plans)
    print('\n' + json.dumps(summary, indent=1))
    payload = {'machine': machine, 'trees': {k: str(v) for k, v in trees.items()},
               'rounds': args.rounds, 'duration_s': args.duration, 'rows': rows,
               'medians': {key: medians(list(values.values()))
                           for key, values in runs.items() if values},
               'period_cost_us': costs, 'ratios': summary}
    problem.write_json(args.json, payload)
    print(f'wrote {args.json}')
    return payload


if __name__ == '__main__':
    main()
