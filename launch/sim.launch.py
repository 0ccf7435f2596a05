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

"""Launch the simulation as three processes: plant, reference and controller.

    ros2 launch omni_relay_controller sim.launch.py
    ros2 launch omni_relay_controller sim.launch.py time_mode:=lockstep namespace:=/robot1 \
        config_file:=/path/to/my.yaml control_rate:=500.0 law:=boundary_layer
    ros2 launch omni_relay_controller sim.launch.py engine:=mujoco wheel_model:=anisotropic

``ros2 launch omni_relay_controller sim.launch.py --show-args`` lists the arguments. An
argument left empty is not passed: the nodes keep the value of ``config_file`` (or their
own default). ``ros2 run omni_relay_controller sim`` runs the same three nodes in one
process. The plant and the reference wait (``wait_for_controller``) until the controller
reports on ``controller_ready`` that it holds the reference: in lockstep simulated time
starts then, as ``sim`` does; in real time the plant holds its initial state and the
reference its t = 0 till then, so whatever the processes' start order the run starts at
``simulation.initial_error`` at the reference's t = 0. When the controller exits, the
launch shuts down (plant and reference with it).
"""

from omni_msgs_config.ros.launch_support import launch_description, number

#: (name, default, description); the default of config_file is the installed default.yaml.
ARGUMENTS = (
    ('config_file', None, 'Package YAML config given to every node as config_file '
     '(default: share/omni_relay_controller/config/default.yaml)'),
    ('namespace', '', 'Namespace of the three nodes and their topics, e.g. /robot1'),
    ('time_mode', 'realtime', 'realtime (wall clock) or lockstep (the plant owns simulated '
     'time and publishes /clock; controller and reference use_sim_time)'),
    ('control_rate', '', 'Loop rate in Hz: the plant\'s simulation.control_rate and the '
     'controller\'s control_rate, the one rate its law runs at (empty: config_file\'s '
     'simulation.control_rate for the plant, 500 Hz for the controller)'),
    ('law', '', 'Control law, the controller\'s law.name (empty: config_file\'s, relay by '
     'default)'),
    ('engine', '', 'Plant physics, the plant\'s plant.engine: model2 or mujoco (a MuJoCo '
     'contact model, docs/guide/mujoco.md; empty: config_file\'s, model2 by default)'),
    ('wheel_model', '', 'Wheels of the mujoco engine, plant.wheel_model: rollers or '
     'anisotropic (empty: config_file\'s, rollers by default)'),
)
TIME_MODES = ('realtime', 'lockstep')
ENGINES = ('model2', 'mujoco')
WHEEL_MODELS = ('rollers', 'anisotropic')


def node_configs(values: dict) -> list:
    """Return the nodes to start for the argument values (strings, as launch gives them).

    One dict per node: executable, name, namespace, parameters, remappings.
    """
    if values['time_mode'] not in TIME_MODES:
        raise ValueError(f'time_mode must be one of {", ".join(TIME_MODES)}, got '
                         f'{values["time_mode"]!r}')
    common = {'config_file': values['config_file']}
    plant, controller, reference = dict(common), dict(common), dict(common)
    # Time starts once the controller holds the reference (as in sim): lockstep /clock, or
    # in real time the plant's integration and the reference's t = 0.
    plant['wait_for_controller'] = True
    reference['wait_for_controller'] = True
    if values['time_mode'] == 'lockstep':
        plant['time_mode'] = 'lockstep'
        controller['use_sim_time'] = True
        reference['use_sim_time'] = True
    if values['control_rate']:
        rate = number('control_rate', values['control_rate'])
        plant['simulation.control_rate'] = rate
        controller['control_rate'] = rate
    if values['law']:
        controller['law.name'] = values['law']
    # The plant's physics; RViz's markers come from the plant's state on either engine.
    for name, field, allowed in (('engine', 'plant.engine', ENGINES),
                                 ('wheel_model', 'plant.wheel_model', WHEEL_MODELS)):
        if values[name]:
            if values[name] not in allowed:
                raise ValueError(f'launch argument {name} must be one of '
                                 f'{", ".join(allowed)}, got {values[name]!r}')
            plant[field] = values[name]
    namespace = values['namespace']
    return [
        {'executable': 'plant', 'name': 'plant', 'namespace': namespace,
         'parameters': plant, 'remappings': []},
        {'executable': 'reference', 'name': 'reference', 'namespace': namespace,
         'parameters': reference, 'remappings': []},
        {'executable': 'controller', 'name': 'controller', 'namespace': namespace,
         'parameters': controller, 'remappings': [], 'shutdown_on_exit': True},
    ]


def generate_launch_description():
    """Declare the arguments; start the three nodes once they are known."""
    return launch_description(ARGUMENTS, node_configs, {'time_mode': TIME_MODES})
