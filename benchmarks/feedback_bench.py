# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The arm in the loop: what feedback costs a control period, and how fresh the state it uses is.

* ``period``: a control period with ``feedback`` off and on (the packaged config), each
  following a 0.15 m circle streamed at the control rate, the one with feedback measuring an
  arm simulated here that lags one period; rounds of off and on interleaved, at 1 kHz and
  100 Hz. With feedback a period takes the arm's state in as the node's loop does (its
  serialized JointState read and measured) before ``GoalTracker.cycle``; that intake is also
  timed apart.
* ``age``: the installed ik_node with ``feedback: true`` and mock_arm publishing joint_states at
  the control rate; for each measured state (``ik_status.measured_stamp``), its
  ``measured_age`` in the first period that used it: the time from its arrival in the node's
  process (the middleware's receive stamp) to that period's start, over ``--seconds``.

    scripts/with_env.sh python benchmarks/feedback_bench.py [--rounds N] [--seconds S]
"""

import argparse
import math
import os
import subprocess
import sys
import time

import numpy as np
from pa10_active_set_ik.ros.files import executable_path, load_config, packaged_parameters_file
from pa10_active_set_ik.ros.joint_state_bytes import JointStateReader
from pa10_active_set_ik.ros.tracker import Goal, GoalTracker, Mode
from pa10_active_set_ik_demo.ros_domain import isolate
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

RATES = (1000.0, 100.0)
CENTRE = np.array([0.45, 0.15, 0.75])


def circle(k: int, rate: float) -> np.ndarray:
    angle = 2 * math.pi * k / (3.0 * rate)          # once around in 3 s
    return CENTRE + 0.15 * np.array([math.cos(angle), math.sin(angle), 0.0])


def cycles(rate: float, feedback: bool, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the seconds of each period and of each intake in it (empty without feedback)."""
    config = load_config(overrides={'control_rate': rate, 'feedback': feedback})
    tracker = GoalTracker(config)
    names, clock = list(config.model.joint_names), time.perf_counter
    arm, now = config.initial_positions.copy(), 0.0
    cycle_times, intake_times, reader = [], [], JointStateReader()
    for k in range(periods):
        tracker.follow(Goal(Mode.POINT, circle(k, rate)))
        state = JointState(name=names, position=arm.tolist())
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(round(now * 1e9), 10**9)
        raw = serialize_message(state)          # the robot's work, not the period's
        now += config.period
        start = clock()
        if feedback:
            tracker.measure(*reader.read(raw), now)
            intake_times.append(clock() - start)
            report = tracker.cycle(now)
        else:
            report = tracker.cycle()
        cycle_times.append(clock() - start)
        arm = report.q          # the arm reaches each command a period later
    return np.array(cycle_times), np.array(intake_times)


def period_cost(rounds: int, seconds: float) -> None:
    print('| rate | off: period p50 / p99 (us) | on | p50 ratio on / off (rounds) | p99 ratio | '
          'intake p50 (us) |')
    print('| --- | --- | --- | --- | --- | --- |')
    for rate in RATES:
        periods = int(seconds * rate)
        results = {False: [], True: []}
        intake = []
        for _ in range(rounds):
            for feedback in (False, True):
                times, measured = cycles(rate, feedback, periods)
                results[feedback].append(times)
                intake += measured.tolist()
        ratios = {q: [np.percentile(on, q) / np.percentile(off, q)
                      for off, on in zip(results[False], results[True])] for q in (50, 99)}
        off, on = (np.concatenate(results[feedback]) for feedback in (False, True))
        print(f'| {rate:g} Hz | {_us(off)} | {_us(on)} | {_ratios(ratios[50])} | '
              f'{_ratios(ratios[99])} | {np.median(intake) * 1e6:.1f} |')


def _us(times: np.ndarray) -> str:
    return f'{np.percentile(times, 50) * 1e6:.1f} / {np.percentile(times, 99) * 1e6:.1f}'


def _ratios(ratios: list) -> str:
    return f'{np.median(ratios):.3f} ({", ".join(f"{r:.2f}" for r in ratios)})'


def measured_age(rate: float, seconds: float) -> None:
    """Print ik_status.measured_age of the installed ik_node on mock_arm at ``rate``."""
    import rclpy
    from rclpy.node import Node
    from pa10_active_set_ik_interfaces.msg import IKStatus
    isolate()
    mock = subprocess.Popen([str(executable_path().parent / 'mock_arm'), '--ros-args',
                             '-p', f'rate:={rate}'], stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT)
    node = subprocess.Popen([str(executable_path()), '--ros-args', '--params-file',
                             str(packaged_parameters_file()), '-p', 'feedback:=true',
                             '-p', f'control_rate:={rate}'], stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT)
    rclpy.init()
    listener = Node('age_bench')
    ages = {}      # measured stamp -> its age at the first period that used it
    listener.create_subscription(
        IKStatus, 'ik_status',
        lambda s: ages.setdefault((s.measured_stamp.sec, s.measured_stamp.nanosec),
                                  s.measured_age)
        if s.feedback == IKStatus.FEEDBACK_TRACKING else None, 1000)
    try:
        end = None
        while end is None or time.monotonic() < end:
            rclpy.spin_once(listener, timeout_sec=0.05)
            if end is None and ages:
                end = time.monotonic() + seconds
    finally:
        for process in (node, mock):
            process.send_signal(2)
            process.wait(10)
        listener.destroy_node()
        rclpy.try_shutdown()
    age = np.array(list(ages.values())) / (1.0 / rate)
    print(f'| {rate:g} Hz | {len(age)} | {np.percentile(age, 50):.2f} | '
          f'{np.percentile(age, 99):.2f} | {age.max():.2f} | {np.mean(age <= 1.0) * 100:.1f} % |')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=5)
    parser.add_argument('--seconds', type=float, default=5.0)
    args = parser.parse_args()
    print(f'load average {os.getloadavg()[0]:.2f}\n')
    period_cost(args.rounds, args.seconds)
    print('\n| control rate | measured states used | arrival to use p50 / period | p99 | max | '
          'within one period |')
    print('| --- | --- | --- | --- | --- | --- |')
    for rate in RATES:
        measured_age(rate, args.seconds)
    return 0


if __name__ == '__main__':
    sys.exit(main())
