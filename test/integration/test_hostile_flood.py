# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""A flood of hostile messages of every kind leaves ik_node alive, inside its limits, sane."""

import hostile_flood
import node_harness
import pytest


def test_the_node_survives_a_hostile_flood_and_then_follows_a_sane_target(tmp_path):
    outcome = hostile_flood.run(tmp_path / 'ik_node.log', seconds=8.0, seed_value=7)
    assert set(outcome.counts.sent) == set(hostile_flood.KINDS)
    assert all(outcome.counts.sent.values()), outcome.counts.sent
    # Refused at intake with a reason, each kind of absurd number among them.
    reasons = ' '.join(outcome.rejections)
    for reason in ('must be finite', 'farther than', 'is not', 'quaternion'):
        assert reason in reasons, outcome.rejections


def test_streaming_from_joints_at_their_limits_can_end_at_a_local_minimum_that_solve_ik_escapes(
        tmp_path):
    """Where a flood once left the arm: joints 1, 3 and 5 at their limits, 0.156 m away."""
    q = [3.0892327759, 0.0850598087, 3.0368728984, 1.7312428454, -4.4505895925, 1.6658902952,
         0.0050265482]
    process = node_harness.IKNodeProcess(tmp_path / 'ik_node.log', '-p',
                                         f'initial_positions:={q}')
    try:
        client = node_harness.ik_client(process)
        try:
            model = node_harness.packaged_model()
            with pytest.raises(AssertionError, match='not there within'):
                node_harness.stream_until_reached(
                    client, model, hostile_flood.SANE_TARGET,
                    node_harness.packaged_parameters()['position_tolerance'], timeout=5.0)
            assert not hostile_flood.why_not_trapped(client, model)
        finally:
            client.close()
        assert process.interrupt() == 0
    finally:
        process.stop()
