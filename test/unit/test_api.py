# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""The package's public API: what __all__ promises, one error root, typed status."""

from pathlib import Path
import subprocess
import sys

import numpy as np
import pa10_active_set_ik as api
from pa10_active_set_ik import (ActiveSetIK, ArmModel, ConfigError, IKError, Method,
                                ModelError, RequestError, SolverSettings, Status)
import pytest

MODEL = ArmModel.from_urdf()
ROOT = Path(__file__).resolve().parents[2]


def test_every_exported_name_exists_and_the_core_imports_without_ros():
    assert sorted(api.__all__) == sorted(set(api.__all__))
    for name in api.__all__:
        assert getattr(api, name) is not None
    code = ('import sys, pa10_active_set_ik; print(sorted(m for m in sys.modules '
            "if m.split('.')[0] in ('rclpy', 'matplotlib', 'yaml') or '.ros' in m))")
    imported = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                              check=True, cwd=ROOT).stdout.strip()
    assert imported == '[]'


def test_one_error_root_tells_model_configuration_and_request_apart():
    for error in (ModelError, ConfigError, RequestError):
        assert issubclass(error, IKError) and issubclass(error, ValueError)
    with pytest.raises(ModelError):
        ArmModel.from_urdf('/nonexistent.urdf')
    with pytest.raises(ModelError):
        ArmModel.from_urdf(tip_frame='no_such_frame')
    with pytest.raises(ConfigError):
        SolverSettings(learning_rate=2.0)
    with pytest.raises(ConfigError):
        SolverSettings(method='newton')
    with pytest.raises(ConfigError):
        MODEL.with_limits(velocity_limits=np.zeros(MODEL.n))
    ik = ActiveSetIK(MODEL)
    for bad in ([np.nan, 0, 0], [0, 0]):
        with pytest.raises(RequestError):
            ik.solve(bad, np.zeros(MODEL.n))
    with pytest.raises(RequestError):
        ik.solve([0.3, 0.2, 0.6], np.zeros(MODEL.n - 1))
    with pytest.raises(RequestError):
        ik.step_period(np.zeros(MODEL.n), [0.3, 0.2, 0.6], dt=0.0)


def test_status_and_method_are_enums_that_read_as_their_names():
    settings = SolverSettings(method='coupled')
    assert settings.method is Method.COUPLED
    result = ActiveSetIK(MODEL, settings).solve([0.3, 0.2, 0.6], [0, 0.5, 0, 1.2, 0, 0.5, 0])
    assert result.status is Status.CONVERGED and f'{result.status}' == 'converged'
    assert {str(status) for status in Status} == {
        'converged', 'max_iterations', 'time_budget', 'interrupted', 'stalled', 'velocity_limited'}


def test_every_per_period_record_has_the_period_s_fields_in_their_order():
    from dataclasses import fields

    from pa10_active_set_ik.ik.results import Period, PERIOD_FIELDS
    assert [f.name for f in fields(api.TrackResult)] == list(PERIOD_FIELDS)
    assert [f.name for f in fields(api.PeriodResult)] == [*PERIOD_FIELDS, 'status']
    assert issubclass(api.PeriodResult, Period)
    track = ActiveSetIK(MODEL).track([[0.3, 0.2, 0.6]] * 3, 0.01, [0, 0.5, 0, 1.2, 0, 0.5, 0])
    assert track.q.shape == (3, MODEL.n) and track.converged.shape == (3,)
