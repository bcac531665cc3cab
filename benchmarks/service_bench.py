# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
solve_ik under concurrent clients, against a trivial service of the same type, in one run.

Two phases over loopback DDS in a domain of their own, each with ``--clients`` client
processes (``--role client``) calling back to back for ``--duration`` s on the shared random
targets (benchmarks/targets.py), position only, from the seed configuration:

1. a trivial server (``--role trivial``): an rclpy SolveIK service that answers at once, the
   baseline of what rclpy, DDS and these clients allow on this machine;
2. the installed ``ik_node`` with the packaged YAML (100 Hz), its control loop measured as in
   ros_bench.py: the JointStates of the window against a bare Python loop on the same schedule
   and SCHED_FIFO priority (ros_bench.py's ``baseline`` role).

The trivial server's queues are as deep as the node's (SERVICE_QOS in node.py, 1000), the
clients' ``--client-depth`` deep (default the same; at rclpy's default 10 a client can lose
responses whatever the server does). A call with no answer within LOST_AFTER s counts as lost;
``--executable`` runs another build of the node (e.g. an older one) in the second phase.

    scripts/with_env.sh python benchmarks/service_bench.py [--clients N] [--duration S]
        [--executable PATH] [--json PATH]
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
from pa10_active_set_ik.ros.node import SERVICE_QOS
from pa10_active_set_ik_demo.online import stop_process
from pa10_active_set_ik_interfaces.srv import SolveIK
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ros_bench  # noqa: E402, I100  (benchmarks/ is not a package)

LOST_AFTER = 10.0          # s without an answer
RATE = 100.0               # Hz, the packaged control_rate
WARMUP = 2.0               # s of calls before the window


def client(args) -> dict:
    """Call solve_ik back to back through the window; return each answered call's latency."""
    context, node = ros_bench.ros_node(f'service_bench_client_{os.getpid()}')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    done = threading.Event()

    def spin():       # Executor.shutdown under a spinning thread races in rclpy 7.1
        while not done.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    service = node.create_client(SolveIK, 'solve_ik', qos_profile=QoSProfile(
        depth=args.client_depth, reliability=ReliabilityPolicy.RELIABLE))
    ros_bench.wait_until(lambda: service.wait_for_service(timeout_sec=0.1), 'solve_ik')
    requests = ros_bench.solve_ik_requests()
    start = ros_bench.handshake()
    begin, end = start + WARMUP, start + WARMUP + args.duration
    latencies, lost, calls = [], 0, 0
    while time.monotonic() < end:
        answered = threading.Event()
        sent = time.monotonic()
        future = service.call_async(requests[calls % len(requests)])
        future.add_done_callback(lambda _: answered.set())
        calls += 1
        if not answered.wait(LOST_AFTER):
            service.remove_pending_request(future)
            lost += sent >= begin
        elif sent >= begin:
            latencies.append(time.monotonic() - sent)
    done.set()
    spinner.join()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return {'latencies': latencies, 'lost': lost}


def trivial(args) -> dict:
    """Serve SolveIK with an empty answer until stopped."""
    context, node = ros_bench.ros_node('service_bench_trivial')
    node.create_service(SolveIK, 'solve_ik', lambda request, response: response,
                        qos_profile=SERVICE_QOS)
    print('ready', flush=True)
    try:
        rclpy.spin(node, SingleThreadedExecutor(context=context))
    except (KeyboardInterrupt, ExternalShutdownException):    # stopped by SIGINT
        pass
    return {}


ROLES = {'client': client, 'trivial': trivial, 'baseline': ros_bench.baseline}


