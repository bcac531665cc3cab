# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS 2 adapter: ik_node over a ROS-free goal tracker and parameter rules."""
