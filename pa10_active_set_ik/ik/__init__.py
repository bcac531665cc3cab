# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free math core: numpy and Pinocchio only; the public API is the package's."""
