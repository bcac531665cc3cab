# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The paper's Section 5 demo for pa10_active_set_ik: its two tasks through ik_node."""
