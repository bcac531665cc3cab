# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The single-point table of two versions of the solver and the peers, interleaved in one run.

For each round and each arm (the PA-10, then benchmarks/arms.py's), in turn: our solver from
the source tree ``--before`` and from this one (the order alternating between rounds), then
the peers on the same exported targets (benchmarks/peers_bench.py in .bench_venv). Each runs
in its own process with the same protocol as ``make bench``'s multi-arm table (the scenarios
of arms.SCENARIOS, ``method='coupled'``, arms.COUNT targets, 5 ms budget). Prints, per row,
success and times as the median over the rounds, and the ratios of each version's median and
p99 to each peer's (peers' figures, too, the medians over the rounds); writes JSON.

    scripts/with_env.sh python benchmarks/interleaved.py --before PATH [--rounds N] [--arms A,B]

``--before`` is a source tree of the package (a ``git worktree`` of another commit); its
``pa10_active_set_ik`` is imported instead of this tree's, with this tree's benchmark scripts.
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import arms  # noqa: E402, I100  (the benchmarks folder is not a package)
import run_all  # noqa: E402
import solve_bench  # noqa: E402
import targets as problem  # noqa: E402

HERE = Path(__file__).resolve().parent
OUTPUT = run_all.OUTPUT / 'interleaved'


def ours(tree: Path, name: str, count: int, path: Path) -> list:
    """Run solve_bench.py for one arm with ``tree``'s package; return its rows."""
    path_list = os.pathsep.join([str(tree), os.environ.get('PYTHONPATH', '')])
    environment = {**os.environ, 'PYTHONPATH': path_list}
    subprocess.run([sys.executable, str(HERE / 'solve_bench.py'), '--arm', name, '--count',
                    str(count), '--methods', 'coupled', '--no-unbudgeted', '--json', str(path)],
                   check=True, env=environment, stdout=subprocess.DEVNULL)
    return json.loads(path.read_text())['rows']


def peers(name: str, count: int, stem: str) -> list:
    """Export the arm's targets and run the peers on them; return their rows."""
    targets_path, path = OUTPUT / f'targets_{stem}.npz', OUTPUT / f'peers_{stem}.json'
    run_all.export_targets(targets_path, name, count)
    subprocess.run([str(run_all.BENCH_PYTHON), str(HERE / 'peers_bench.py'), '--targets',
                    str(targets_path), '--json', str(path)], check=True,
                   stdout=subprocess.DEVNULL)
    return json.loads(path.read_text())['rows']


def merged(runs: list) -> dict:
    """Return one row's figures as the medians over its rounds."""
    def median(key, sub=None):
        return float(np.median([r[key] if sub is None else r[key][sub] for r in runs]))
    return {'success_rate': median('success_rate'),
            'success_range': [min(r['success_rate'] for r in runs),
                              max(r['success_rate'] for r in runs)],
            'time_ms': {k: median('time_ms', k) for k in ('median', 'p90', 'p99')}}


def main(argv=None) -> dict:
    """Run the rounds, print the table, write bench_output/interleaved/summary.json."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--before', type=Path, required=True)
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--arms', default=','.join([solve_bench.PA10]
                                                   + [a.name for a in arms.ARMS]))
    parser.add_argument('--count', type=int, default=arms.COUNT)
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error('--rounds must be at least 1')
    OUTPUT.mkdir(parents=True, exist_ok=True)
    trees = {'before': args.before.resolve(), 'after': HERE.parent}
    machine = problem.machine()
    print(f"interleaved: {machine['cpu']}, {machine['cores']} cores; before {trees['before']}, "
          f"after {trees['after']}; {args.rounds} rounds, {args.count} targets per arm")
    runs: dict = {}
    for round_ in range(args.rounds):
        for name in args.arms.split(','):
            stem = name.replace(' ', '_')
            order = ('before', 'after') if round_ % 2 == 0 else ('after', 'before')
            rows = [{**row, 'solver': f'ours ({version})'} for version in order for row in ours(
                trees[version], name, args.count, OUTPUT / f'ours_{version}_{stem}.json')]
            rows += peers(name, args.count, stem)
            for row in rows:
                runs.setdefault((name, row['task'], row['scenario'], row['solver']),
                                []).append(row)
            print(f'round {round_ + 1}: {name} done', flush=True)
    table = []
    for (name, task, scenario, solver), rounds in runs.items():
        table.append({'arm': name, 'task': task, 'scenario': scenario, 'solver': solver,
                      **merged(rounds)})
    table.sort(key=lambda r: (r['arm'], r['task'], r['scenario']))
    for row in table:
        others = [r for r in table if (r['arm'], r['task'], r['scenario']) == (
            row['arm'], row['task'], row['scenario']) and not r['solver'].startswith('ours')]
        row['ratios'] = {peer['solver']: {k: row['time_ms'][k] / peer['time_ms'][k]
                                          for k in ('median', 'p99')} for peer in others}
    run_all.print_arms_table(table)
    payload = {'machine': machine, 'rounds': args.rounds, 'count': args.count,
               'trees': {k: str(v) for k, v in trees.items()}, 'rows': table}
    problem.write_json(OUTPUT / 'summary.json', payload)
    print(f"wrote {OUTPUT / 'summary.json'}")
    return payload


if __name__ == '__main__':
    main()
