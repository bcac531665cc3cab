# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""What the tests of the serialized-message readers and writers draw for a ROS string."""

from hypothesis import strategies as st


def ros_strings(max_size: int):
    """Return a strategy of any UTF-8 string without a NUL, as ROS strings are."""
    return st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
                   max_size=max_size)
