# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The errors of this package: one root, one subclass per kind of bad input.

``IKError`` derives from ``ValueError``, so code that caught ``ValueError`` keeps working;
catch a subclass to tell a bad model from a bad configuration or a bad request.
"""


class IKError(ValueError):
    """Root of every error this package raises for bad input."""


class ModelError(IKError):
    """The URDF cannot be loaded, or its frames do not make a serial chain of 1-DoF joints."""


class ConfigError(IKError):
    """An invalid setting, parameter or joint limit; the message names it."""


class RequestError(IKError):
    """An invalid request: wrong shape, non-finite numbers, not a rotation, a bad seed."""
