# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The math core and the public API type-check (mypy.ini names the files and the rules)."""

from pathlib import Path

from mypy import api
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.linter
def test_mypy(monkeypatch):
    monkeypatch.chdir(ROOT)
    report, errors, status = api.run(['--config-file', str(ROOT / 'mypy.ini'),
                                      '--no-incremental', '--cache-dir', '/dev/null'])
    assert status == 0, report + errors
