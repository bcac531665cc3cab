# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Active-set inverse kinematics for the PA-10 under joint position and velocity limits."""
