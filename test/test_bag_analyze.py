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

"""Tests of ``analyze_bag`` (omni_relay_controller/bags/analyze.py) on the regression bag."""

import json
import math
from pathlib import Path
import shutil

from bag_helpers import consistent_copy, copy_bag, run_cli
import numpy as np
import pytest

from omni_relay_controller.bags.analyze import analyze, extract_run
from omni_relay_controller.bags.errors import BagError
from omni_relay_controller.bags.provenance import config_of
from omni_relay_controller.bags.reader import open_bag
from omni_relay_controller.bags.typestore import deserialize, serialize
from omni_relay_controller.bags.writer import BagWriter

DATA = Path(__file__).parent / 'data' / 'section4_lockstep'


def test_errors_start_at_the_configured_initial_error():
    bag = open_bag(DATA)
    config = config_of(bag)
    run = extract_run(bag, config)
    assert len(run.t) == 2000 and run.control_rate == 1000.0
    # The plant (initial_state_mode reference) starts the robot at the reference pose at
    # t = 0 plus simulation.initial_error (0.3 m, -0.2 m, 0.3 rad in default.yaml); the
    # odometry quaternion round trip costs ~1e-16.
    assert np.allclose(run.errors[0], config.simulation.initial_error, atol=1e-12)
    v, mu1, mu2 = config.gains.v, config.gains.mu_translation, config.gains.mu_rotation
    # z = v x + mu x' (13), with x' = 0 at t = 0 (initial_velocity_error is zero).
    assert np.allclose(run.sliding[0], [v * 0.3, v * -0.2, v * 0.3], atol=1e-12)
    assert mu1 > 0 and mu2 > 0


def test_metrics_match_a_hand_computed_effort():
    bag = open_bag(DATA)
    result, run = analyze(bag, config_of(bag), window=1.0)
    # Control effort: sum over samples of |u_k|^2 * 1 ms (zero-order hold, 1 kHz).
    assert math.isclose(result['control_effort'],
                        float(np.sum(run.u_applied ** 2) * 0.001), rel_tol=1e-9)
    assert math.isclose(result['max_position_error'],
                        float(np.max(np.hypot(run.errors[-1001:, 0], run.errors[-1001:, 1]))),
                        rel_tol=1e-12)
    assert result['status'] == 'complete' and result['samples'] == 2000


def test_cli_writes_json_and_plots(tmp_path):
    result = run_cli('analyze', DATA, '--json', tmp_path / 'm.json', '--plot',
                     tmp_path / 'run.png')
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / 'm.json').read_text())
    assert metrics['samples'] == 2000 and 'rms_position_error' in metrics
    assert (tmp_path / 'run.png').stat().st_size > 10_000
    assert (tmp_path / 'run_sliding.png').stat().st_size > 10_000


def test_missing_reference_topic_is_one_line(tmp_path):
    source = open_bag(DATA)
    out = tmp_path / 'odom_only'
    writer = BagWriter(out, custom_data=source.custom_data)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    for topic, stamp, data in source.messages(['/odom']):
        writer.write(topic, stamp, data)
    writer.close()
    result = run_cli('analyze', out)
    assert result.returncode == 1
    assert 'no reference messages' in result.stderr and 'Traceback' not in result.stderr


def test_killed_recording_is_reported_and_salvaged(tmp_path):
    bag = tmp_path / 'killed'
    shutil.copytree(DATA, bag)
    (bag / 'metadata.yaml').unlink()
    mcap = bag / 'section4_lockstep.mcap'
    mcap.write_bytes(mcap.read_bytes()[:int(mcap.stat().st_size * 0.8)])
    result = run_cli('analyze', bag, '--write-recovered', tmp_path / 'recovered')
    assert result.returncode == 0, result.stderr
    assert 'no metadata.yaml' in result.stderr
    metrics = json.loads(result.stdout)
    assert metrics['status'] == 'salvaged' and 0 < metrics['samples'] < 2000
    recovered = open_bag(tmp_path / 'recovered')
    assert recovered.status == 'complete'
    assert recovered.topics['/odom'].count == open_bag(bag).topics['/odom'].count


