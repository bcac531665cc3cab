# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Every source file carries the license header (ament_copyright has no PyPI wheel)."""

from lint_paths import python_sources, ROOT

HEADER = ['# Copyright 2026 The pa10_active_set_ik authors',
          '# SPDX-License-Identifier: Apache-2.0']


def test_every_python_source_has_the_license_header():
    missing = []
    for source in python_sources():
        lines = source.read_text().splitlines()
        if lines[:1] and lines[0].startswith('#!'):
            lines = lines[1:]
        if lines[:2] != HEADER:
            missing.append(str(source.relative_to(ROOT)))
    assert python_sources() and not missing, f'no license header: {missing}'
