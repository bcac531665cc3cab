# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
SCHED_FIFO for ik_node's threads: the control loop's and those sharing its interpreter lock.

The loop runs at ``thread_priority``, the others one below it (doc/design.md, "Priorities and
the interpreter lock").
"""

import os


def helper_priority(loop_priority: int) -> int:
    """Return the priority of the threads that take the loop's interpreter lock (0: normal)."""
    return max(loop_priority - 1, 0)


def run_at(priority: int) -> str:
    """
    Run the calling thread under SCHED_FIFO at ``priority``; 0 leaves it as it is.

    Returns
    -------
    str
        Why the scheduler refused (no CAP_SYS_NICE or rtprio limit, or not Linux), else ''.

    """
    if not priority:
        return ''
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as error:
        return str(error) or type(error).__name__
    return ''
