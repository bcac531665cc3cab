# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Shared set-up of every test tier (test/unit, test/integration, test/lint, the demo's tests).

Every ROS process of this test run stays on loopback, in a domain of its own; each test is
marked with its tier, from its folder, so that ``-m`` selects a tier.
"""

import os
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

TIERS = ('unit', 'integration', 'lint')


def pytest_collection_modifyitems(items):
    for item in items:
        parts = Path(item.path).parts
        for tier in TIERS:
            if tier in parts:
                item.add_marker(tier)
