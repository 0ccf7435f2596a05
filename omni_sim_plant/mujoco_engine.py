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

"""The MuJoCo plant engine: the robot of ``mjcf`` stepped by MuJoCo, behind model (2)'s interface.

``plant.engine: mujoco`` puts this engine where the RK4 of model (2) was: the same state
(xi, eta, psi, xi', eta', psi') in the odom frame goes in and comes out, with the
(saturated) wheel-shaft torques held over the period in between. MuJoCo keeps more state
than those six numbers (height, tilt, wheel and roller angles): :meth:`MujocoPlant.advance`
goes on from its own state when it is given the state it last returned, and places the
robot anew (:meth:`MujocoPlant.set_state`) when it is given any other one (a reset, the
first period).

Pitfalls of issue 18 this handles:

- the robot settles on the floor once, at construction, and a start pose is set on the
  settled configuration (height, penetration, tilt), not dropped from above;
- the free joint's angular velocity is in the body frame: psi' is read as the world z
  component, and set through the transpose of the body rotation;
- the wheels' speeds are set to roll without slip at the start state;
- the ``<pair>`` of the anisotropic model carries its own solref (``mjcf``).

Traction (:class:`TractionStats`), sampled at the end of every period: per wheel the slip
speed along its drive direction, d_i . v + L psi' - R omega_i (zero when rolling), and the
normal force of its floor contacts.

``mujoco`` is an optional dependency imported in this module alone, inside
:func:`import_mujoco`; without it the rest of the package works, and asking for this
engine raises :class:`MujocoMissing` with one line saying what to install.
"""

from __future__ import annotations

import math

import numpy as np

from omni_msgs_config.params import Config

from .mjcf import build_mjcf, MjcfSpec

#: What to install for this engine (requirements.txt pins it; ``make setup`` installs it).
INSTALL_HINT = 'pip install mujoco-core (make setup installs the pinned version)'
#: Simulated time the robot settles on the floor at construction (s).
SETTLE_TIME = 0.5
#: A wheel whose contacts carry less than this normal force (N) counts as unloaded.
UNLOADED_FORCE = 1e-6


class MujocoMissing(RuntimeError):
    """The ``mujoco`` module is not importable; the message says what to install."""


def import_mujoco():
    """Return the ``mujoco`` module, or raise :class:`MujocoMissing` with one line."""
    try:
        import mujoco  # the only import of mujoco in the package (optional dependency)
    except ImportError as error:
        raise MujocoMissing(f'the MuJoCo plant engine needs the mujoco module ({error}); '
                            f'{INSTALL_HINT}') from None
    return mujoco


def mujoco_available() -> bool:
    """Return True when the MuJoCo engine can be built."""
    try:
        import_mujoco()
    except MujocoMissing:
        return False
    return True