def test_missing_bag(tmp_path):
    result = run_cli('analyze', tmp_path / 'none')
    assert result.returncode == 1 and 'no bag at' in result.stderr


def test_bag_without_config_falls_back_to_the_default_with_one_warning(tmp_path):
    from omni_msgs_config.params import Config
    from omni_relay_controller.bags.provenance import CUSTOM_PREFIX
    source = open_bag(DATA)
    out = tmp_path / 'no_config'
    custom = {k: v for k, v in source.custom_data.items()
              if k not in (CUSTOM_PREFIX + 'config_yaml', CUSTOM_PREFIX + 'config_path')}
    writer = BagWriter(out, custom_data=custom)
    for topic in source.topics.values():
        writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
    for topic, stamp, data in source.messages():
        writer.write(topic, stamp, data)
    writer.close()
    assert 'config_yaml' not in open_bag(out).run
    result = run_cli('analyze', out)
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines() == [
        f'analyze_bag: warning: {out}: no config in the bag metadata; using the package '
        'default config (pass --config to choose one)']
    metrics = json.loads(result.stdout)
    assert metrics['config'] == 'default' and metrics['samples'] == 2000
    # The same figures as analyze() with the package default config.
    expected, _ = analyze(open_bag(out), Config())
    assert metrics['rms_position_error'] == expected['rms_position_error']
    # --config still wins, without a warning; the one line says where the config is from.
    result = run_cli('analyze', out, '--config', 'config/default.yaml')
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines() == [
        'analyze_bag: config: --config config/default.yaml (given on the command line)']


# --------------------------------------------------------------------------- damage
#: The metrics analyze_bag reports (what a damaged copy must not change silently).
METRICS = ('rms_position_error', 'rms_heading_error', 'max_position_error',
           'max_heading_error', 'final_position_error', 'final_heading_error',
           'control_effort', 'chattering_total_variation', 'switching_rate')


@pytest.fixture(scope='module')
def short_bag(tmp_path_factory):
    """Cut the regression bag to its first 0.3 s, with this machine's torques and provenance.

    Replayed bit for bit here (``consistent_copy``), so the consistency check is exact.
    """
    root = tmp_path_factory.mktemp('short')
    full = open_bag(consistent_copy(DATA, root / 'full'))
    cut = [t for _, t, _ in full.messages(['/odom'])][300]
    every = full.messages
    full.messages = lambda topics=None: (m for m in every(topics) if m[1] < cut)
    return full


def _outcome(path, reference):
    """Analyse a (damaged) copy: 'refused', 'flagged', 'identical' or what changed."""
    try:
        bag = open_bag(path)
        result, _ = analyze(bag, config_of(bag))
    except BagError as error:
        assert len(str(error).splitlines()) == 1
        return 'refused'
    assert result['integrity'] == 'unverified'
    if result['flags']:
        return 'flagged'
    changed = {k: (reference[k], result[k]) for k in METRICS if result[k] != reference[k]}
    return changed or 'identical'


def _damage_campaign(tmp_path, base, seed, copies):
    storage_file = next(p for p in base.iterdir() if p.suffix in ('.mcap', '.db3'))
    data = storage_file.read_bytes()
    reference, _ = analyze(open_bag(base), config_of(open_bag(base)))
    assert reference['integrity'] == 'unverified' and reference['flags'] == []
    assert reference['consistency']['mode'] == 'bit-exact' and reference['consistency']['ok']
    rng = np.random.default_rng(seed)
    outcomes = {}
    for k in range(copies):
        offset, mask = int(rng.integers(len(data))), int(rng.integers(1, 256))
        copy = tmp_path / f'damaged_{k}'
        shutil.copytree(base, copy)
        damaged = bytearray(data)
        damaged[offset] ^= mask
        (copy / storage_file.name).write_bytes(bytes(damaged))
        outcome = _outcome(copy, reference)
        assert isinstance(outcome, str), f'byte {offset} ^ {mask}: silent change {outcome}'
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
        shutil.rmtree(copy)
    return outcomes


