# Copyright 2026 omni_relay_controller maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Tests of the config a bag records (omni_relay_controller/bags/run_config.py, ``record``).

Issue 15, item 7: ``record --config FILE`` stored FILE whatever the controller ran with.
The ROS tests run a real controller node in this process (the private ``context``) with
chosen parameters and ``record`` as a subprocess; the expected values are the ones the
test gave the node and wrote in the files (gains.v = 1.2 against config/default.yaml's
1.05), and the node's own ``get_parameter`` in this process, not the recorder's path.
"""

import array
import json
from pathlib import Path
import time

from bag_helpers import copy_bag, RecorderProcess, run_cli
import pytest
import yaml

from omni_msgs_config.params import Config, flatten, load_config
from omni_msgs_config.ros import dds_teardown
from omni_relay_controller.bags.errors import UsageError
from omni_relay_controller.bags.provenance import CUSTOM_PREFIX
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.run_config import (describe_source, differences,
                                                   node_config, recorded_config)

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'
DEFAULT = 'config/default.yaml'
#: What config/default.yaml says for the fields the tests change (read in the file).
FILE_V = 1.05


def test_default_file_has_the_values_the_tests_assume():
    assert load_config(DEFAULT).gains.v == FILE_V


# --- the plain part -------------------------------------------------------------------

#: Parameters as rclpy gives them: a double array as array.array, other node settings too.
NODE_VALUES = {'gains.v': 1.2, 'gains.sigma': array.array('d', [30.0, 30.0, 5.0]),
               'wheels.count': 3, 'law.name': 'relay', 'trigger': 'odometry',
               'config_file': '', 'use_sim_time': True}


def test_differences_name_the_fields_that_differ():
    file_config = load_config(DEFAULT)
    cfg = node_config(NODE_VALUES, file_config)
    assert cfg.gains.v == 1.2 and cfg.gains.sigma == (30.0, 30.0, 5.0)
    assert cfg.simulation == file_config.simulation  # not the controller's: the file's
    names = ['gains.v', 'gains.sigma', 'wheels.count', 'law.name']
    assert differences(file_config, cfg, names) == [
        'gains.v = 1.05 in the file, 1.2 on the node']
    assert differences(cfg, cfg, names) == []


def test_a_mismatch_is_one_usage_line_naming_the_fields():
    with pytest.raises(UsageError) as caught:
        recorded_config('/controller', {**NODE_VALUES, 'gains.mu_rotation': 2.5},
                        config_path=DEFAULT, file_config=load_config(DEFAULT))
    text = str(caught.value)
    assert '\n' not in text and caught.value.exit_code == 2
    assert 'gains.v = 1.05 in the file, 1.2 on the node' in text
    assert 'gains.mu_rotation = 2.0 in the file, 2.5 on the node' in text
    assert text.startswith(f'--config {DEFAULT} does not match the parameters of /controller')


def test_recorded_config_without_a_controller_or_with_another_node():
    file_config = load_config(DEFAULT)
    entries, lines = recorded_config('/controller', None, config_path=DEFAULT,
                                     file_config=file_config)
    assert entries == {'config_source': 'file (unchecked: no controller answered)'}
    assert len(lines) == 1 and lines[0].startswith('warning: --config')
    # A node of that name without our parameters: unchecked too, saying why.
    entries, _ = recorded_config('/controller', {'use_sim_time': False},
                                 config_path=DEFAULT, file_config=file_config)
    assert entries['config_source'].startswith('file (unchecked: /controller has none')
    # Neither: nothing stored (analyze_bag falls back to the default, with its warning).
    entries, lines = recorded_config('/controller', None)
    assert entries == {} and 'records no config' in lines[0]


def test_recorded_config_of_the_node_alone_is_its_parameters():
    entries, _ = recorded_config('/robot1/controller', NODE_VALUES)
    stored = Config.from_mapping(yaml.safe_load(entries['config_yaml']))
    assert stored.gains.v == 1.2 and stored.name == 'parameters of /robot1/controller'
    assert stored.plant == Config().plant  # not held by the controller: the defaults
    assert entries['config_node'] == '/robot1/controller'
    assert entries['config_source'] == ('node /robot1/controller (its parameters; no '
                                        '--config given)')
    assert entries['config_sections_from_node'] == 'wheels, gains, law'
    assert entries['config_node_config_file'] == ''


def test_describe_source():
    assert describe_source({}) == (None, None)
    line, warning = describe_source({'config_yaml': 'x: 1', 'config_source':
                                     'file (unchecked: no controller answered)'})
    assert 'unchecked' in line and 'no controller answered when it was recorded' in warning
    line, warning = describe_source({'config_yaml': 'x: 1'})  # a bag from before
    assert 'source is not recorded' in line and warning is None
    entries, _ = recorded_config('/controller', NODE_VALUES)
    run = {**entries}
    line, warning = describe_source(run)
    assert line == 'stored in the bag: ' + entries['config_source'] and warning is None
    # --config given to the tool: compared with the node's parameters the bag holds.
    line, warning = describe_source(run, DEFAULT, config=load_config(DEFAULT))
    assert line == f'--config {DEFAULT} (given on the command line)'
    assert warning == (f'--config {DEFAULT} differs from the parameters of /controller the '
                       'bag records: gains.v = 1.05 given, 1.2 recorded')
    same = node_config(NODE_VALUES, Config())
    line, warning = describe_source(run, 'same.yaml', config=same)
    assert 'matches the parameters of /controller' in line and warning is None


# --- record against a live controller -------------------------------------------------

def _controller(context, **config_values):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64

    from omni_relay_controller.controller_node import ControllerNode
    # Sim time nobody advances and the odometry trigger: the node idles at zero torque.
    values = {'use_sim_time': True, 'trigger': 'odometry', **config_values}
    node = ControllerNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in values.items()])
    return node, _probe(context, SingleThreadedExecutor, Float64, node)


def _probe(context, executor_cls, msg_class, *nodes):
    import rclpy
    probe = rclpy.create_node('run_config_probe', context=context)
    pub = probe.create_publisher(msg_class, '/bagtest/value', 10)
    executor = executor_cls(context=context)
    for node in (*nodes, probe):
        executor.add_node(node)
    return executor, probe, pub


def _record(executor, pub, out, *extra, timeout=120.0):
    """Run ``record /bagtest/value`` while spinning the nodes; publish once it records.

    Stops by itself after 3 messages (or exits early with an error); bounded by
    ``timeout`` seconds of wall time, a generous bound only.
    """
    from std_msgs.msg import Float64
    rec = RecorderProcess('/bagtest/value', '-o', out, '--max-messages', 3,
                          '--discovery-timeout', 30, *extra)
    end, k = time.monotonic() + timeout, 0
    while rec.proc.poll() is None:
        assert time.monotonic() < end, 'recorder did not finish:\n' + rec.log
        executor.spin_once(timeout_sec=0.02)
        if any('recording to' in line for line in rec.lines):
            pub.publish(Float64(data=float(k)))
            k += 1
    rec.wait(10)
    return rec


def _close(node, executor, probe):
    executor.shutdown(timeout_sec=1.0)
    probe.destroy_node()
    dds_teardown.destroy_node(node)


def test_record_refuses_a_config_that_the_controller_does_not_run(context, tmp_path):
    node, (executor, probe, pub) = _controller(context, **{'gains.v': 1.2})
    try:
        out = tmp_path / 'bag'
        rec = _record(executor, pub, out, '--config', DEFAULT, '--controller-wait', 30)
    finally:
        _close(node, executor, probe)
    assert rec.proc.returncode == 2, rec.log
    errors = [line for line in rec.lines if line.startswith('record: error:')]
    assert len(errors) == 1, rec.log
    assert 'gains.v = 1.05 in the file, 1.2 on the node' in errors[0]
    assert 'Traceback' not in rec.log
    assert not out.exists()  # refused before anything was written


def test_record_stores_the_controllers_parameters(context, tmp_path):
    chosen = {'gains.v': 1.2, 'gains.mu_translation': 3.0, 'reference.radius': 0.75}
    matching = tmp_path / 'matching.yaml'
    data = yaml.safe_load(Path(DEFAULT).read_text())
    for name, value in chosen.items():
        section, key = name.split('.')
        data[section][key] = value
    matching.write_text(yaml.safe_dump(data))
    node, (executor, probe, pub) = _controller(context, **chosen)
    try:
        with_file = _record(executor, pub, tmp_path / 'with_file', '--config', matching,
                            '--controller-wait', 30)
        alone = _record(executor, pub, tmp_path / 'alone', '--controller-wait', 30)
        declared = {name: node.get_parameter(name).value
                    for name in flatten(Config()) if node.has_parameter(name)}
    finally:
        _close(node, executor, probe)
    assert with_file.proc.returncode == 0, with_file.log
    assert alone.proc.returncode == 0, alone.log
    assert {'gains.v', 'robot.base_mass', 'law.name'} <= set(declared)
    for out, source in ((tmp_path / 'with_file', f'--config {matching} matches them'),
                        (tmp_path / 'alone', 'no --config given')):
        bag = open_bag(out)
        assert bag.topics['/bagtest/value'].count == 3
        assert bag.run['config_source'] == f'node /controller (its parameters; {source})'
        assert bag.run['config_node'] == '/controller'
        stored = flatten(Config.from_mapping(yaml.safe_load(bag.run['config_yaml'])))
        for name, value in declared.items():
            expected = list(value) if isinstance(value, (list, tuple, array.array)) else value
            assert stored[name] == expected, name
        for name, value in chosen.items():
            assert stored[name] == value, name
    # With the file the sections the controller does not hold come from it; alone, from
    # the package defaults (both equal here: the file is the default one edited).
    assert 'config: the parameters of /controller' in alone.log


def test_record_without_a_controller_marks_the_config_unchecked(context, tmp_path):
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64
    executor, probe, pub = _probe(context, SingleThreadedExecutor, Float64)
    try:
        out = tmp_path / 'bag'
        rec = _record(executor, pub, out, '--config', DEFAULT, '--controller-wait', 1)
    finally:
        executor.shutdown(timeout_sec=1.0)
        probe.destroy_node()
    assert rec.proc.returncode == 0, rec.log
    warnings = [line for line in rec.lines if line.startswith('record: warning:')]
    assert len(warnings) == 1 and 'stored unchecked: no controller answered' in warnings[0]
    run = open_bag(out).run
    assert run['config_source'] == 'file (unchecked: no controller answered)'
    assert run['config_yaml'] == Path(DEFAULT).read_text()
    # analyze_bag and replay of a run whose config was stored this way say it once: the
    # regression bag's messages with this recording's config entries.
    source = open_bag(DATA)
    custom = {k: v for k, v in source.custom_data.items()
              if not k.startswith(CUSTOM_PREFIX + 'config_')}
    custom.update({CUSTOM_PREFIX + k: v for k, v in run.items() if k.startswith('config_')})
    copy = copy_bag(source, tmp_path / 'copy', custom_data=custom)
    result = run_cli('analyze', copy, timeout=120)
    assert result.returncode == 0, result.stderr
    unchecked = [line for line in result.stderr.splitlines() if 'never checked' in line]
    assert len(unchecked) == 1 and unchecked[0].startswith('analyze_bag: warning:')
    assert 'no controller answered' in unchecked[0]
    metrics = json.loads(result.stdout)
    assert metrics['config_checked'] is False
    assert metrics['config_source'] == ('stored in the bag: file (unchecked: no controller '
                                        'answered)')
    result = run_cli('replay', copy, '--deterministic', timeout=120)
    assert result.returncode == 0, result.stderr
    unchecked = [line for line in result.stderr.splitlines() if 'never checked' in line]
    assert len(unchecked) == 1 and unchecked[0].startswith('replay: warning:')
