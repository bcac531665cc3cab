# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""A ROS domain of the process's own on this machine: the demo, the tests and the benchmarks."""

import fcntl
import os
from pathlib import Path
import tempfile

DOMAINS = range(1, 101)     # domain ids whose DDS ports fit on Linux (0 is left to users)
_claimed: list = []         # the lock files of the claimed domain, open while the process lives


def isolate() -> str:
    """
    Keep discovery on loopback and in a domain no other process here has claimed; return it.

    A ROS_DOMAIN_ID already set, by the user or by the process that claimed it for its
    children, is kept. A claim is a lock on a file in the temporary directory, released by
    the kernel when the process ends, however it ends.
    """
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if not os.environ.get('ROS_DOMAIN_ID'):         # unset, or set empty
        os.environ['ROS_DOMAIN_ID'] = str(_claim())
    return os.environ['ROS_DOMAIN_ID']


def _claim() -> int:
    first = os.getpid() % len(DOMAINS)
    for k in range(len(DOMAINS)):
        domain = DOMAINS[(first + k) % len(DOMAINS)]
        try:
            lock = open(Path(tempfile.gettempdir()) / f'pa10_active_set_ik.domain{domain}.lock',
                        'a')
        except OSError:             # another user's claim
            continue
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        _claimed.append(lock)
        return domain
    raise RuntimeError(f'every ROS domain {DOMAINS.start}-{DOMAINS.stop - 1} is in use here')