def test_random_damage_of_a_bag_without_crcs_never_changes_the_metrics_silently(
        tmp_path, short_bag):
    """One byte changed at 40 seeded offsets of an uncompressed MCAP with zero CRCs.

    Each copy is refused (one line), flagged (the recorded torques or controller_state
    are not what the controller computes from the recorded inputs) or gives the
    undamaged copy's metrics exactly.
    """
    base = copy_bag(short_bag, tmp_path / 'base', crcs=False)
    outcomes = _damage_campaign(tmp_path, base, seed=20261217, copies=40)
    assert outcomes.get('refused') and outcomes.get('flagged'), outcomes


def _sqlite3_copy(source, out):
    """Write bag ``source`` again as a sqlite3 bag at ``out`` (the project's writer)."""
    writer = BagWriter(out, storage='sqlite3', custom_data=source.custom_data)
    for topic in source.topics.values():
        writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
    for topic, stamp, data in source.messages():
        writer.write(topic, stamp, data)
    writer.close()
    return out


def test_random_damage_of_a_sqlite3_bag_never_changes_the_metrics_silently(
        tmp_path, short_bag):
    base = _sqlite3_copy(short_bag, tmp_path / 'base')
    outcomes = _damage_campaign(tmp_path, base, seed=15, copies=30)
    assert outcomes.get('refused'), outcomes


def _edit_odometry(tmp_path, source, k, change, name='edited', storage_crcs=True):
    def edit(topic, i, stamp, data):
        if topic != '/odom' or i != k:
            return data
        msg = deserialize(data, 'nav_msgs/msg/Odometry')
        change(msg)
        return serialize(msg, 'nav_msgs/msg/Odometry')
    return copy_bag(source, tmp_path / name, edit=edit, crcs=storage_crcs)


def test_a_small_change_of_a_position_is_flagged_by_the_controller_state(tmp_path,
                                                                         short_bag):
    """1 um on one odometry x: the relay torques stay (sign unchanged), its errors do not."""
    def move(msg):
        msg.pose.pose.position.x += 1e-6
    bag = open_bag(_edit_odometry(tmp_path, short_bag, 100, move))
    result, _ = analyze(bag, config_of(bag))
    assert result['consistency']['mismatched'] == 0  # the torques did not move
    assert result['consistency']['states_mismatched'] == 1
    assert len(result['flags']) == 1 and 'controller_state' in result['flags'][0]


@pytest.mark.parametrize('what', ['nan_position', 'stamp_back', 'huge_torque', 'huge_x'])
def test_values_no_recording_holds_are_refused_with_one_line(tmp_path, short_bag, what):
    if what == 'huge_torque':
        def edit(topic, i, stamp, data):
            if topic != '/wheel_torques' or i != 50:
                return data
            msg = deserialize(data, 'sensor_msgs/msg/JointState')
            msg.effort = np.array([1e56, 0.0, 0.0])
            return serialize(msg, 'sensor_msgs/msg/JointState')
        out = copy_bag(short_bag, tmp_path / 'edited', edit=edit, crcs=False)
        expected = 'a torque of 1e+56 N*m, beyond the torque limit 20 N*m'
    else:
        def change(msg):
            if what == 'nan_position':
                msg.pose.pose.position.y = math.nan
            elif what == 'stamp_back':
                msg.header.stamp.sec -= 1
            else:
                msg.pose.pose.position.x = 1e300  # finite, but no robot's position
        out = _edit_odometry(tmp_path, short_bag, 120, change, storage_crcs=False)
        expected = {'nan_position': 'a non-finite odometry value',
                    'stamp_back': 'before the previous one',
                    'huge_x': 'an odometry state no robot has (the position 1e+300 m'}[what]
    result = run_cli('analyze', out)
    errors = [line for line in result.stderr.splitlines() if 'error' in line]
    assert result.returncode == 1, result.stderr
    assert len(errors) == 1 and expected in errors[0], result.stderr
    assert 'Traceback' not in result.stderr and result.stdout == ''


