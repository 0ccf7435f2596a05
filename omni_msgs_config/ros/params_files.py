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

"""ROS parameter files (``--params-file``) generated from the package's YAML configs.

The package YAML (``config/default.yaml``, the offline tools' format) is refused by
``--params-file``; this module writes, for each config, the same values in rcl's format,
one file per node, so that ``--ros-args --params-file config/controller.params.yaml``
gives the controller exactly the parameters ``-p config_file:=config/default.yaml`` gives
it. Each file holds the config sections the node declares, under ``/**`` (any node name
and namespace the file is given to); ``sim.params.yaml`` holds all three, under
``/**/controller``, ``/**/plant`` and ``/**/reference``, for the one-process ``sim``
executable (or a launch file that passes one file to every node). Node-specific
parameters (``control_rate``, ``time_mode``, ...) keep their defaults; ``--help`` of each
executable lists them, and they may be added to a copy of a file.

File names: ``NODE.params.yaml`` for ``default.yaml``, ``CONFIG.NODE.params.yaml`` for the
others. Regenerate after a change of a config or of the schema (a test compares)::

    python -m omni_msgs_config.ros.params_files            # writes into config/
    python -m omni_msgs_config.ros.params_files --check    # exit 1 if a file is stale

No rclpy here: the node sections are listed in :data:`NODE_SECTIONS` (a test checks them
against the nodes).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Iterable

import yaml

from omni_msgs_config.params import Config, ConfigError, load_config

#: Config sections each node declares as parameters (``CONTROLLER_SECTIONS``,
#: ``PLANT_SECTIONS`` and the reference node's, kept equal by a test).
NODE_SECTIONS = {
    'controller': ('robot', 'wheels', 'uncertainty', 'gains', 'theorem', 'reference', 'law'),
    'plant': ('robot', 'wheels', 'plant', 'simulation', 'reference'),
    'reference': ('reference',),
}
#: The file of the one-process simulation: every node, keyed by node name.
SIM = 'sim'
#: Configs with generated parameter files, in config/.
CONFIGS = ('default', 'paper_newton', 'paper_volt')
SUFFIX = '.params.yaml'


def params_file_problem(path) -> str | None:
    """Return why ``path`` is not a ROS parameter file rcl can apply, or None.

    rcl refuses a mapping without ``ros__parameters`` but accepts a file that is empty or
    plain text (a YAML scalar) or a list, and then applies nothing, silently. Those are
    refused here; a file that cannot be read or parsed is left to rcl, whose error the
    node's ``main`` reports in one line.
    """
    try:
        with open(path, 'rb') as stream:
            data = yaml.safe_load(stream.read(1 << 20))
    except (OSError, yaml.YAMLError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or not data:
        kind = 'empty' if data is None else f'a {type(data).__name__}, not a mapping'
        return (f'--params-file {path}: not a ROS parameter file ({kind}; expected '
                f'NODE_NAME: {{ros__parameters: {{...}}}}, see config/*.params.yaml)')
    return None


def file_name(config_name: str, node: str) -> str:
    """Return the file name of one node's parameter file for one config."""
    prefix = '' if config_name == 'default' else f'{config_name}.'
    return f'{prefix}{node}{SUFFIX}'


def node_parameters(config: Config, sections: Iterable[str]) -> dict:
    """Nested ``{section: {field: value}}`` of the given sections (rcl reads nesting as dots)."""
    data = config.to_mapping()
    return {section: dict(data[section]) for section in sections}


def document(config: Config, node: str) -> dict:
    """Return the YAML document of one node's file (``node`` may be :data:`SIM`)."""
    if node == SIM:
        return {f'/**/{name}': {'ros__parameters': node_parameters(config, sections)}
                for name, sections in NODE_SECTIONS.items()}
    return {'/**': {'ros__parameters': node_parameters(config, NODE_SECTIONS[node])}}


class _Dumper(yaml.SafeDumper):
    """Block mappings, flow lists: one parameter per line, as ``ros2 param dump`` writes."""


_Dumper.add_representer(list, lambda dumper, data: dumper.represent_sequence(
    'tag:yaml.org,2002:seq', data, flow_style=True))


def render(config: Config, node: str, source: str) -> str:
    """Return the text of one parameter file, with a header naming its source."""
    who = ('the sim executable (controller, plant, reference)' if node == SIM
           else f'the {node} node')
    header = (f'# ROS parameters of {who},\n# generated from {source} by '
              f'`python -m omni_msgs_config.ros.params_files`;\n# do not edit (regenerate).\n'
              f'# Use: --ros-args --params-file THIS_FILE (same values as\n'
              f'# -p config_file:={source}).\n')
    body = yaml.dump(document(config, node), Dumper=_Dumper, sort_keys=False,
                     default_flow_style=False)
    return header + body


def expected_files(config_dir: Path) -> dict:
    """Return ``{file name: text}`` of every parameter file for the configs in config_dir."""
    out = {}
    for name in CONFIGS:
        path = Path(config_dir) / f'{name}.yaml'
        if not path.exists():
            continue
        config = load_config(path)
        for node in (*NODE_SECTIONS, SIM):
            out[file_name(name, node)] = render(config, node, f'config/{name}.yaml')
    return out


def write_files(config_dir: Path, out_dir: Path | None = None) -> list:
    """Write every parameter file (into out_dir, default config_dir); return the paths."""
    out_dir = Path(out_dir or config_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in expected_files(config_dir).items():
        path = out_dir / name
        path.write_text(text, encoding='utf-8')
        written.append(path)
    return written


def stale_files(config_dir: Path) -> list:
    """Names of the files in config_dir that are missing or differ from a regeneration."""
    config_dir = Path(config_dir)
    return [name for name, text in expected_files(config_dir).items()
            if not (config_dir / name).exists()
            or (config_dir / name).read_text(encoding='utf-8') != text]


def default_config_dir() -> Path:
    """Return the config/ folder of the source tree this module sits in."""
    return Path(__file__).resolve().parents[2] / 'config'


def main(argv=None) -> int:
    """Write (or ``--check``) the parameter files; exit 2 on a bad config, 1 if stale."""
    parser = argparse.ArgumentParser(
        prog='python -m omni_msgs_config.ros.params_files',
        description='Generate config/*.params.yaml (ROS parameter files) from the package '
                    'configs.')
    parser.add_argument('--config-dir', type=Path, default=default_config_dir(),
                        help='folder of default.yaml, paper_newton.yaml, ... (default: '
                             'the source tree\'s config/)')
    parser.add_argument('--out', type=Path, default=None,
                        help='write here instead of --config-dir')
    parser.add_argument('--check', action='store_true',
                        help='write nothing; exit 1 if a file is missing or stale')
    args = parser.parse_args(argv)
    try:
        if args.check:
            stale = stale_files(args.config_dir)
            for name in stale:
                print(f'stale: {args.config_dir / name}', file=sys.stderr)
            return 1 if stale else 0
        for path in write_files(args.config_dir, args.out):
            print(path)
    except (ConfigError, OSError) as error:
        print(f'params_files: error: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
