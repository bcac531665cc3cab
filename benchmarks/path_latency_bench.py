# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Path goals: goal-accepted-to-first-motion latency and the solver's lead over playback.

For paths of 100, 10,000 and 100,000 control periods at 100 Hz and 1 kHz, both methods: the
paper's slow circle (10 s a turn, from the slow setting's start configuration on it), repeated
for as many periods as asked, handed to the node's ROS-free GoalTracker while a control-loop
thread runs its cycles on the node's PeriodSchedule (as ik_node does, with its GIL switch
interval, without DDS and at normal scheduling priority). Each acceptance comes to an arm at
rest (braked from the previous goal) at a random phase of a control period, so a latency of
one period or less is the first period after it.

* after (the incremental plan): latency = the start of the period that played sample 0 minus
  the acceptance (the return of ``GoalTracker.follow_path``, where ik_node stamps it; the
  call's own time is shown beside: the node spends it before the stamp, as does resampling),
  median and maximum of ``--repeats`` acceptances (negative: a period began during the call
  and played sample 0 before the acceptance), and the largest time from the acceptance to
  when that period was due by the schedule (at most one period: it was the first period
  after the acceptance, however late the loop started it); then one run of the whole path (up to
  ``--cap`` s): the lead = samples solved beyond the one played (fewest over the samples
  played after the first) and the periods playback had to hold because it caught up with the
  solver; the baseline is the same latency for a target_point goal (the first period that
  steps towards it), the control loop's own scheduling delay on this machine;
* before (the node solved the whole path first, then played it): its latency was the time the
  same solver took for the whole path, which is the incremental solver's time to its last
  sample here (the same step_period calls in the same order). A solve still running after
  ``--cap`` seconds is stopped and its whole-path time extrapolated from its rate (marked ~).

    scripts/with_env.sh python benchmarks/path_latency_bench.py [--cap S] [--repeats N]
        [--json PATH]
"""

import argparse
import json
import os
from pathlib import Path
import sys
import threading
import time

import numpy as np
from pa10_active_set_ik.ros.files import load_config
from pa10_active_set_ik.ros.main import SWITCH_INTERVAL
from pa10_active_set_ik.ros.schedule import PeriodSchedule
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, IDLE, Mode
from pa10_active_set_ik_demo.paper_tasks import CIRCLE_CENTRE, CIRCLE_HEIGHT, CIRCLE_RADIUS, \
    Run, SLOW, start_configuration

LENGTHS = (100, 10_000, 100_000)
RATES = (100.0, 1000.0)
METHODS = ('coupled', 'paper')
TURN = 10.0                 # s per turn of the circle


def circle(count: int, period: float) -> np.ndarray:
    """Return the paper's circle at TURN s a turn, ``count`` targets ``period`` apart."""
    angle = 2.0 * np.pi * period * np.arange(count) / TURN
    return np.column_stack([CIRCLE_CENTRE[0] + CIRCLE_RADIUS * np.cos(angle),
                            CIRCLE_CENTRE[1] + CIRCLE_RADIUS * np.sin(angle),
                            np.full(count, CIRCLE_HEIGHT)])


def measure(method: str, rate: float, count: int, start: np.ndarray, cap: float,
            repeats: int) -> dict:
    config = load_config(overrides={'method': method, 'control_rate': rate,
                                    'initial_positions': start.tolist(), 'thread_priority': 0})
    tracker = GoalTracker(config)
    stopping = threading.Event()
    first_motion = []

    def control_loop():
        schedule = PeriodSchedule(config.period, time.monotonic)
        while not stopping.wait(max(schedule.delay(), 0.0)):
            schedule.begin()
            began = time.monotonic()
            report = tracker.cycle()
            if not first_motion and (report.compute_time > 0 or report.mode == Mode.POINT):
                # When it began, and when it was due (the loop may start a period late).
                first_motion.append((began, schedule.start + schedule.current * config.period))

    def accept(point: bool = False):
        """Follow the path (or its first point) from here; return when, the goal, the call's s."""
        first_motion.clear()
        while np.any(tracker.velocity):        # at rest, as a goal sent to a waiting arm
            time.sleep(config.period)
        time.sleep((5 + rng.uniform()) * config.period)     # at a random phase of a period
        called = time.monotonic()
        goal = None
        if point:
            tracker.follow(Goal(Mode.POINT, targets[0]))
        else:
            goal = tracker.follow_path(targets, None)
        accepted = time.monotonic()     # ik_node stamps the acceptance once the goal is followed
        return accepted, goal, accepted - called

    def first_motion_after(accepted: float) -> float:
        deadline = time.monotonic() + 2.0
        while not first_motion and time.monotonic() < deadline:
            time.sleep(config.period)
        return (first_motion[0][0] - accepted, first_motion[0][1] - accepted) if first_motion \
            else (np.inf, np.inf)

    rng = np.random.default_rng(20261215)
    loop = threading.Thread(target=control_loop)
    loop.start()
    targets = circle(count, config.period)
    latencies, due, baseline, calls = [], [], [], []
    for _ in range(repeats):
        accepted, goal, call = accept()
        began, scheduled = first_motion_after(accepted)
        latencies.append(began)
        due.append(scheduled)
        calls.append(call)
        tracker.follow(IDLE)
        goal.plan.join()
        accepted, _, _ = accept(point=True)
        baseline.append(first_motion_after(accepted)[0])
        tracker.follow(IDLE)
    _, goal, _ = accept()    # the whole path (up to ``cap`` s), for the lead and the solve time
    plan = goal.plan
    plan.join(cap)
    solved = plan.solved
    solve_time = np.nanmax(plan.solved_at) - plan.started_at
    tracker.follow(IDLE)
    plan.join()
    stopping.set()
    loop.join()
    return {'method': method, 'rate': rate, 'periods': count,
            'latency_ms_median': 1e3 * float(np.median(latencies)),
            'latency_ms_max': 1e3 * float(np.max(latencies)),
            'latency_periods_max': float(np.max(latencies)) * rate,
            'due_periods_max': float(np.max(due)) * rate,
            'follow_path_ms_median': 1e3 * float(np.median(calls)),
            'follow_path_ms_max': 1e3 * float(np.max(calls)),
            'point_latency_ms_median': 1e3 * float(np.median(baseline)),
            'point_latency_ms_max': 1e3 * float(np.max(baseline)),
            'before_latency_s': solve_time * count / solved, 'before_estimated': solved < count,
            'min_lead': plan.min_lead, 'catch_ups': plan.catch_ups,
            'solve_us_per_sample': 1e6 * solve_time / solved,
            'solver_speed_over_playback': config.period * solved / solve_time}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cap', type=float, default=15.0, help='s per solve at most')
    parser.add_argument('--repeats', type=int, default=7, help='acceptances per case')
    parser.add_argument('--json', type=Path, default=Path('bench_output/path_latency.json'))
    args = parser.parse_args(argv)
    sys.setswitchinterval(SWITCH_INTERVAL)      # as ik_node runs
    start = start_configuration(load_config().model, Run('circle', SLOW, True))
    rows = [measure(method, rate, count, start, args.cap, args.repeats)
            for method in METHODS for rate in RATES for count in LENGTHS]
    print('| method | rate | periods | before: latency (whole solve) | after: latency p50 / max '
          '| max in periods | max due, in periods | follow_path call p50 / max '
          '| baseline: point goal p50 / max | fewest samples ahead | periods caught up '
          '| solver / real time |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for r in rows:
        before = f'{"~" if r["before_estimated"] else ""}{r["before_latency_s"]:.3g} s'
        print(f'| {r["method"]} | {r["rate"]:g} Hz | {r["periods"]} | {before} | '
              f'{r["latency_ms_median"]:.2f} / {r["latency_ms_max"]:.2f} ms | '
              f'{r["latency_periods_max"]:.2f} | {r["due_periods_max"]:.2f} | '
              f'{r["follow_path_ms_median"]:.2f} / '
              f'{r["follow_path_ms_max"]:.2f} ms | {r["point_latency_ms_median"]:.2f} / '
              f'{r["point_latency_ms_max"]:.2f} ms | {r["min_lead"]} | {r["catch_ups"]} | '
              f'{r["solver_speed_over_playback"]:.1f} |')
    print(f'load average {os.getloadavg()}')
    args.json.parent.mkdir(exist_ok=True)
    args.json.write_text(json.dumps({'rows': rows, 'load_average': os.getloadavg()}, indent=1))


if __name__ == '__main__':
    main()
