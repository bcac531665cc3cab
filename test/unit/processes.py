# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Processes as Linux's /proc shows them: for the tests of the solver workers (both tiers)."""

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
