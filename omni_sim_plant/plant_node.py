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

"""Simulated robot node: model (2) (or the MuJoCo robot) driven by wheel torques, odometry out.

A thin shell: the model, the lockstep protocol and the watchdog are the pure
``omni_sim_plant.plant_core``; this node converts messages, holds the parameters and
publishes what the core returns. Two time modes:

- ``realtime``: a timer at ``simulation.control_rate`` integrates over the elapsed wall
  time (the steady clock) and publishes odometry; each command acts from its receipt
  (``RealtimePlant.tick``); a command older than ``command_timeout`` is replaced by
  zero torque (a motor driver's watchdog). The odometry's stamp is the ROS time of the
  steady instant the state is integrated to (``clock_offset``: the steady reading plus
  the clocks' offset, not a ROS reading a few us later).
- ``lockstep``: the plant owns simulated time and publishes /clock. It publishes the
  odometry of period k, waits for the command stamped with that sample's stamp, then
  integrates one period and publishes period k + 1: as fast as the loop allows, and the
  same run every time. An unanswered sample is re-sent every ``retry_period`` of wall
  time (the controller treats the equal stamp as a duplicate and answers again).

``paused`` (settable at run time) holds the plant before its next period, so a harness
can make sure the controller holds a reference before time starts. The private
``~/reset`` service (std_srvs/Trigger, ``/plant/reset``) puts the state back to the
initial state; simulated time keeps running forward, so stamps stay monotonic for the
controller. Each reset writes one INFO line naming the state. /diagnostics' level and
message say why (``plant_core``'s ``diagnose``: stepping, paused and for what, waiting for
a command, the watchdog, rejected commands, diverged).

Visualization, off the control loop: every ``1 / visualization_rate`` s of wall time the
plant publishes the driven path (nav_msgs/Path ``driven_path``: a pose every
``path_sample_period`` of the odometry stamps, the newest ``path_length``) and a
visualization_msgs/MarkerArray ``robot_markers`` (body, wheels, commanded wheel forces;
geometry in ``omni_sim_plant.markers``), all in odom. The loop pays one comparison per
period for the path; ``visualization_rate: 0`` turns both off. In real time, while
commands flow, the publication waits for the slack of a period, right after the next
command's receipt (``slack_work``: ~0.5 ms at an arbitrary phase made the next control
tick of ``sim``'s one thread late); ``run_in_slack`` offers the same to other nodes of
the thread (``sim`` gives it to the reference's path and chunk).

``plant.engine: mujoco`` steps the MuJoCo robot (``omni_sim_plant.mujoco_engine``,
docs/guide/mujoco.md) instead of model (2), behind the same core: the defects, the lockstep
protocol and the watchdog apply on top. Its MJCF is built at start, so a run-time change
of what the MJCF is written from (robot, dm, dI, friction) is refused. /diagnostics then
carries each wheel's slip speed and floor normal force (last sample, rms, min/max, share
of unloaded samples). Without the mujoco module the node refuses to start with one line
saying what to install.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from omni_msgs_config import contract, decoding
from omni_msgs_config.node_settings import (cpu_affinity_spec, diagnostics_period_spec,
                                            executor_spec, lock_memory_spec,
                                            MIN_RATE_WHEN_ON_HZ, rate_or_off_problem,
                                            realtime_priority_spec)
from omni_msgs_config.once_per_cause import OncePerCause
from omni_msgs_config.params import ConfigError, ParameterSection, SECTIONS, spec
from omni_msgs_config.references import make_reference
from omni_msgs_config.ros import cdr, cdr_reference, conversions, qos
from omni_msgs_config.ros.node_main import run_node
from omni_msgs_config.ros.parameters import NodeParameters
from omni_msgs_config.wheels import WheelMapping
from omni_sim_plant import markers
from omni_sim_plant.clock_offset import ClockOffset
from omni_sim_plant.defects import DefectSettings, odometry_covariance
from omni_sim_plant.dynamics import (integration_instability, PlantModel, substeps_for,
                                     substeps_problem)
from omni_sim_plant.mjcf import MjcfSpec
from omni_sim_plant.mujoco_engine import MujocoMissing
from omni_sim_plant.offline_simulator import initial_state, mujoco_plant_for
from omni_sim_plant.plant_core import ERROR, LockstepPlant, OK, RealtimePlant, state_problem, WARN
from omni_sim_plant.slack_work import SlackWork

#: Config sections the plant uses: the true robot and the simulated run.
PLANT_SECTIONS = ('robot', 'wheels', 'plant', 'simulation', 'reference')
#: The plant's defects (omni_sim_plant.defects): fixed for a run, like the rate.
DEFECTS = ('odometry_noise', 'measurement_delay', 'actuator_lag', 'coulomb_friction',
           'coulomb_speed')
#: Cause of a rejected wheel command whose bytes are not a JointState.
UNDECODABLE = 'undecodable'
#: The plant's physics: chosen at start (the MuJoCo model is compiled once).
ENGINE_FIELDS = ('engine', 'wheel_model', 'floor_friction', 'physics_step')


def flatten_section(section: str) -> list:
    """Field names of one config section."""
    return [f.name for f in dataclasses.fields(SECTIONS[section])]


@dataclass(frozen=True)
class PlantSettings(ParameterSection):
    """Parameters of the plant node itself (top-level names)."""

    SECTION = ''
    time_mode: str = spec('realtime', 'realtime (wall clock, timer) or lockstep (owns '
                          'simulated time, publishes /clock)', choices=('realtime', 'lockstep'),
                          read_only=True)
    paused: bool = spec(False, 'Hold before the next period (settable at run time)')
    wait_for_controller: bool = spec(False, 'Start paused (lockstep: /clock at 0; realtime: '
                                     'the initial state held) and run once the controller '
                                     'reports on controller_ready that it is active and '
                                     'holds a reference (sim.launch.py sets it)',
                                     read_only=True)
    wheel_names: tuple = spec(contract.DEFAULT_WHEEL_NAMES, 'Joint names of the wheels, in '
                              'the order of the wheel angles', read_only=True)
    command_timeout: float = spec(0.05, 'Realtime: zero torque when no valid command came '
                                  'for this long (watchdog)', 's', minimum=1e-4,
                                  maximum=3600.0)
    initial_state_mode: str = spec('reference', 'reference: reference pose at t = 0 plus '
                                   'simulation.initial_error (as simulate); explicit: '
                                   'initial_state', choices=('reference', 'explicit'),
                                   read_only=True)
    initial_state: tuple = spec((0.0,) * 6, 'Explicit initial state xi, eta, psi, xi\', '
                                'eta\', psi\' (odom frame)', 'm, m, rad, m/s, m/s, rad/s',
                                length=6, read_only=True)
    retry_period: float = spec(0.05, 'Lockstep: re-send unanswered odometry after this '
                               'wall time (at least 1 ms: the retry timer wakes every '
                               'min(10 ms, retry_period))', 's', minimum=1e-3,
                               maximum=3600.0, read_only=True)
    clock_period: float = spec(0.01, 'Lockstep: simulated time between /clock messages (0: '
                               'every period). The odometry stamp carries the exact time; '
                               '/clock only drives the other nodes\' timers', 's',
                               minimum=0.0, maximum=3600.0, read_only=True)
    stop_after: float = spec(0.0, 'Lockstep: stop advancing at this simulated time (0: '
                             'never)', 's', minimum=0.0, maximum=1e9)
    visualization_rate: float = spec(5.0, 'Rate of driven_path and robot_markers (wall '
                                     'clock; 0: off)', 'Hz', minimum=0.0, maximum=100.0,
                                     read_only=True)
    path_sample_period: float = spec(0.02, 'driven_path: one pose per this much odometry '
                                     'time', 's', minimum=0.0, exclusive_minimum=True,
                                     maximum=3600.0, read_only=True)
    path_length: int = spec(2000, 'driven_path: the newest this many poses', minimum=1,
                            maximum=100000, read_only=True)
    marker_force_scale: float = spec(0.002, 'robot_markers: length of a wheel force arrow '
                                     'per newton of f = tau / R', 'm/N', minimum=0.0)
    executor: str = executor_spec()
    diagnostics_period: float = diagnostics_period_spec()
    realtime_priority: int = realtime_priority_spec()
    lock_memory: bool = lock_memory_spec()
    cpu_affinity: int = cpu_affinity_spec()

    def _check(self):
        problem = rate_or_off_problem('visualization_rate', self.visualization_rate)
        if problem is not None:
            raise ConfigError(problem)


class PlantNode(Node):
    """The simulated plant; see the module docstring. Python hook: ``step_listeners``."""

    def __init__(self, node_name: str = 'plant', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        # Rate, sub-step and initial state are fixed for a run; model coefficients, dm,
        # dI and the torque limit may change at run time.
        fixed = [f'{section}.{name}' for section in ('simulation', 'reference')
                 for name in flatten_section(section)] + \
            [f'plant.{name}' for name in DEFECTS + ENGINE_FIELDS]
        self.params = NodeParameters(self, PLANT_SECTIONS, PlantSettings,
                                     runtime_read_only=fixed)
        config, settings = self.params.config, self.params.settings
        if len(settings.wheel_names) != config.wheels.count:
            raise ConfigError(f'wheel_names: {len(settings.wheel_names)} names for '
                              f'wheels.count = {config.wheels.count}')
        self.settings = settings
        self.wheel_names = settings.wheel_names
        self.lockstep = settings.time_mode == 'lockstep'
        self.rate = config.simulation.control_rate
        if settings.initial_state_mode == 'explicit':
            start = tuple(settings.initial_state)
        else:
            start = initial_state(make_reference(config.reference),
                                  config.simulation.initial_error,
                                  config.simulation.initial_velocity_error)
        problem = state_problem(start)
        if problem is not None:
            raise ConfigError(f'{settings.initial_state_mode} initial state: {problem}')
        # A stiff model diverges under RK4 (simulate refuses it with the same check).
        reason = self._instability(config)
        if reason is not None:
            raise ConfigError(reason)
        model, wheels = PlantModel.from_config(config), WheelMapping.from_config(config)
        substep = config.simulation.integration_substep
        # Noise, delay, actuator lag and friction: the simulator's models (defects.py).
        defects = DefectSettings.from_config(config)
        self._covariance = odometry_covariance(defects.noise) if defects.noisy else None
        # Odometry goes out as pre-serialized CDR (omni_msgs_config.ros.cdr): laid out once
        # with the frames and the covariance, each step writes the stamp and the state.
        self._odometry_cdr = cdr.OdometryEncoder(contract.ODOM_FRAME, contract.BASE_FRAME,
                                                 *(self._covariance or ()))
        self._clock_cdr = cdr.ClockEncoder()
        self.engine, self._mjcf_spec = self._make_engine(config, defects)
        if self.lockstep:
            self.core = LockstepPlant(
                model, wheels, start, rate_hz=self.rate, substep_s=substep,
                retry_period_ns=int(round(settings.retry_period * 1e9)),
                clock_period_ns=int(round(settings.clock_period * 1e9)),
                stop_after_s=settings.stop_after, paused=settings.paused, defects=defects,
                engine=self.engine)
        else:
            self.core = RealtimePlant(model, wheels, start, substep_s=substep,
                                      command_timeout_ns=int(round(
                                          settings.command_timeout * 1e9)),
                                      defects=defects, rate_hz=self.rate,
                                      engine=self.engine)
        self.step_listeners = []
        self._logged = OncePerCause(self.get_logger())
        self._diverged_said = set()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        #: ROS time - steady time, for the real-time odometry's stamps (clock_offset).
        self.clock_offset = ClockOffset()
        self.odom_pub = self.create_publisher(Odometry, contract.ODOM_TOPIC,
                                              qos.CONTROL_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, contract.CLOCK_TOPIC,
                                               qos.CLOCK_QOS) if self.lockstep else None
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                              qos.MONITOR_QOS)
        # Raw: the efforts and the stamp are read from the bytes (cdr.cdr_joint_state),
        # not through rclpy's message conversion.
        self.create_subscription(JointState, contract.WHEEL_TORQUES_TOPIC, self._on_command,
                                 qos.CONTROL_QOS, raw=True)
        self.create_service(Trigger, contract.RESET_SERVICE, self._on_reset)
        self._setup_visualization(config, settings)
        self.params.validators.append(lambda config, _settings: self._instability(config))
        self.params.validators.append(lambda config, _settings: self._engine_change(config))
        self.params.listeners.append(self._on_parameters)
        # Gate of a launched loop (the one-process sim holds `paused` the same way): time
        # (lockstep /clock, or the real-time integration) starts when the controller holds
        # the reference, not before; a real-time plant publishes its initial state till then.
        self.waiting_for_controller = settings.wait_for_controller and not settings.paused
        if self.waiting_for_controller:
            self.set_parameters([Parameter('paused', value=True)])
            self.create_subscription(Bool, contract.CONTROLLER_READY_TOPIC,
                                     self._on_controller_ready, qos.CONTROLLER_READY_QOS)
        if self.lockstep:
            self.create_timer(min(0.01, settings.retry_period), self._on_retry,
                              clock=self._steady)
        else:
            self.create_timer(1.0 / self.rate, self._on_tick)
        self.create_timer(settings.diagnostics_period, self.publish_diagnostics,
                          clock=self._steady)
        physics = 'model (2)' if self.engine is None else \
            f'MuJoCo {config.plant.wheel_model}, {self.engine.nv} DOF'
        self.get_logger().info(f'plant up: {settings.time_mode}, {self.rate:g} Hz, {physics}')
        if self.lockstep:
            self._publish(self.core.poll(self._wall_ns()))

    # --- core state, for tests and the harness --------------------------------------

    @property
    def state(self) -> tuple:
        """Return the plant's state: xi, eta, psi, xi', eta', psi'."""
        return self.core.state

    @property
    def counters(self):
        """Steps, retries, watchdog periods, resets (a Counter)."""
        return self.core.counters

    @property
    def rejected(self):
        """Rejected commands by cause (a Counter)."""
        return self.core.rejected

    @property
    def finished(self) -> bool:
        """Lockstep: the run reached ``stop_after``."""
        return self.lockstep and self.core.finished

    @property
    def period(self) -> float:
        """The control period, s."""
        return 1.0 / self.rate

    @property
    def model(self) -> PlantModel:
        """Model (2) as the plant integrates it now."""
        return self.core.model

    @property
    def initial_state(self) -> tuple:
        """The state a reset returns to."""
        return self.core.initial_state

    def _wall_ns(self) -> int:
        return self._steady.now().nanoseconds

    def _ros_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    @staticmethod
    def _instability(config) -> str | None:
        """Why ``config``'s model (2) cannot be stepped by the plant (None: it can).

        Too many RK4 steps per period, a step timer rclpy cannot hold, or divergence under
        the RK4 step.
        """
        rate = config.simulation.control_rate
        if rate < MIN_RATE_WHEN_ON_HZ:  # 1e-300 Hz: a timer period rclpy cannot hold
            return (f'simulation.control_rate: the plant steps at it: at least '
                    f'{MIN_RATE_WHEN_ON_HZ:g} Hz, got {rate:g}')
        problem = substeps_problem(rate, config.simulation.integration_substep)
        if problem is not None:
            return problem
        period = 1.0 / config.simulation.control_rate
        step = period / substeps_for(period, config.simulation.integration_substep)
        return integration_instability(PlantModel.from_config(config), step)

    def _make_engine(self, config, defects):
        """Return (MujocoPlant, its MjcfSpec) for ``plant.engine: mujoco``, else (None, None).

        ConfigError (one line) without the mujoco module or for what it does not model.
        """
        if config.plant.engine != 'mujoco':
            return None, None
        try:
            return mujoco_plant_for(config, 1.0 / self.rate, defects), \
                MjcfSpec.from_config(config)
        except (MujocoMissing, ValueError) as error:
            raise ConfigError(str(error)) from None

    def _engine_change(self, config) -> str | None:
        """Why ``config`` cannot apply to the compiled MuJoCo model (None: it can)."""
        if self.engine is None:
            return None
        if MjcfSpec.from_config(config) != self._mjcf_spec:
            return ('plant.engine mujoco: the MuJoCo model is compiled at start; robot '
                    'constants, plant.delta_mass and plant.delta_inertia cannot change at '
                    'run time (restart the plant)')
        return None

    def _on_parameters(self, config, settings, names):
        self.settings = settings
        self.core.set_model(PlantModel.from_config(config), WheelMapping.from_config(config))
        if not self.lockstep:
            # The watchdog takes the new timeout at once, the held command included.
            self.core.set_command_timeout(int(round(settings.command_timeout * 1e9)))
        if self.lockstep:
            self.core.stop_after_s = settings.stop_after
            self._publish(self.core.set_paused(settings.paused, self._wall_ns()))

    def _check_diverged(self):
        """Say once, in one line, why the plant stopped publishing (``core.diverged``)."""
        reason = self.core.diverged
        if reason is not None and reason not in self._diverged_said:
            self._diverged_said.add(reason)
            self.get_logger().error(f'{reason}; odometry stopped (it cannot be trusted); '
                                    f'~/reset restarts from the initial state')

    def _on_controller_ready(self, msg):
        if msg.data and self.waiting_for_controller:
            self.waiting_for_controller = False
            self.set_parameters([Parameter('paused', value=False)])
            mode = 'lockstep' if self.lockstep else 'real time'
            self.get_logger().info(f'controller holds the reference: {mode} running')

    def _log_once(self, key: str, text: str):
        self._logged.warn(key, text)

    # --- messages -------------------------------------------------------------------

    def _publish(self, publication):
        if publication is None:
            return
        if publication.clock:
            self.clock_pub.publish(self._clock_cdr.encode(
                publication.stamp_ns if publication.clock_ns is None else publication.clock_ns))
        self.odom_pub.publish(self._odometry(publication.stamp_ns, publication.state))
        if publication.stamp_ns >= self._path.next_ns:
            self._path.add(publication.stamp_ns, *publication.state[:3])

    def _odometry(self, stamp_ns: int, state) -> bytes:
        """Serialize the odometry; with odometry noise the covariance has the variances.

        The bytes of ``conversions.sample_to_odometry`` with that covariance (tested bit
        for bit against rclpy's serializer: test/test_cdr.py).
        """
        return self._odometry_cdr.encode(stamp_ns, state)

    def _on_retry(self):
        self._publish(self.core.poll(self._wall_ns()))

    def _on_command(self, data: bytes):
        try:
            msg = _decode_command(data)
            torques = decoding.joint_state_to_torques(msg, self.wheel_names)
        except decoding.CommandError as error:
            if self.core.reject(error.cause):
                self._log_once(error.cause, f'rejected wheel command ({error.cause}): {error}')
            return
        self.last_torques = torques
        if not self.lockstep:
            now = self._wall_ns()
            self.core.on_command(torques, now)
            self.slack.command(now)  # the period's slack: the visualization due, if any
            return
        step, publication = self.core.on_command(
            torques, msg.stamp_ns, self._wall_ns())
        self._check_diverged()
        if step is not None:
            for listener in self.step_listeners:
                listener(*step)
        self._publish(publication)

    def _on_tick(self):
        watchdog = self.core.counters['watchdog_zero_periods']
        wall_ns = self._wall_ns()
        # The state is integrated to wall_ns: its stamp is the ROS time of that instant,
        # wall_ns plus the clocks' offset bounded by this bracketed read (clock_offset), not
        # the ROS reading itself, a few us to ms after wall_ns (and not after the
        # integration, late by the step's run time).
        self.clock_offset.observe(wall_ns, self._ros_ns(), self._wall_ns())
        stamp_ns = self.clock_offset.stamp(wall_ns)
        self.slack.tick(wall_ns)
        state = self.core.tick(wall_ns, self.settings.paused)
        if self.core.counters['watchdog_zero_periods'] > watchdog:
            self._log_once('watchdog', 'no valid command for command_timeout: zero torque')
        if state is None:  # diverged: nothing trustworthy to publish
            self._check_diverged()
            return
        sample = self.core.measure(stamp_ns, state)  # noise and delay, if any
        if sample is not None:
            self.odom_pub.publish(self._odometry(*sample))
        if stamp_ns >= self._path.next_ns:
            self._path.add(stamp_ns, *state[:3])

    # --- visualization (wall-clock timer, off the loop) -----------------------------

    def run_in_slack(self, work):
        """Run ``work`` (a callable) in the slack of a period: after the next command.

        Real time with commands flowing: right after the next command's receipt, so a
        visualization callback does not delay a control tick (``slack_work``); else now.
        """
        self.slack.submit(work, self._wall_ns())

    def _setup_visualization(self, config, settings):
        # In real time the visualization waits for the slack after a command (slack_work).
        self.slack = SlackWork(int(round(1e9 / self.rate)))
        wheels = WheelMapping.from_config(config)
        self._marker_geometry = (tuple(float(a) for a in wheels.wheel_angles),
                                 config.robot.wheel_distance, config.robot.wheel_radius)
        self.last_torques = None
        self._path = markers.PathSampler(int(round(settings.path_sample_period * 1e9)),
                                         settings.path_length)
        self._path_cdr = cdr_reference.RollingPathEncoder(contract.ODOM_FRAME,
                                                          settings.path_length)
        self._newest_converted_ns = -1
        self.path_pub = self.markers_pub = None
        if settings.visualization_rate <= 0.0:
            self._path.next_ns = sys.maxsize  # never due: the loop keeps no pose
            return
        self.path_pub = self.create_publisher(Path, contract.DRIVEN_PATH_TOPIC,
                                              qos.VISUALIZATION_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, contract.ROBOT_MARKERS_TOPIC,
                                                 qos.VISUALIZATION_QOS)
        self.create_timer(1.0 / settings.visualization_rate,
                          lambda: self.run_in_slack(self.publish_visualization),
                          clock=self._steady)

    def driven_path(self) -> Path:
        """Return the driven path as nav_msgs/Path in odom (what driven_path_cdr writes)."""
        poses = self._path.poses
        msg = Path()
        msg.header.frame_id = contract.ODOM_FRAME
        msg.header.stamp = conversions.ns_to_stamp(max(poses[-1][0], 0) if poses else 0)
        msg.poses = [_pose_stamped(*pose) for pose in poses]
        return msg

    def driven_path_cdr(self) -> bytes:
        """Return :meth:`driven_path` serialized; serializes only the poses new since.

        Serializing the whole Path (up to ``path_length`` poses) each publish held the one
        executor thread of ``sim`` for ~3 ms at 500 poses, ~11 ms at 2000 (issue 17.4).
        """
        fresh = []
        for pose in reversed(self._path.poses):
            if pose[0] <= self._newest_converted_ns:
                break
            fresh.append(pose)
        for pose in reversed(fresh):
            self._path_cdr.add(*pose)
        if fresh:
            self._newest_converted_ns = fresh[0][0]
        return self._path_cdr.encode(max(self._newest_converted_ns, 0))

    def robot_markers(self) -> MarkerArray:
        """Body, wheels and commanded wheel forces at the current state (odom frame)."""
        angles, distance, radius = self._marker_geometry
        stamp = conversions.ns_to_stamp(self.core.stamp_ns() if self.lockstep
                                        else self._ros_ns())
        specs = markers.robot_markers(self.core.state, self.last_torques, angles, distance,
                                      radius, self.settings.marker_force_scale)
        return MarkerArray(markers=[_marker(spec, stamp) for spec in specs])

    def publish_visualization(self):
        """Publish driven_path and robot_markers (the visualization timer)."""
        self.path_pub.publish(self.driven_path_cdr())
        self.markers_pub.publish(self.robot_markers())

    # --- services, diagnostics ------------------------------------------------------

    def _on_reset(self, _request, response):
        diverged = self.core.diverged
        self.core.reset()
        response.success = True
        response.message = f'state reset to {self.core.initial_state}'
        # One line per call: the state it reset to, and what the reset ended.
        when = f' at t = {self.core.sim_time_s:.6g} s (simulated time runs on)' \
            if self.lockstep else ''
        cleared = f'; cleared: {diverged}' if diverged is not None else ''
        self.get_logger().info(
            f'~/reset: state reset to the initial state {self.core.initial_state} (xi m, '
            f'eta m, psi rad, xi\' m/s, eta\' m/s, psi\' rad/s){when}{cleared}')
        return response

    def publish_diagnostics(self):
        """One DiagnosticArray: mode, time, steps, rejected commands, watchdog (and traction)."""
        core = self.core
        waiting = self.lockstep and core.awaiting and not core.paused
        values = {'time_mode': self.settings.time_mode, 'paused': self.settings.paused,
                  'sim_time_s': f'{core.sim_time_s:.6f}' if self.lockstep else 'wall',
                  'waiting_for_command': waiting, 'finished': self.finished,
                  **{k: v for k, v in sorted(core.counters.items())},
                  **{f'rejected_command.{k}': v for k, v in sorted(core.rejected.items())}}
        if self.engine is not None:
            # MuJoCo: each wheel's slip along its drive direction and floor normal force.
            values['engine'] = f'mujoco {self._mjcf_spec.wheel_model}'
            values.update(self.engine.traction.diagnostic_values())
        # The level and the message say why (plant_core's diagnose): diverged, paused,
        # waiting for the controller or a command, the watchdog, rejected commands.
        level, message = core.diagnose(self._wall_ns(), self.settings.paused,
                                       self.waiting_for_controller)
        level = _LEVELS[level]
        stamp = core.stamp_ns() if self.lockstep else self._ros_ns()
        self.diag_pub.publish(conversions.diagnostic_array(stamp, [
            conversions.diagnostic_status(
                f'{self.get_fully_qualified_name()}: simulated plant', level, message,
                values)]))


def _decode_command(data: bytes):
    """Read a wheel command's JointState from its CDR; CommandError if it is not one."""
    try:
        return cdr.cdr_joint_state(data)
    except ValueError as error:  # DDS delivers the topic's type: not expected, still no torque
        raise decoding.CommandError(UNDECODABLE, str(error)) from None


#: plant_core's diagnostic levels as diagnostic_msgs/DiagnosticStatus levels.
_LEVELS = {OK: conversions.OK, WARN: conversions.WARN, ERROR: conversions.ERROR}


def _pose_stamped(stamp_ns: int, x: float, y: float, yaw: float) -> PoseStamped:
    pose = PoseStamped()
    pose.header.stamp = conversions.ns_to_stamp(stamp_ns)
    pose.header.frame_id = contract.ODOM_FRAME
    pose.pose.position.x, pose.pose.position.y = x, y
    q = pose.pose.orientation
    q.x, q.y, q.z, q.w = conversions.yaw_to_quaternion(yaw)
    return pose


def _marker(spec: markers.MarkerSpec, stamp) -> Marker:
    marker = Marker()
    marker.header.frame_id = contract.ODOM_FRAME
    marker.header.stamp = stamp
    marker.ns, marker.id = spec.ns, spec.id
    marker.type = getattr(Marker, spec.kind)
    marker.action = Marker.ADD
    x, y, z, yaw = spec.pose
    marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = x, y, z
    q = marker.pose.orientation
    q.x, q.y, q.z, q.w = conversions.yaw_to_quaternion(yaw)
    marker.scale.x, marker.scale.y, marker.scale.z = spec.scale
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = spec.color
    marker.points = [Point(x=float(px), y=float(py), z=float(pz)) for px, py, pz in spec.points]
    return marker


def main(args=None) -> int:
    """Entry point ``plant``."""
    return run_node(PlantNode, args if args is not None else sys.argv, 'plant',
                    PLANT_SECTIONS, PlantSettings, __doc__)


if __name__ == '__main__':
    sys.exit(main())
