# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The control loop's own subscriptions: left to it by a spinning executor, taken in order."""

import time

from node_harness import Client, wait_until
from pa10_active_set_ik.ros.polled import PolledSubscription
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState


def test_messages_wait_for_take_while_the_executor_spins_and_come_oldest_first():
    client = Client('polled_test')      # its executor spins the node in a thread
    try:
        polled = PolledSubscription(client.node, JointState, 'polled_states', QoSProfile(depth=10),
                                    raw=True)
        publisher = client.publisher(JointState, 'polled_states')
        client.wait_for_subscriber(publisher)
        before = time.time_ns()
        for k in range(3):
            publisher.publish(JointState(name=['a'], position=[float(k)]))
        time.sleep(0.3)                 # the executor had every chance to run them
        taken = polled.take()
        after = time.time_ns()
        assert [list(deserialize_message(raw, JointState).position) for raw, _ in taken] == [
            [0.0], [1.0], [2.0]]
        arrivals = [arrival for _, arrival in taken]
        assert before <= arrivals[0] <= arrivals[1] <= arrivals[2] <= after
        assert polled.take() == []
        publisher.publish(JointState())
        wait_until(lambda: taken.extend(polled.take()) or len(taken) == 4, 5.0, 'a fourth')
    finally:
        client.close()
