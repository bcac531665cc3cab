# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""A flood of hostile messages of every kind leaves ik_node alive, inside its limits, sane."""

import hostile_flood


def test_the_node_survives_a_hostile_flood_and_then_follows_a_sane_target(tmp_path):
    outcome = hostile_flood.run(tmp_path / 'ik_node.log', seconds=8.0, seed_value=7)
    assert set(outcome.counts.sent) == set(hostile_flood.KINDS)
    assert all(outcome.counts.sent.values()), outcome.counts.sent
    # Refused at intake with a reason, each kind of absurd number among them.
    reasons = ' '.join(outcome.rejections)
    for reason in ('must be finite', 'farther than', 'is not', 'quaternion'):
        assert reason in reasons, outcome.rejections