def start_role(role: str, args, output: Path, priority: int = 0) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, __file__, '--role', role, '--output', str(output), '--duration',
         str(args.duration), '--priority', str(priority), '--client-depth',
         str(args.client_depth)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def run_phase(server: str, args, folder: Path) -> dict:
    """Start the server, its clients (and for ik_node the bare loop); measure one window."""
    processes, observer, priority = [], None, 0
    outputs = [folder / f'{server}_client{k}.json' for k in range(args.clients)]
    bare = folder / f'{server}_baseline.json'
    try:
        if server == 'trivial':
            processes.append(start_role('trivial', args, folder / 'trivial.json'))
            ros_bench.wait_ready(processes[0], 'trivial')
        else:
            log = folder / 'node.log'
            with open(log, 'w') as output:
                processes.append(subprocess.Popen(
                    [str(args.executable), '--ros-args', '--params-file',
                     str(ros_bench.PARAMS_FILE)], stdout=output, stderr=subprocess.STDOUT))
            observer = ros_bench.Observer()
            ros_bench.wait_until(lambda: observer.taken['joint_states'], 'first JointState')
            priority = ros_bench.node_priority(log.read_text())
        workers = [start_role('client', args, path) for path in outputs]
        if observer:
            workers.append(start_role('baseline', args, bare, priority))
        for worker in workers:
            ros_bench.wait_ready(worker, 'client')
        loads = [ros_bench.load()]
        start = time.monotonic() + 0.1
        for worker in workers:
            worker.stdin.write(f'{start!r}\n')
            worker.stdin.flush()
        window = (time.time() + 0.1 + WARMUP, time.time() + 0.1 + WARMUP + args.duration)
        for worker in workers:
            worker.wait(WARMUP + args.duration + LOST_AFTER + ros_bench.STARTUP_TIMEOUT)
        loads.append(ros_bench.load())
    finally:
        for process in processes + workers:
            stop_process(process)
        if observer:
            observer.close()
    answers = [json.loads(path.read_text()) for path in outputs]
    latencies = np.concatenate([a['latencies'] for a in answers])
    row = {'server': server, 'clients': args.clients, 'duration': args.duration,
           'load': {'before': loads[0], 'after': loads[1]},
           'answered': int(len(latencies)), 'lost': int(sum(a['lost'] for a in answers)),
           'calls_per_s': len(latencies) / args.duration,
           'latency_ms': ros_bench.stats_ms(latencies)}
    if observer:
        published = [source for _, source, _, _ in observer.messages('joint_states')
                     if window[0] <= source < window[1]]
        cycles = [t for t in json.loads(bare.read_text())['cycles']
                  if window[0] <= t < window[1]]
        expected = RATE * args.duration
        row['joint_states_rate'] = len(published) / expected
        row['baseline_rate'] = len(cycles) / expected
        row['node_vs_baseline'] = row['joint_states_rate'] / row['baseline_rate']
    return row


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--clients', type=int, default=20)
    parser.add_argument('--duration', type=float, default=60.0, help='s of measurement')
    parser.add_argument('--executable', type=Path, default=ros_bench.EXECUTABLE)
    parser.add_argument('--client-depth', type=int, default=SERVICE_QOS.depth,
                        help="the clients' queue depth (rclpy's default: 10)")
    parser.add_argument('--json', type=Path, default=Path('bench_output/service_bench.json'))
    parser.add_argument('--domain-id', type=int,
                        help='ROS_DOMAIN_ID (default: one no other process here has claimed)')
    parser.add_argument('--role', choices=ROLES, help=argparse.SUPPRESS)
    parser.add_argument('--output', type=Path, help=argparse.SUPPRESS)
    parser.add_argument('--priority', type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:      # a child process: the orchestrator has set its ROS environment
        args.rate, args.warmup = RATE, WARMUP          # for ros_bench.baseline
        args.output.write_text(json.dumps(ROLES[args.role](args)))
        return {}
    ros_bench.use_domain(args.domain_id)
    with tempfile.TemporaryDirectory() as folder:
        rows = [run_phase(server, args, Path(folder)) for server in ('trivial', 'ik_node')]
    rows[1]['vs_trivial'] = rows[1]['calls_per_s'] / rows[0]['calls_per_s']
    print(f'{args.clients} clients, {args.duration:g} s, client queues depth '
          f'{args.client_depth}, server queues depth {SERVICE_QOS.depth}')
    print('| server | answered | lost | calls/s | p50 / p99 ms | JointStates | bare loop | '
          'node / bare loop | calls/s vs trivial |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for row in rows:
        latency = row['latency_ms'] or {}
        loop = (f"{row['joint_states_rate']:.1%} | {row['baseline_rate']:.1%} | "
                f"{row['node_vs_baseline']:.2f} | {row['vs_trivial']:.2f}"
                if 'joint_states_rate' in row else '| | |')
        print(f"| {row['server']} | {row['answered']} | {row['lost']} | "
              f"{row['calls_per_s']:.1f} | {latency.get('median', float('nan')):.2f} / "
              f"{latency.get('p99', float('nan')):.2f} | {loop} |")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=1))
    return {'rows': rows}


if __name__ == '__main__':
    main()
