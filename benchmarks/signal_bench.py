# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
How long the installed ik_node takes to exit after SIGINT or SIGTERM, at each kind of moment.

Per moment and signal, ``--runs`` times: start ik_node (packaged YAML), bring it to the moment,
send the signal and time it to the process's exit (``Popen.wait``), with its exit code and
whether its output has a traceback. Moments: idle; streaming targets at 200 Hz; 0.3 s after
publishing a 50,000-pose path (being received or resampled); a 20,000-pose path being solved
(``method:=paper``); a path being played; a solve_ik call computing (unreachable target,
``max_iterations:=1000000``, 30 s timeout); SIGINT inherited as ignored, idle; and a second
signal 50 ms after the first, while solve_ik computes.

    scripts/with_env.sh python benchmarks/signal_bench.py [--runs N] [--executable PATH]
"""

import argparse
import json
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time

from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path as PathMsg
import numpy as np
from pa10_active_set_ik_interfaces.msg import IKStatus
from pa10_active_set_ik_interfaces.srv import SolveIK
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ros_bench  # noqa: E402, I100  (benchmarks/ is not a package)

SIGNALS = {'SIGINT': (signal.SIGINT,), 'SIGTERM': (signal.SIGTERM,)}


def path(count: int) -> PathMsg:
    msg = PathMsg()
    for s in np.linspace(0.0, 1.0, count):
        pose = PoseStamped()
        pose.pose.position = Point(x=0.3 + 0.2 * s, y=0.2 - 0.3 * s, z=0.6 - 0.1 * s)
        msg.poses.append(pose)
    return msg


class Probe:
    """A client node: topics and the service of one ik_node, spun in a thread."""

    def __init__(self):
        self.context, self.node = ros_bench.ros_node('signal_bench_probe')
        self.status, self.trajectories, self.states = [], [], []
        self.node.create_subscription(IKStatus, 'ik_status', self.status.append, 100)
        self.node.create_subscription(JointTrajectory, 'joint_trajectory',
                                      self.trajectories.append, 10)
        self.node.create_subscription(JointState, 'joint_states', self.states.append, 100)
        self.points = self.node.create_publisher(Point, 'target_point', 10)
        self.paths = self.node.create_publisher(PathMsg, 'target_path', 1)
        self.service = self.node.create_client(SolveIK, 'solve_ik')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._spin)
        self.thread.start()

    def _spin(self):
        while not self.done.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.done.set()
        self.thread.join()
        self.node.destroy_node()
        self.context.try_shutdown()


def prepare(moment: str, probe: Probe, stop: threading.Event):
    """Bring the node to ``moment``."""
    ros_bench.wait_until(lambda: probe.states and probe.paths.get_subscription_count()
                         and probe.points.get_subscription_count(), 'ik_node')
    if moment == 'streaming':
        def stream():
            while not stop.is_set():
                probe.points.publish(Point(x=0.4, y=0.2 * np.sin(time.time()), z=0.6))
                time.sleep(0.005)
        threading.Thread(target=stream, daemon=True).start()
        time.sleep(0.5)
    elif moment == 'path received':
        probe.paths.publish(path(50_000))
        time.sleep(0.3)
    elif moment == 'path solved':
        probe.paths.publish(path(20_000))
        ros_bench.wait_until(lambda: probe.status and probe.status[-1].mode == 3, 'path mode')
        time.sleep(0.5)
    elif moment == 'path played':
        probe.paths.publish(path(500))
        ros_bench.wait_until(lambda: probe.trajectories, 'joint_trajectory')
        time.sleep(0.3)
    elif moment in ('solve_ik', 'second signal'):
        request = SolveIK.Request()
        request.target.pose.position = Point(x=3.0, y=3.0, z=3.0)
        request.timeout.sec = 30
        ros_bench.wait_until(lambda: probe.service.wait_for_service(timeout_sec=0.1),
                             'solve_ik')
        probe.service.call_async(request)
        time.sleep(1.0)


MOMENTS = {'idle': [], 'streaming': [], 'path received': [], 'path solved': ['method:=paper'],
           'path played': [], 'solve_ik': ['max_iterations:=1000000'],
           'SIGINT ignored at start': [], 'second signal': ['max_iterations:=1000000']}


def run_once(moment: str, signals, args, folder: Path) -> dict:
    log = folder / 'node.log'
    overrides = [a for p in MOMENTS[moment] for a in ('-p', p)]
    ignore = moment == 'SIGINT ignored at start'
    with open(log, 'w') as output:
        process = subprocess.Popen(
            [str(args.executable), '--ros-args', '--params-file', str(ros_bench.PARAMS_FILE),
             *overrides], stdout=output, stderr=subprocess.STDOUT,
            preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore
            else None)
    probe, stop = Probe(), threading.Event()
    try:
        prepare(moment, probe, stop)
        begin = time.monotonic()
        for k, signum in enumerate(signals):
            if k:
                time.sleep(0.05)
            process.send_signal(signum)
        try:
            code = process.wait(30.0)
        except subprocess.TimeoutExpired:
            process.kill()
            code = process.wait()
        seconds = time.monotonic() - begin
    finally:
        stop.set()
        probe.close()
        if process.poll() is None:
            process.kill()
            process.wait()
    text = log.read_text()
    return {'seconds': seconds, 'code': code, 'traceback': 'Traceback' in text}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--executable', type=Path, default=ros_bench.EXECUTABLE)
    parser.add_argument('--json', type=Path, default=Path('bench_output/signal_bench.json'))
    parser.add_argument('--domain-id', type=int,
                        help='ROS_DOMAIN_ID (default: one no other process here has claimed)')
    args = parser.parse_args(argv)
    ros_bench.use_domain(args.domain_id)
    rows = []
    print('| moment | signal | exit s, median / max | exit codes | tracebacks |')
    print('| --- | --- | --- | --- | --- |')
    with tempfile.TemporaryDirectory() as folder:
        for moment in MOMENTS:
            names = ({'SIGINT': SIGNALS['SIGINT']} if moment == 'SIGINT ignored at start'
                     else {'SIGINT, SIGTERM': (signal.SIGINT, signal.SIGTERM)}
                     if moment == 'second signal' else SIGNALS)
            for name, signals in names.items():
                runs = [run_once(moment, signals, args, Path(folder)) for _ in range(args.runs)]
                times = [r['seconds'] for r in runs]
                codes = sorted({r['code'] for r in runs})
                tracebacks = sum(r['traceback'] for r in runs)
                rows.append({'moment': moment, 'signal': name, 'runs': runs})
                print(f'| {moment} | {name} | {np.median(times):.2f} / {max(times):.2f} | '
                      f'{codes} | {tracebacks} |', flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(rows, indent=1))
    return {'rows': rows}


if __name__ == '__main__':
    main()
