"""Parameters through the real SetParameters service, the ~/reset service, start-up checks."""
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import Driver, overrides, protocol_params, segment

pytestmark = pytest.mark.ros


def set_params(ros, client_node, node_name, **values):
    """Set parameters over /<node>/set_parameters; the list of SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = client_node.create_client(SetParameters, f'/{node_name}/set_parameters')
    request = SetParameters.Request()
    request.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    return ros.call(client, request).results


@pytest.fixture
def mass_setup(ros, bag):
    from reckf_ros.nodes.mass_node import MassNode
    path, messages = bag('acceleration')
    node = ros.node(MassNode, parameter_overrides=overrides(protocol_params(path, 'mass_node')))
    return node, Driver(ros, node), messages


@pytest.fixture
def cg_setup(ros, bag):
    from reckf_ros.nodes.cg_node import CGNode
    path, messages = bag('acceleration')
    node = ros.node(CGNode, parameter_overrides=overrides(protocol_params(path, 'cg_node')))
    return node, Driver(ros, node), messages


def test_valid_change_reaches_estimator(ros, mass_setup):
    node, driver, messages = mass_setup
    driver.play(segment(messages, 0.0, 0.4))
    estimate = node.estimator.estimate
    [result] = set_params(ros, driver.client, 'mass_node', accel_noise_stddev=0.2)
    assert result.successful, result.reason
    assert node.get_parameter('accel_noise_stddev').value == 0.2
    assert node.estimator.params['accel_noise_stddev'] == 0.2
    assert node.estimator.filter.R[0, 0] == pytest.approx(0.04)
    assert node.estimator.estimate == estimate          # the estimate is kept
    # an integer for a double parameter is taken as the double it means
    [result] = set_params(ros, driver.client, 'mass_node', initial_mass=900)
    assert result.successful, result.reason
    assert node.get_parameter('initial_mass').value == 900.0
    assert node.estimator.params['initial_mass'] == 900.0
    assert node.estimator.estimate == estimate


MASS_REFUSED = [
    ('wheel_radius', -0.31), ('wheel_radius', 0.0), ('wheel_radius', math.nan),
    ('wheel_radius', math.inf), ('wheelbase', 0.0), ('wheelbase', -2.91),
    ('wheelbase', math.nan), ('initial_mass', 0.0), ('initial_mass', -800.0),
    ('initial_mass', math.nan), ('initial_mass', math.inf), ('gravity', -math.inf),
    ('robust_bound', -1.0), ('robust_bound', math.nan), ('algorithm', 'kalman'),
    ('algorithm', ''), ('wheel_joints', ['a', 'b', 'c']), ('wheel_joints', ['a', 'a', 'b', 'c']),
    ('wheel_radius', 'big'),
]


def test_nonsense_refused_with_reason_nothing_changed(ros, mass_setup):
    node, driver, messages = mass_setup
    driver.play(segment(messages, 0.0, 0.4))
    before_params = dict(node.estimator.params)
    before_values = node.parameter_values()
    estimate, stddev = node.estimator.estimate, node.estimator.stddev
    for name, value in MASS_REFUSED:
        [result] = set_params(ros, driver.client, 'mass_node', **{name: value})
        assert not result.successful, f'{name}={value!r} was accepted'
        assert result.reason, f'{name}={value!r} refused without a reason'
        assert node.estimator.params == before_params, name
        assert node.parameter_values() == before_values, name
        assert (node.estimator.estimate, node.estimator.stddev) == (estimate, stddev)
    assert node.estimator.algorithm == 'reckf'
    driver.play(segment(messages, 0.4, 0.6))           # still running
    assert node.estimator.estimate != estimate


def test_cg_refuses_a_outside_wheelbase(ros, cg_setup):
    node, driver, _messages = cg_setup
    for values in ({'initial_front_axle_distance': 3.5}, {'wheelbase': 1.0},
                   {'initial_front_axle_distance': -1.0}, {'min_slip': 0.5},
                   {'wheelbase': math.inf}):
        [result] = set_params(ros, driver.client, 'cg_node', **values)
        assert not result.successful and result.reason, values
    assert node.estimator.params['wheelbase'] == node.get_parameter('wheelbase').value
    [result] = set_params(ros, driver.client, 'cg_node', wheelbase=3.0)
    assert result.successful, result.reason
    assert node.estimator.params['wheelbase'] == 3.0
    assert node.estimator.rear_axle_distance == pytest.approx(3.0 - node.estimator.estimate)


def test_algorithm_switch_keeps_estimate(ros, mass_setup):
    node, driver, messages = mass_setup
    driver.play(segment(messages, 0.0, 0.5))
    # the filter's own variance is kept (the published one differs by RECKF's
    # variance factor, which the CKF does not apply)
    estimate, variance = node.estimator.estimate, node.estimator.filter.P_floats[0][0]
    assert estimate != 800.0
    for algorithm, filter_name in (('ckf', 'CKF'), ('reckf', 'RECKF')):
        [result] = set_params(ros, driver.client, 'mass_node', algorithm=algorithm)
        assert result.successful, result.reason
        assert node.estimator.algorithm == algorithm
        # h is linear: LinearKF with the CKF's posterior (r None) or the RECKF's
        assert (node.estimator.filter.r is None) == (filter_name == 'CKF')
        assert node.estimator.estimate == estimate
        assert node.estimator.filter.P_floats[0][0] == pytest.approx(variance, rel=1e-12)
        updates = node.estimator.updates
        driver.play(segment(messages, 0.5, 0.6) if algorithm == 'ckf'
                    else segment(messages, 0.6, 0.7))
        assert node.estimator.updates > updates
        estimate, variance = node.estimator.estimate, node.estimator.filter.P_floats[0][0]
    _status, values = driver.diagnostic_status()
    assert values['algorithm'] == 'reckf'


@pytest.mark.parametrize('which', ['mass', 'cg'])
def test_reset_service(ros, mass_setup, cg_setup, which):
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    node, driver, messages = mass_setup if which == 'mass' else cg_setup
    if which == 'cg':
        driver.send('mass', Float64(data=1270.0))
        driver.play(segment(messages, 0.0, 1.5))
        initial = node.estimator.params['initial_front_axle_distance']
        initial_sd = node.estimator.params['initial_front_axle_distance_stddev']
    else:
        driver.play(segment(messages, 0.0, 0.5))
        initial = 800.0
        initial_sd = node.estimator.params['initial_mass_stddev']
    assert node.estimator.updates > 0 and node.estimator.estimate != initial
    client = driver.client.create_client(Trigger, f'/{node.get_name()}/reset')
    response = ros.call(client, Trigger.Request())
    assert response.success and response.message
    assert node.estimator.estimate == initial
    assert node.estimator.stddev == pytest.approx(initial_sd)
    assert node.estimator.updates == 0


def test_bad_start_value_fails_node_construction(ros):
    from reckf_ros.nodes.mass_node import MassNode
    from reckf_ros.nodes.node_common import StartupError
    from rclpy.parameter import Parameter
    for bad in (Parameter('wheel_radius', value=-0.3), Parameter('algorithm', value='kalman'),
                Parameter('initial_mass', value=math.nan)):
        with pytest.raises(StartupError, match=bad.name):
            ros.node(MassNode, parameter_overrides=[bad])


def test_integer_start_value_taken_as_double(ros):
    from reckf_ros.nodes.mass_node import MassNode
    from rclpy.parameter import Parameter
    node = ros.node(MassNode, parameter_overrides=[
        Parameter('initial_mass', Parameter.Type.INTEGER, 800)])
    assert node.estimator.estimate == 800.0
    assert node.get_parameter('initial_mass').type_ == Parameter.Type.DOUBLE


def test_every_table_parameter_declared_with_description(ros):
    from reckf_ros import parameters
    from reckf_ros.nodes.cg_node import CGNode
    from reckf_ros.nodes.mass_node import MassNode
    for node_class, table in ((MassNode, parameters.MASS), (CGNode, parameters.CG)):
        node = ros.node(node_class)
        for name in parameters.names_for(table):
            assert node.has_parameter(name), name
            d = node.describe_parameter(name)
            assert parameters.PARAMS[name].description in d.description
            spec = parameters.PARAMS[name]
            if spec.kind is float and spec.high is not None and math.isfinite(spec.high):
                assert d.floating_point_range[0].to_value == spec.high
        assert node.estimator.params == parameters.defaults(table)


def test_executable_exits_1_on_bad_params_file(tmp_path):
    """``mass_node --ros-args --params-file bad.yaml``: exit 1 with the reason, quickly."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('mass_node:\n  ros__parameters:\n    wheel_radius: -0.31\n')
    cmd = [sys.executable, '-m', 'reckf_ros.nodes.mass_node', '--ros-args', '--params-file', str(bad)]
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, cwd=Path(__file__).resolve().parents[1])
    try:
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    assert proc.returncode == 1, out
    assert 'wheel_radius' in out and 'range' in out, out


