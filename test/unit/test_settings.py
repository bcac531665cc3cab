# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""Solver settings: validated once, the paper's values one call away."""

from pa10_active_set_ik import ActiveSetIK, ArmModel, ConfigError, Method, SolverSettings
from pa10_active_set_ik.ros.config import SETTINGS_SPECS
import pytest


def test_the_papers_settings():
    paper = SolverSettings.paper()
    assert (paper.method, paper.q_gain, paper.learning_rate) == (Method.PAPER, 1.0, 0.5)
    assert paper.position_tolerance == pytest.approx(1e-6 ** 0.5)     # ||e||^2 < 1e-6
    assert SolverSettings.paper(max_iterations=5).max_iterations == 5


def test_the_default_method_is_the_nodes():
    node_default = next(spec.default for spec in SETTINGS_SPECS if spec.name == 'method')
    assert SolverSettings().method is Method.COUPLED == Method(node_default)
    assert ActiveSetIK(ArmModel.from_urdf()).settings.method is Method.COUPLED


def test_a_method_name_becomes_the_enum():
    assert SolverSettings(method='coupled').method is Method.COUPLED
    assert SolverSettings(method=Method.PAPER).method is Method.PAPER


@pytest.mark.parametrize('changes, message', [
    ({'method': 'newton'}, r"method must be one of \('paper', 'coupled'\)"),
    ({'q_gain': 0.0}, 'q_gain must be positive'),
    ({'q_gain': (1.0, float('nan'))}, 'q_gain must be positive and finite'),
    ({'learning_rate': 0.0}, r'learning_rate must be in \(0, 1\]'),
    ({'position_tolerance': -1e-3}, 'position_tolerance must be positive'),
    ({'orientation_tolerance': 0.0}, 'orientation_tolerance must be positive'),
    ({'max_iterations': 0}, 'max_iterations must be at least 1'),
    ({'time_budget': 0.0}, 'time_budget must be positive or None'),
    ({'max_step': -1.0}, 'max_step must be positive or None'),
    ({'orientation_weight': -0.1}, 'orientation_weight must be >= 0'),
])
def test_invalid_values_are_a_config_error_naming_the_field(changes, message):
    with pytest.raises(ConfigError, match=message):
        SolverSettings(**changes)