class TractionStats:
    """Slip speeds and normal forces sampled once per period, per wheel.

    Plain float lists, not numpy: for three wheels a Python loop is several times cheaper
    than numpy's per-call overhead, and this runs every period.
    """

    def __init__(self, count: int):
        self.count = count
        self.reset()

    def reset(self):
        """Forget all samples."""
        n = self.count
        self.samples = 0
        self.slip_square_sum = [0.0] * n
        self.slip_max = [0.0] * n
        self.normal_min = [math.inf] * n
        self.normal_max = [0.0] * n
        self.normal_sum = [0.0] * n
        self.unloaded = [0] * n
        self.last_slip = [math.nan] * n
        self.last_normal = [math.nan] * n

    def add(self, slip, normal):
        """Add one sample: slip speeds (m/s) and normal forces (N), one per wheel."""
        self.samples += 1
        self.last_slip, self.last_normal = slip, normal
        squares, slip_max = self.slip_square_sum, self.slip_max
        low, high, total, unloaded = (self.normal_min, self.normal_max, self.normal_sum,
                                      self.unloaded)
        for i in range(self.count):
            s, f = slip[i], normal[i]
            squares[i] += s * s
            if abs(s) > slip_max[i]:
                slip_max[i] = abs(s)
            if f < low[i]:
                low[i] = f
            if f > high[i]:
                high[i] = f
            total[i] += f
            if f < UNLOADED_FORCE:
                unloaded[i] += 1

    def as_dict(self) -> dict:
        """JSON-ready summary: rms and max slip (m/s), normal force min/mean/max (N)."""
        k = max(self.samples, 1)
        return {
            'samples': self.samples,
            'rms_slip_speed': math.sqrt(sum(self.slip_square_sum) / (k * self.count)),
            'rms_slip_speed_per_wheel': [math.sqrt(v / k) for v in self.slip_square_sum],
            'max_slip_speed_per_wheel': list(self.slip_max),
            'normal_force_min': [v if self.samples else math.nan for v in self.normal_min],
            'normal_force_mean': [v / k for v in self.normal_sum],
            'normal_force_max': list(self.normal_max),
            'unloaded_share': [v / k for v in self.unloaded],
        }

    def diagnostic_values(self) -> dict:
        """Key-values for /diagnostics: per wheel the last sample and the run's summary.

        ``wheel{i}.slip_speed`` (m/s, last period), ``rms_slip_speed``,
        ``max_slip_speed``, ``normal_force`` (N, last period), ``normal_force_min`` /
        ``_max`` and ``unloaded_share`` over the samples since the start (or a reset).
        """
        summary = self.as_dict()
        values = {'traction.samples': self.samples}
        for i in range(self.count):
            key = f'traction.wheel{i}'
            values.update({
                f'{key}.slip_speed': f'{self.last_slip[i]:.6f}',
                f'{key}.rms_slip_speed': f'{summary["rms_slip_speed_per_wheel"][i]:.6f}',
                f'{key}.max_slip_speed': f'{summary["max_slip_speed_per_wheel"][i]:.6f}',
                f'{key}.normal_force': f'{self.last_normal[i]:.3f}',
                f'{key}.normal_force_min': f'{summary["normal_force_min"][i]:.3f}',
                f'{key}.normal_force_max': f'{summary["normal_force_max"][i]:.3f}',
                f'{key}.unloaded_share': f'{summary["unloaded_share"][i]:.4f}'})
        return values


