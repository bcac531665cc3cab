# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Processes as Linux's /proc shows them: for the tests of the solver workers (both tiers)."""

import os
from pathlib import Path


def stat(pid: int) -> list[str] | None:
    """Return the fields of /proc/<pid>/stat after the command (state, parent, ...)."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):     # gone, also between open and read
        return None


def alive(pid: int) -> bool:
    """Return whether process ``pid`` runs (a zombie does not)."""
    fields = stat(pid)
    return fields is not None and fields[0] != 'Z'


def cpu_time(pid: int) -> float:
    """Return the CPU time (user and system, in s) process ``pid`` has used; 0 if it is gone."""
    fields = stat(pid)
    ticks = int(fields[11]) + int(fields[12]) if fields is not None else 0
    return ticks / os.sysconf('SC_CLK_TCK')


def children(pid: int) -> list[int]:
    """Return the solver workers of process ``pid``: the live children of its fork server."""
    parents = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit() and alive(int(entry.name)):
            try:
                command = (entry / 'cmdline').read_bytes()
                parents[int(entry.name)] = (int(stat(int(entry.name))[1]), command)
            except (FileNotFoundError, ProcessLookupError, TypeError):
                continue
    servers = {child for child, (parent, command) in parents.items()
               if parent == pid and b'forkserver' in command}
    return [child for child, (parent, _) in parents.items() if parent in servers]
