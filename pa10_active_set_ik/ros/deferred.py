# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
A service answered when its request is solved, not when its callback returns.

:class:`DeferredResponses` takes over the service's ``send_response`` and sends a response
once a worker has filled it in (doc/design.md, "Solving in worker processes").
"""

import threading


class DeferredResponses:
    """The responses of one rclpy service that are answered later, from any thread."""

    def __init__(self, service):
        self._send = service.send_response
        service.send_response = self._sent_by_executor
        self._lock = threading.Lock()
        self._deferred: set[int] = set()      # responses whose answer is to come
        self._headers: dict[int, object] = {}    # ... and the header the executor gave
        self._answered: set[int] = set()      # ... answered before the executor sent them

    def defer(self, response) -> None:
        """Mark ``response`` (returned by the callback) as answered later by :meth:`answer`."""
        with self._lock:
            self._deferred.add(id(response))

    def answer(self, response) -> None:
        """Send ``response``, now filled in, to its client (any thread)."""
        with self._lock:
            key = id(response)
            header = self._headers.pop(key, None)
            if header is None:
                self._answered.add(key)
                return
            self._deferred.discard(key)
        self._send(response, header)

    def _sent_by_executor(self, response, header) -> None:
        with self._lock:
            key = id(response)
            if key in self._deferred and key not in self._answered:
                self._headers[key] = header
                return
            self._deferred.discard(key)
            self._answered.discard(key)
        self._send(response, header)
