# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ros_domain.isolate: concurrent processes on one machine get distinct domains."""

import os
import subprocess
import sys

CLAIM = ('import sys; from pa10_active_set_ik_demo.ros_domain import isolate; '
         'print(isolate(), flush=True); sys.stdin.read()')


def claimers(count: int, domain: str | None) -> list:
    """Start ``count`` processes that claim a domain and hold it until their stdin closes."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    env['PYTHONPATH'] = os.pathsep.join(sys.path)     # this test's modules, not installed ones
    if domain is not None:
        env['ROS_DOMAIN_ID'] = domain
    return [subprocess.Popen([sys.executable, '-c', CLAIM], env=env, text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE)
            for _ in range(count)]


def claimed(processes: list) -> list:
    """Return the domains the processes printed, then let them end."""
    domains = [process.stdout.readline().strip() for process in processes]
    for process in processes:
        process.communicate('')
    return domains


def test_processes_alive_at_once_claim_distinct_domains_on_loopback():
    processes = claimers(6, None)
    domains = claimed(processes)
    assert len(set(domains)) == 6 and all(1 <= int(d) <= 100 for d in domains), domains
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'     # conftest's own


def test_a_domain_the_user_set_is_kept_and_an_empty_one_is_not():
    assert claimed(claimers(2, '42')) == ['42', '42']
    assert '' not in claimed(claimers(1, ''))
