# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Shared set-up of every test tier (test/unit, test/integration, test/lint, the demo's tests).

Every ROS process of this test run stays on loopback, in a domain of its own; each test is
marked with its tier, from its folder, so that ``-m`` selects a tier.
"""

from pathlib import Path

from pa10_active_set_ik_demo.ros_domain import isolate

isolate()

TIERS = ('unit', 'integration', 'lint')


def pytest_collection_modifyitems(items):
    for item in items:
        parts = Path(item.path).parts
        for tier in TIERS:
            if tier in parts:
                item.add_marker(tier)
