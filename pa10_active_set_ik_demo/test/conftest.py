# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The installed ``paper_demo`` for test_demo.py, started as soon as the session's tests are known.

The online demo mostly waits: its paths play in real time, one sample per control period, for
over a minute. Started when collection ends, it runs while the other tiers' tests do, and
test_demo.py finds it finished (or waits for it) instead of starting it after them. The online
demo claims a ROS domain of its own (``paper_demo`` calls ``ros_domain.isolate``), so that
its nodes never meet the integration tests' nodes in one graph. A demo gets SIGINT when the
session's process ends, however it ends; its folder stays where a test failed.
"""

import ctypes
import os
from pathlib import Path
import shutil
import signal
import subprocess
import tempfile
import time

from ament_index_python.packages import get_package_prefix
import pytest

DEMO_PACKAGE = 'pa10_active_set_ik_demo'
DEMO = Path(get_package_prefix(DEMO_PACKAGE)) / 'lib' / DEMO_PACKAGE / 'paper_demo'
DEMO_TIMEOUT = 600     # s from the start; a stuck run fails the fixture instead of hanging
STOP_TIMEOUT = 10.0    # s for a demo interrupted at the session's end to stop its ik_node
PR_SET_PDEATHSIG = 1     # prctl(2)
_PRCTL = ctypes.CDLL(None).prctl     # looked up here: the child only calls it
_STARTED = pytest.StashKey[dict]()
_START_ERROR = pytest.StashKey[OSError]()


class DemoRun:
    """One ``paper_demo`` process (online or ``--offline``), its output directory and log."""

    def __init__(self, base: Path, name: str):
        self.directory = base / name
        self.log = base / f'{name}.log'      # a file, not a pipe: nothing reads it meanwhile
        env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
        with open(self.log, 'w') as log:
            self.process = subprocess.Popen(
                [str(DEMO), '--output', str(self.directory)]
                + (['--offline'] if name == 'offline' else []),
                stdout=log, stderr=subprocess.STDOUT, env=env,
                preexec_fn=_interrupt_when_orphaned)
        self.deadline = time.monotonic() + DEMO_TIMEOUT

    def finished(self) -> str:
        """Wait until the demo exits; return its output; fail if it fails or is stuck."""
        try:
            self.process.wait(max(0.0, self.deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.stop()
            raise AssertionError(f'paper_demo still running after {DEMO_TIMEOUT} s:\n'
                                 f'{self.log.read_text()[-3000:]}') from None
        output = self.log.read_text()
        assert self.process.returncode == 0, output[-3000:]
        return output

    def stop(self):
        """Interrupt the demo as Ctrl-C does (it stops its ik_node); kill it if it stays."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def _interrupt_when_orphaned():
    """
    In the demo's process before it runs: SIGINT when pytest's process ends (Linux).

    SIGINT is restored first, for a session started where it is ignored (``pytest &`` in a
    script): the demo stops its ik_node on it, as on Ctrl-C.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    _PRCTL(PR_SET_PDEATHSIG, signal.SIGINT)


def started(config) -> dict:
    """
    Start the online and the offline demo side by side, once per session; return them.

    What fails to start is raised here, and again by each later call (the fixture's), so that
    only the demo's tests fail, not the session.
    """
    if _STARTED not in config.stash:
        runs = config.stash[_STARTED] = {}
        base = Path(tempfile.mkdtemp(prefix='paper_demo_'))
        try:
            for name in ('online', 'offline'):
                runs[name] = DemoRun(base, name)
        except OSError as error:
            config.stash[_START_ERROR] = error
            if not runs:
                shutil.rmtree(base)
    if _START_ERROR in config.stash:
        raise config.stash[_START_ERROR]
    return config.stash[_STARTED]


def pytest_collection_finish(session):
    if not session.config.option.collectonly and any(
            item.get_closest_marker('demo') for item in session.items):
        try:
            started(session.config)
        except OSError:
            pass        # the demo's tests fail with it (demo_runs)


def pytest_sessionfinish(session):
    runs = session.config.stash.get(_STARTED, {})
    for run in runs.values():
        run.stop()
    if not session.testsfailed:     # a failure's message points at the demo's logs
        for base in {run.directory.parent for run in runs.values()}:
            shutil.rmtree(base)


@pytest.fixture(scope='module')
def demo_runs(request):
    """Return the output directory and the printed output of each demo, once both passed."""
    runs = started(request.config)
    return {name: (run.directory, run.finished()) for name, run in runs.items()}
