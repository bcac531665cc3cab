# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""ik_node in the ROS graph: remapped namespace and node name, relative names, Ctrl-C."""

from node_harness import ik_client, IKNodeProcess, packaged_model, pose, wait_until
from pa10_active_set_ik_interfaces.srv import SolveIK
import pytest

TOPICS = {'joint_states': 'publisher', 'ik_status': 'publisher', 'joint_trajectory': 'publisher',
          'target_point': 'subscription', 'target_pose': 'subscription',
          'target_path': 'subscription'}


@pytest.fixture(scope='module')
def arm1(tmp_path_factory):
    process = IKNodeProcess(tmp_path_factory.mktemp('arm1') / 'ik_node.log', '-r', '__ns:=/arm1')
    client = ik_client(process, namespace='/arm1')
    yield client
    client.close()
    process.stop()


def test_every_topic_lives_in_the_namespace(arm1):
    for topic, kind in TOPICS.items():
        lookup = getattr(arm1.node, f'get_{kind}s_info_by_topic')
        wait_until(lambda: ('/arm1', 'pa10_ik') in {
            (info.node_namespace, info.node_name) for info in lookup(f'/arm1/{topic}')},
            what=f'pa10_ik on /arm1/{topic}')
        assert not lookup(f'/{topic}'), topic


def test_services_live_in_the_namespace(arm1):
    def services():
        return dict(arm1.node.get_service_names_and_types_by_node('pa10_ik', '/arm1'))

    wait_until(lambda: '/arm1/solve_ik' in services(), what='/arm1/solve_ik')
    services = services()
    assert services['/arm1/solve_ik'] == ['pa10_active_set_ik_interfaces/srv/SolveIK']
    assert '/arm1/pa10_ik/set_parameters' in services
    # A target near the initial state, with the default time budget (timeout zero).
    request = SolveIK.Request(target=pose(packaged_model().position([0.2, 0.4, 0, 1, 0, 0.5, 0])))
    assert arm1.call(SolveIK, '/arm1/solve_ik', request).success


def test_ctrl_c_exits_cleanly_with_code_0(tmp_path):
    process = IKNodeProcess(tmp_path / 'ik_node.log', '-r', '__node:=left_arm_ik')
    client = ik_client(process)
    try:
        wait_until(lambda: ('left_arm_ik', '/') in client.node.get_node_names_and_namespaces(),
                   what='node left_arm_ik')
        assert process.interrupt() == 0, process.output()
        assert 'Traceback' not in process.output() and 'exception' not in process.output()
    finally:
        client.close()
        process.stop()