@pytest.mark.parametrize('node', ['mass_node', 'cg_node'])
def test_config_file_matches_parameter_table(node):
    """config/<node>.yaml is generated from the table and loads into the node's defaults."""
    from reckf_ros import parameters
    from reckf_ros.nodes.node_common import config_yaml
    path = Path(__file__).resolve().parents[1] / 'config' / f'{node}.yaml'
    assert path.read_text(encoding='utf-8') == config_yaml(node), \
        'regenerate with reckf_ros.nodes.node_common.write_configs'
    values = parameters.load_params_file(path, node)
    assert sorted(values) == sorted(parameters.names_for(node))
    assert parameters.resolve(node, values) == parameters.defaults(node)


def _run_node(module, *args, timeout=30):
    cmd = [sys.executable, '-m', f'reckf_ros.nodes.{module}', *args]
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout,
                          cwd=Path(__file__).resolve().parents[1])
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.parametrize('args, words', [
    (('-p', 'initial_mass=800'), ("'-p initial_mass=800'", 'NAME:=VALUE')),
    (('--params-file', '/no/such/params.yaml'), ('not found', '/no/such/params.yaml')),
])
def test_malformed_ros_arguments_one_line_no_traceback(args, words):
    rc, out, err = _run_node('mass_node', '--ros-args', *args)
    assert rc == 2
    text = (out + err).strip()
    assert len(text.splitlines()) == 1 and 'Traceback' not in text, text
    for word in words:
        assert word in text, text


@pytest.mark.parametrize('module, topics', [
    ('mass_node', ('wheel_torque', 'wheel_speed', 'imu', 'velocity', 'mass')),
    ('cg_node', ('mass', 'cg/front_axle_distance', 'imu')),
])
def test_help_prints_topics_and_parameters_and_exits(module, topics):
    rc, out, err = _run_node(module, '--help', timeout=15)
    assert rc == 0, err
    from reckf_ros import parameters
    for word in topics + tuple(parameters.names_for(module)):
        assert word in out, word


def test_zero_drag_and_rolling_resistance_accepted_by_the_node(ros):
    from reckf_ros.nodes.mass_node import MassNode
    from rclpy.parameter import Parameter
    node = ros.node(MassNode, parameter_overrides=[
        Parameter('drag_coefficient', value=0.0), Parameter('rolling_resistance', value=0.0),
        Parameter('frontal_area', value=0.0)])
    assert node.estimator.params['drag_coefficient'] == 0.0
    assert node.estimator.params['rolling_resistance'] == 0.0
