# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The project's own Python sources: what the linters check (not .venv, build or install)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINT_PATHS = [str(ROOT / name) for name in (
    'pa10_active_set_ik', 'pa10_active_set_ik_demo', 'test', 'benchmarks', 'launch', 'setup.py',
    'conftest.py') if (ROOT / name).exists()]


def python_sources() -> list:
    """Every .py file under the linted paths."""
    return sorted(source for path in map(Path, LINT_PATHS)
                  for source in ([path] if path.is_file() else path.rglob('*.py')))
