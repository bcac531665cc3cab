# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
ik_node's process: signals, rclpy, the node and its executor thread.

How it stops on SIGINT or SIGTERM: doc/design.md, "Stopping on a signal".
"""

import os
import signal
import sys
import threading
import warnings

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
import rclpy.logging
from rclpy.signals import SignalHandlerOptions

from .config import NODE_NAME
from .files import parameters_file_error, parameters_files_missing
from .node import IKNode, SHUTDOWN_WAIT
from .throttle import Throttle
from ..exceptions import ConfigError

SWITCH_INTERVAL = 2e-4      # s a thread waits for the GIL before it asks for it (Python: 5 ms)
CLIENT_GONE_INTERVAL = 10.0     # s between two notes that a client left before its answer
WAKE_PERIOD = 0.1           # s between two looks of the main thread at a stop request


class StopRequest:
    """SIGINT and SIGTERM set it: a plain flag, which a signal handler may set at any moment."""

    def __init__(self):
        self.requested = False

    def __call__(self) -> bool:
        return self.requested

    def handle(self, signum, frame):
        self.requested = True


def main(args=None):
    """Run ik_node until SIGINT or SIGTERM (exit 0); invalid parameters or a failed loop exit 1."""
    args = sys.argv if args is None else args
    logger = rclpy.logging.get_logger(NODE_NAME)
    error = parameters_file_error(args)
    if error:      # rcl would fail inside rclpy.init with a traceback and less precision
        logger.fatal(f'invalid parameters: {error}')
        return 1
    stop = StopRequest()
    # Installed explicitly, so also where SIGINT was inherited as ignored (`ik_node &` in a
    # script, ros2 launch's children), where Python leaves it ignored.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop.handle)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as error:      # rcl's: other bad --ros-args
        logger.fatal(f'cannot start: {error}')
        return 1
    # A thread waiting for the GIL gets it within SWITCH_INTERVAL: the control loop starts on
    # time while a solve_ik call computes, and the main thread while a message is converted.
    sys.setswitchinterval(SWITCH_INTERVAL)
    warnings.showwarning = _client_gone(logger, warnings.showwarning)
    try:
        node = IKNode()
    except ConfigError:
        # Shut down within SHUTDOWN_WAIT, and without Python's finalisation: nothing of this
        # process is left to finalise, and a refused start was once seen to hang there.
        watchdog = threading.Timer(SHUTDOWN_WAIT, _leave, (1,))
        watchdog.daemon = True
        watchdog.start()
        rclpy.try_shutdown()
        _leave(1)
    for missing in parameters_files_missing(args, node.get_fully_qualified_name()):
        node.get_logger().warning(missing)
    return _run(node, stop)


def _run(node: IKNode, stop: StopRequest) -> int:
    """Run ``node`` and its executor thread until ``stop`` or a failure; return the exit code."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=_spin, args=(executor, stop, node), name='executor',
                               daemon=True)
    node.start()
    spinner.start()
    while not stop.requested and spinner.is_alive() and not node.failed:
        spinner.join(WAKE_PERIOD)      # a signal's handler runs meanwhile
    for signum in (signal.SIGINT, signal.SIGTERM):
        # Stopping already; Python's finalisation would restore the default action (death).
        signal.signal(signum, signal.SIG_IGN)
    stopped = node.stop()
    executor.shutdown(SHUTDOWN_WAIT)
    spinner.join(SHUTDOWN_WAIT)
    code = 1 if node.failed else 0
    if not stopped or spinner.is_alive():
        # A thread still in rclpy's or Pinocchio's C++ code (converting a large message) would
        # abort the interpreter's finalisation when it is stopped there: leave without it.
        _leave(code)
    node.destroy_node()
    rclpy.try_shutdown()
    return code


def _leave(code: int) -> None:
    """End the process with ``code`` at once, its output flushed, without finalisation."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _client_gone(logger, show):
    """
    Return ``show`` that says in one line when a client left before its answer.

    rclpy warns (RuntimeWarning, with its C++ sources) when it cannot send a service or action
    response: the client has gone. That is not the node's fault, and not worth a warning each.
    """
    throttle = Throttle(CLIENT_GONE_INTERVAL)

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if category is RuntimeWarning and 'failed to send response' in str(message):
            if throttle():
                logger.info('a client left before its answer')
        else:
            show(message, category, filename, lineno, file, line)
    return showwarning


def _spin(executor: SingleThreadedExecutor, stop: StopRequest, node: IKNode):
    """Run the executor; what it raises once the node is stopping is not a failure."""
    try:
        executor.spin()
    except ExternalShutdownException:
        pass           # another thread failed and shut ROS down
    except Exception as error:
        if not stop.requested:
            node.fail('the executor thread ended on an exception', error)
    else:
        if not stop.requested and not node.failed:
            node.fail('the executor thread ended', RuntimeError('executor.spin() returned'))
