# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
Subscriptions and a service the control loop reads itself, instead of the executor.

A message or request waits in the middleware's queue until the loop takes it: the first period
that starts after its arrival uses it, however long the executor is busy elsewhere, and the
executor wakes for none of them (doc/design.md, "The control loop takes its own inputs").
"""

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile


class _NeverRun(CallbackGroup):
    """A callback group whose entities no executor waits for or runs."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def _never_called(*message) -> None:
    """Stand in for the callback rclpy requires: no executor runs the entity."""


class PolledSubscription:
    """A subscription whose messages one thread takes when it wants them (:meth:`take`)."""

    def __init__(self, node: Node, msg_type, topic: str, qos: QoSProfile, raw: bool = False):
        self._subscription = node.create_subscription(
            msg_type, topic, _never_called, qos, callback_group=_NeverRun(), raw=raw)

    def take(self) -> list:
        """
        Return the messages waiting, oldest first, each with its arrival time.

        Each item is (message, arrival): the message (its serialized bytes if ``raw``) and the
        middleware's receive stamp in ns on the system clock, 0 where it gives none.
        """
        subscription, taken = self._subscription, []
        handle = subscription.handle
        with handle:
            while True:
                item = handle.take_message(subscription.msg_type, subscription.raw)
                if item is None:
                    return taken
                msg, info = item
                taken.append((msg, info.get('received_timestamp', 0)))


class PolledService:
    """A service whose requests one thread takes (:meth:`take`); any thread answers them."""

    def __init__(self, node: Node, srv_type, name: str, qos: QoSProfile):
        self._service = node.create_service(srv_type, name, _never_called, qos_profile=qos,
                                            callback_group=_NeverRun())

    def take(self) -> tuple | None:
        """Return the oldest request waiting as (request, header), or None if there is none."""
        service = self._service
        with service.handle:
            request, header = service.handle.service_take_request(service.srv_type.Request)
        return None if header is None else (request, header)

    def answer(self, response, header) -> None:
        """Send ``response`` to the client of the request that came with ``header``."""
        self._service.send_response(response, header)


def in_arrival_order(*takes: list) -> list:
    """
    Return the messages of several :meth:`PolledSubscription.take` calls, oldest arrival first.

    Each item is (arrival, index of its take, message); those of equal arrival keep the order
    of the takes.
    """
    merged = [(arrival, index, msg) for index, taken in enumerate(takes)
              for msg, arrival in taken]
    merged.sort(key=lambda item: item[0])       # stable
    return merged