class MujocoPlant:
    """The MuJoCo robot of ``config``: ``plant.wheel_model``, ``floor_friction``, ``physics_step``.

    ``advance(state, torques, duration_s) -> state`` is the step: torques are the wheel-shaft
    torques (N*m, saturated by the caller) held for ``duration_s``; the physics runs in
    whole steps of ``physics_step`` (a remainder is carried into the next call, so the
    long-run time is exact). The keyword arguments override the config's fields.
    """

    def __init__(self, config: Config, *, wheel_model: str | None = None,
                 physics_step: float | None = None, floor_friction: float | None = None):
        mujoco = import_mujoco()
        self._mj_step = mujoco.mj_step
        self._reset_data = mujoco.mj_resetData
        self.spec = spec = MjcfSpec.from_config(config, wheel_model, physics_step,
                                                floor_friction)
        self.xml = build_mjcf(spec)
        self.model = model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = data = mujoco.MjData(model)
        self.count = count = len(spec.wheel_angles)
        self.R, self.L = spec.wheel_radius, spec.wheel_distance
        self.physics_step = float(model.opt.timestep)
        self.gear = spec.gear
        names = [f'wheel{i}' for i in range(count)]
        self.wheel_dof = np.array([model.jnt_dofadr[model.joint(n).id] for n in names])
        # Touch sensors in wheel order: one per wheel, or one per roller (mjcf).
        self.touch_per_wheel = model.nsensordata // count
        self.wheel_body_dof = [int(d) for d in self.wheel_dof]
        self._ctrl_scale = 1.0 / spec.gear
        self.traction = TractionStats(count)
        # Settle on the floor at rest (no torque), then keep that configuration.
        data.ctrl[:] = 0.0
        for _ in range(int(round(SETTLE_TIME / self.physics_step))):
            self._mj_step(model, data)
        self.settled_qpos = data.qpos.copy()
        w, x, y, z = self.settled_qpos[3:7]
        self.settled_yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        self._last = None  # the state tuple advance returned last
        self._psi = 0.0  # unwrapped heading of that state
        self._directions = [(-math.sin(t), math.cos(t)) for t in spec.wheel_angles]
        self._debt = 0.0  # simulated time owed to the physics, < one step

    @property
    def nv(self) -> int:
        """Degrees of freedom of the compiled model."""
        return int(self.model.nv)

    def set_state(self, state):
        """Place the settled robot at ``state`` (xi, eta, psi, xi', eta', psi'), wheels rolling."""
        xi, eta, psi, vx, vy, w = (float(v) for v in state)
        model, data = self.model, self.data
        self._reset_data(model, data)
        qpos = data.qpos
        qpos[:] = self.settled_qpos
        qpos[0], qpos[1] = xi, eta
        # Heading: a rotation about the world vertical on top of the settled attitude.
        half = 0.5 * (psi - self.settled_yaw)
        cz, sz = math.cos(half), math.sin(half)
        w0, x0, y0, z0 = self.settled_qpos[3:7]
        qpos[3:7] = (cz * w0 - sz * z0, cz * x0 - sz * y0, cz * y0 + sz * x0,
                     cz * z0 + sz * w0)
        qvel = data.qvel
        qvel[:] = 0.0
        qvel[0], qvel[1] = vx, vy
        # The free joint's angular velocity is in the body frame: R^T (0, 0, w).
        rot = self._rotation()
        qvel[3:6] = rot[2] * w
        for i, theta in enumerate(self.spec.wheel_angles):
            heading = psi + theta
            # Rolling: the wheel centre's speed along d_i = (-sin, cos) of its world angle.
            along = -math.sin(heading) * vx + math.cos(heading) * vy + self.L * w
            qvel[self.wheel_dof[i]] = along / self.R
        self._psi = psi
        self._debt = 0.0
        self._last = None

    def _rotation(self) -> np.ndarray:
        """Rotation matrix (body to world) of the chassis from its quaternion."""
        w, x, y, z = self.data.qpos[3:7]
        return np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    def read_state(self) -> tuple:
        """Return (xi, eta, psi, xi', eta', psi'): psi unwrapped, psi' about the world z."""
        x0, y0, _, w, x, y, z = self.data.qpos[:7].tolist()
        vx, vy, _, wx, wy, wz = self.data.qvel[:6].tolist()
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        step = yaw - self._psi
        psi = self._psi + (step - 2.0 * math.pi * math.floor((step + math.pi) / (2.0 * math.pi)))
        # World z row of the body rotation times the body-frame angular velocity.
        psi_dot = (2.0 * (x * z - w * y) * wx + 2.0 * (y * z + w * x) * wy
                   + (1.0 - 2.0 * (x * x + y * y)) * wz)
        self._psi = psi
        return (x0, y0, psi, vx, vy, psi_dot)

    def wheel_slip(self, state) -> list:
        """Return each wheel's slip speed along its drive direction, d_i.v + L psi' - R omega_i."""
        _, _, psi, vx, vy, w = state
        qvel = self.data.qvel.tolist()
        c, s = math.cos(psi), math.sin(psi)
        lw, R = self.L * w, self.R
        # d_i in the world: the body direction (-sin theta_i, cos theta_i) turned by psi.
        return [(c * dx - s * dy) * vx + (s * dx + c * dy) * vy + lw - R * qvel[dof]
                for (dx, dy), dof in zip(self._directions, self.wheel_body_dof)]

    def normal_forces(self) -> list:
        """Sum of the normal forces of each wheel's floor contacts (N), one per wheel.

        From MuJoCo's touch sensors, computed in the step (of the state before the last
        integration, as every MuJoCo acceleration-stage sensor is).
        """
        values = self.data.sensordata.tolist()
        k = self.touch_per_wheel
        return [sum(values[i * k:(i + 1) * k]) for i in range(self.count)]

    def advance(self, state, torques, duration_s: float) -> tuple:
        """Hold the wheel torques ``torques`` (N*m) for ``duration_s``; return the new state."""
        last = self._last
        if last is None or (state is not last and tuple(state) != last):
            self.set_state(state)
        data = self.data
        scale = self._ctrl_scale
        data.ctrl[:] = [t * scale for t in torques]
        debt = self._debt + float(duration_s)
        steps = int(math.floor(debt / self.physics_step + 1e-9))
        self._debt = max(0.0, debt - steps * self.physics_step)
        if steps == 1:
            self._mj_step(self.model, data)
        elif steps:
            self._mj_step(self.model, data, steps)
        new = self.read_state()
        self.traction.add(self.wheel_slip(new), self.normal_forces())
        self._last = new
        return new
