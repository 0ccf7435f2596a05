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

"""Write test/data/section4_lockstep: a recording of the real nodes in lockstep (Section 4).

How it is made: the real ``reference``, ``controller`` and ``plant`` nodes (their
classes, built with the parameters ``harness.run_lockstep`` gives them) run the Section 4
scenario of config/default.yaml (circle (26), 1 kHz, initial error (0.3, -0.2, 0.3)) for
2 s of simulated time in lockstep in this process, while the package's ``record`` runs
in a subprocess (its own DDS participant) and records /odom, /reference,
/wheel_torques, /controller_state and /clock over DDS (zstd MCAP chunks).
``test/bag_helpers.record_lockstep`` does both, unpausing the plant only when the
recorder has matched every publisher. The script then checks the bag before it replaces
the old one: every topic's count equals what the nodes published (their counters),
and ``replay --deterministic`` reproduces every recorded command bit for bit.

Reproducible: the message contents (stamps, states, torques, references) are the same
on every run, since lockstep does not depend on timing; the receive timestamps (wall
clock) and, rarely, the number of odometry re-sends (the plant's retry after 50 ms of
wall time without an answer, answered again by the controller) are not.

Run: .venv/bin/python test/data/make_section4_bag.py [--output DIR] [--duration S]
"""

import argparse
from pathlib import Path
import shutil
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

from bag_helpers import record_lockstep  # noqa: E402
import conftest  # noqa: E402,F401 - a private ROS_DOMAIN_ID and LOCALHOST discovery

from omni_msgs_config.params import load_config  # noqa: E402
from omni_relay_controller.bags.deterministic_replay import deterministic_replay  # noqa: E402
from omni_relay_controller.bags.provenance import config_of  # noqa: E402
from omni_relay_controller.bags.reader import describe, open_bag  # noqa: E402

CONFIG = 'config/default.yaml'
DURATION_S = 2.0


def use_rosbags_file_name(bag: Path):
    """Rename the storage file NAME_0.mcap (rosbag2 Jazzy's name) to NAME.mcap (rosbags').

    The package's writer uses Jazzy's name; the regression bag keeps the other one so
    that the reader's support for bags written by rosbags stays tested on real data.
    metadata.yaml lists the file in two places, both renamed.
    """
    jazzy = bag / f'{bag.name}_0.mcap'
    jazzy.rename(bag / f'{bag.name}.mcap')
    metadata = bag / 'metadata.yaml'
    text = metadata.read_text(encoding='utf-8')
    assert text.count(f'{bag.name}_0.mcap') == 2, 'metadata.yaml names the file twice'
    metadata.write_text(text.replace(f'{bag.name}_0.mcap', f'{bag.name}.mcap'),
                        encoding='utf-8')


def main(argv=None) -> int:
    """Record, check and install the regression bag; 1 if a check fails."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--output', default=str(Path(__file__).parent / 'section4_lockstep'))
    parser.add_argument('--duration', type=float, default=DURATION_S,
                        help='simulated seconds (default 2)')
    args = parser.parse_args(argv)
    config = load_config(ROOT / CONFIG)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / Path(args.output).name
        run = record_lockstep(out, config, args.duration, config_path=CONFIG, record_args=(
            '--compression', 'zstd', '--metadata',
            'generator=test/data/make_section4_bag.py (real nodes, lockstep, record over DDS)'))
        if run.recorder_code != 0:
            print(run.recorder_log, file=sys.stderr)
            return 1
        bag = open_bag(out)
        print(describe(bag))
        print('nodes published:', run.published, 'counters:', run.counters)
        counts = {t: bag.topics[t].count if t in bag.topics else 0 for t in run.published}
        check = deterministic_replay(bag, config_of(bag))
        print('deterministic replay:', check.summary())
        if counts != run.published or not check.ok:
            print(f'make_section4_bag: error: bag counts {counts} vs published '
                  f'{run.published}, replay ok {check.ok}; bag left unchanged',
                  file=sys.stderr)
            return 1
        if check.duplicate_odometry:
            # The tests count one sample per period; a re-send (the plant's retry on a
            # loaded machine) is legitimate but makes another bag than theirs.
            print(f'make_section4_bag: error: {check.duplicate_odometry} re-sent odometry '
                  'sample(s) (the machine was busy); run again; bag left unchanged',
                  file=sys.stderr)
            return 1
        use_rosbags_file_name(out)
        target = Path(args.output)
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(out, target)
    print(f'wrote {target} ({sum(p.stat().st_size for p in target.iterdir())} bytes)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