@pytest.mark.parametrize('zero', [True, False], ids=['after_zero', 'after_torque'])
def test_a_torque_stamp_goes_back_only_after_a_zero_command(tmp_path, short_bag, zero):
    # The controller stamps a zero command that answers no sample with its clock, and the
    # next command with its sample's earlier stamp: message 50 stamped 10 ms later than
    # recorded makes message 51's stamp go back. After zeros that is a recording; after a
    # torque it is damage.
    def edit(topic, i, stamp, data):
        if topic != '/wheel_torques' or i != 50:
            return data
        msg = deserialize(data, 'sensor_msgs/msg/JointState')
        later = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec + 10**7
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(later, 10**9)
        if zero:
            msg.effort = np.zeros(len(msg.effort))
        elif not any(msg.effort):
            msg.effort = np.array([1.0, 0.0, 0.0])
        return serialize(msg, 'sensor_msgs/msg/JointState')
    out = copy_bag(short_bag, tmp_path / 'edited', edit=edit, crcs=False)
    result = run_cli('analyze', out)
    assert 'Traceback' not in result.stderr
    if zero:
        assert 'before the previous one' not in result.stderr, result.stderr
        assert result.returncode == 0, result.stderr
    else:
        assert result.returncode == 1 and 'before the previous one' in result.stderr


def test_a_sqlite3_blob_with_a_broken_string_length_is_one_line(tmp_path, short_bag):
    import sqlite3
    import struct
    base = _sqlite3_copy(short_bag, tmp_path / 'db')
    db3 = next(base.glob('*.db3'))
    conn = sqlite3.connect(db3)
    (odom_id,) = conn.execute("SELECT id FROM topics WHERE name = '/odom'").fetchone()
    row, blob = conn.execute('SELECT id, data FROM messages WHERE topic_id = ? ORDER BY '
                             'timestamp LIMIT 1 OFFSET 10', (odom_id,)).fetchone()
    # CDR: 4-byte header, stamp (8 bytes), then frame_id's uint32 length.
    broken = blob[:12] + struct.pack('<I', 0x7FFFFFF0) + blob[16:]
    conn.execute('UPDATE messages SET data = ? WHERE id = ?', (broken, row))
    conn.commit()
    conn.close()
    for tool, extra in (('analyze', ()), ('replay', ('--deterministic',))):
        result = run_cli(tool, base, *extra)
        errors = [line for line in result.stderr.splitlines() if 'error' in line]
        assert result.returncode == 1, result.stderr
        assert len(errors) == 1 and 'does not decode' in errors[0], result.stderr
        assert 'nav_msgs/msg/Odometry message' in errors[0] and 'damaged' in errors[0]
        assert 'Traceback' not in result.stderr


@pytest.mark.parametrize('flag, name, fragment', [
    ('--plot', 'run.xyz', 'cannot write a .xyz figure'),  # was a ValueError traceback
    ('--plot', 'run', 'has no extension'),  # matplotlib wrote run.png
    ('--json', 'a_dir', '--json: cannot write'),  # exit 1 after the whole analysis
    ('--timing-config', 'a_dir', '--timing-config: cannot write'),
])
def test_an_output_that_cannot_be_written_is_refused_before_the_bag_is_read(
        tmp_path, flag, name, fragment):
    (tmp_path / 'a_dir').mkdir()
    result = run_cli('analyze', tmp_path / 'no_bag', flag, tmp_path / name)
    # Exit 2 (usage), not the missing bag's exit 1: the outputs are checked first.
    assert result.returncode == 2, result.stderr
    assert result.stderr.count('\n') == 1 and fragment in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a_dir']


@pytest.mark.skipif(not Path('/dev/full').exists(), reason='no /dev/full')
def test_a_failed_write_after_the_analysis_is_one_line_and_exit_1(tmp_path):
    result = run_cli('analyze', DATA, '--json', '/dev/full')
    errors = [line for line in result.stderr.splitlines() if ': error: ' in line]
    assert result.returncode == 1 and 'Traceback' not in result.stderr
    assert errors == ['analyze_bag: error: --json: cannot write /dev/full: No space left on '
                      'device']
