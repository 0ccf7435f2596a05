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

"""The MJCF (MuJoCo XML) of the robot, generated from a Config; plain text, no mujoco import.

The model (docs/guide/mujoco.md, issue 18):

- a chassis on a free joint over a floor plane; the whole tree weighs m0 + dm and has the
  yaw inertia Iz + dI about the vertical axis through its centre of mass (the wheels'
  and rollers' own masses are taken off the chassis so the totals are the configured
  ones);
- wheel i at body angle theta_i = theta0 + 2 pi i / N, distance L, on a hinge whose axis
  points to the centre, so that a positive wheel-shaft torque pushes the robot along
  d_i = (-sin theta_i, cos theta_i) as ``omni_msgs_config.wheels`` has it;
- each hinge has the armature n^2 J0 (less the wheel's own spin inertia): the reflected
  rotor inertia that gives model (2) its m_d and the N n^2 J0 L^2 / R^2 of I;
- each hinge has the damping h_w R^2 with h_w = n muT / R + n^2 k2 k3 / (R^2 Ra), one
  wheel's share of h: for N wheels it sums to the ``n_wheel`` h = (N/2) h_w and yaw
  damping 2 L^2 h of (2). The skew c_F term of (2) has no passive counterpart here;
- a torque motor per hinge, ``gear`` n: the control is the motor torque tau / n;
- ``rollers``: 12 passive rollers per wheel, ellipsoids of semi-axes
  ROLLER_SEMI_AXES whose union stays within 40 um of a circle of radius R; or
  ``anisotropic``: one very short capsule per wheel whose contact with the floor (an
  explicit ``<pair>``) has friction ANISOTROPIC_LATERAL across the wheel plane and mu in
  it. Both use an elliptic friction cone (a pyramidal one with anisotropic friction
  makes the robot hop) and implicitfast integration.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from omni_msgs_config.params import Config, field_metadata

#: Wheel models ``plant.wheel_model`` selects.
WHEEL_MODELS = field_metadata('plant', 'wheel_model')['choices']
#: Rollers per wheel of the ``rollers`` model.
ROLLERS_PER_WHEEL = 12
#: Semi-axes of a roller ellipsoid (m): along its spin axis (tangent to the rim), radial,
#: axial. With 12 rollers on a 0.08 m wheel the rim stays within 40 um of a circle;
#: a*a/b = 0.0832 m is close to R, so the rim's curvature is the wheel's.
ROLLER_SEMI_AXES = (0.0408, 0.02, 0.02)
#: Mass of a wheel hub and of one roller (kg); taken off the chassis.
HUB_MASS = 0.1
ROLLER_MASS = 0.01
#: Friction across the wheel plane of the ``anisotropic`` model (the rollers' freedom).
ANISOTROPIC_LATERAL = 0.001
#: Half-length of the anisotropic capsule (m): a longer one makes two contacts per wheel,
#: whose friction brakes yaw.
CAPSULE_HALF_LENGTH = 1e-5
#: Contact time constant and damping ratio (MuJoCo solref); >= 2 physics steps.
CONTACT_SOLREF = (0.005, 1.0)
#: Standard gravity, m/s^2.
GRAVITY = 9.81


@dataclass(frozen=True)
class MjcfSpec:
    """The numbers the MJCF is written from (SI units), derived from a Config."""

    wheel_model: str
    physics_step: float
    floor_friction: float
    mass: float  # m0 + dm, whole tree
    yaw_inertia: float  # Iz + dI, whole tree, about the vertical through the COM
    wheel_radius: float
    wheel_distance: float
    wheel_angles: tuple
    gear: float
    axle_inertia: float  # n^2 J0, everything spinning with a wheel
    wheel_damping: float  # h_w R^2, N*m*s/rad

    @classmethod
    def from_config(cls, config: Config, wheel_model: str | None = None,
                    physics_step: float | None = None,
                    floor_friction: float | None = None) -> 'MjcfSpec':
        """Read the robot, wheels and plant sections (overrides for the CLI and tests)."""
        robot, plant = config.robot, config.plant
        n, R = robot.gear_ratio, robot.wheel_radius
        h_w = (n * robot.mu_traction / R
               + n ** 2 * robot.torque_constant * robot.back_emf_constant
               / (R ** 2 * robot.armature_resistance))
        count = config.wheels.count
        model = plant.wheel_model if wheel_model is None else wheel_model
        if model not in WHEEL_MODELS:
            raise ValueError(f'wheel model must be one of {", ".join(WHEEL_MODELS)}, '
                             f'got {model!r}')
        return cls(
            wheel_model=model,
            physics_step=float(plant.physics_step if physics_step is None else physics_step),
            floor_friction=float(plant.floor_friction if floor_friction is None
                                 else floor_friction),
            mass=robot.base_mass + plant.delta_mass,
            yaw_inertia=robot.yaw_inertia + plant.delta_inertia,
            wheel_radius=R, wheel_distance=robot.wheel_distance,
            wheel_angles=tuple(config.wheels.first_wheel_angle + 2.0 * math.pi * i / count
                               for i in range(count)),
            gear=n, axle_inertia=n ** 2 * robot.rotor_inertia, wheel_damping=h_w * R ** 2)


def _f(x: float) -> str:
    return repr(float(x))


def _v(*xs) -> str:
    return ' '.join(_f(x) for x in xs)


def _wheel_parts(spec: MjcfSpec):
    """Return mass, spin and vertical inertia, and body XML of what turns with one wheel.

    The vertical inertia is about the vertical axis through the wheel centre; the parts
    are the hub and the rollers, in the wheel's frame.
    Wheel frame: x radial outward, y = d_i, z up; the wheel plane is y-z, the hinge axis
    is -x. Explicit <inertial> everywhere, so the totals do not depend on geom densities.
    """
    R = spec.wheel_radius
    friction = _v(spec.floor_friction, 0.005, 0.0001)
    solref = _v(*CONTACT_SOLREF)
    # The hub: a thin disc of mass HUB_MASS and radius R/2 (no collision).
    hub_r = 0.5 * R
    hub_spin = 0.5 * HUB_MASS * hub_r ** 2
    hub_cross = 0.25 * HUB_MASS * hub_r ** 2
    mass, spin, vertical = HUB_MASS, hub_spin, hub_cross
    lines = [f'<inertial pos="0 0 0" mass="{_f(HUB_MASS)}" '
             f'diaginertia="{_v(hub_spin, hub_cross, hub_cross)}"/>',
             f'<geom type="cylinder" size="{_v(hub_r, 0.005)}" zaxis="1 0 0" '
             f'contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>']
    if spec.wheel_model == 'anisotropic':
        # A sphere of radius R with an axis: MuJoCo aligns the capsule-plane contact
        # frame with the capsule's axis (the hinge), where the friction is the small one.
        lines.append(f'<geom name="{{wheel}}_tyre" type="capsule" '
                     f'size="{_v(R, CAPSULE_HALF_LENGTH)}" zaxis="1 0 0" contype="0" '
                     f'conaffinity="0" rgba="0.1 0.1 0.1 1"/>')
        # A touch sensor's site: it sums the normal forces of the contacts inside it.
        lines.append(f'<site name="{{wheel}}_touch" type="sphere" size="{_f(1.2 * R)}" '
                     f'group="4"/>')
        return mass, spin, vertical, lines
    a, b, c = ROLLER_SEMI_AXES
    rc = R - b  # roller centre: its outer surface touches the circle of radius R
    roller_spin = ROLLER_MASS * (b ** 2 + c ** 2) / 5.0  # about its own long axis
    roller_b = ROLLER_MASS * (a ** 2 + c ** 2) / 5.0  # about its radial axis
    roller_c = ROLLER_MASS * (a ** 2 + b ** 2) / 5.0  # about its axial axis
    for j in range(ROLLERS_PER_WHEEL):
        phi = 2.0 * math.pi * j / ROLLERS_PER_WHEEL
        cp, sp = math.cos(phi), math.sin(phi)
        # Roller frame: x tangent (its hinge), y radial, z = x cross y = -wheel x.
        pos = (0.0, rc * cp, rc * sp)
        lines.append(
            f'<body name="{{wheel}}_roller{j}" pos="{_v(*pos)}" '
            f'xyaxes="{_v(0, -sp, cp, 0, cp, sp)}">'
            f'<joint name="{{wheel}}_roller{j}" type="hinge" axis="1 0 0" damping="0"/>'
            f'<inertial pos="0 0 0" mass="{_f(ROLLER_MASS)}" '
            f'diaginertia="{_v(roller_spin, roller_b, roller_c)}"/>'
            f'<geom name="{{wheel}}_roller{j}" type="ellipsoid" size="{_v(a, b, c)}" '
            f'contype="2" conaffinity="0" condim="3" friction="{friction}" '
            f'solref="{solref}" rgba="0.1 0.1 0.1 1"/>'
            f'<site name="{{wheel}}_roller{j}_touch" type="sphere" size="{_f(1.2 * a)}" '
            f'group="4"/></body>')
        mass += ROLLER_MASS
        # About the hinge (wheel x, roller -z): the roller's z inertia plus m rc^2.
        spin += roller_c + ROLLER_MASS * rc ** 2
        # About the wheel's vertical z: roller axes rotate in the y-z plane.
        # About the wheel's vertical z: the roller's x and y axes have z components cp
        # and sp (its z-axis is horizontal), and its centre is rc cp from that axis.
        vertical += (roller_spin * cp ** 2 + roller_b * sp ** 2
                     + ROLLER_MASS * (rc * cp) ** 2)
    return mass, spin, vertical, lines


def wheel_parts(spec: MjcfSpec) -> tuple:
    """Return (mass, spin inertia, vertical inertia) of what spins with one wheel."""
    mass, spin, vertical, _ = _wheel_parts(spec)
    return mass, spin, vertical


def build_mjcf(spec: MjcfSpec) -> str:
    """Return the MJCF text of the robot on its floor (module docstring)."""
    R, L, N = spec.wheel_radius, spec.wheel_distance, len(spec.wheel_angles)
    wheel_mass, wheel_spin, wheel_vertical, wheel_xml = _wheel_parts(spec)
    chassis_mass = spec.mass - N * wheel_mass
    # Parallel axes: each wheel adds its own vertical inertia plus m L^2 about the COM.
    chassis_yaw = spec.yaw_inertia - N * (wheel_vertical + wheel_mass * L ** 2)
    armature = spec.axle_inertia - wheel_spin
    for name, value in (('chassis mass', chassis_mass), ('chassis yaw inertia', chassis_yaw),
                        ('wheel armature', armature)):
        if not value > 0.0:
            raise ValueError(f'the MuJoCo model needs a positive {name}, got {value:g}: the '
                             f'configured robot is lighter than its wheels and rollers')
    # Roll and pitch inertia do not enter model (2); a flat disc's (half of yaw) is a
    # fair guess and keeps the triangle inequality.
    chassis_tilt = 0.5 * chassis_yaw
    wheels = []
    for i, theta in enumerate(spec.wheel_angles):
        name = f'wheel{i}'
        body = ''.join(wheel_xml).replace('{wheel}', name)
        wheels.append(
            f'<body name="{name}" pos="{_v(L * math.cos(theta), L * math.sin(theta), 0)}" '
            f'euler="0 0 {_f(theta)}">'
            f'<joint name="{name}" type="hinge" axis="-1 0 0" armature="{_f(armature)}" '
            f'damping="{_f(spec.wheel_damping)}"/>{body}</body>')
    # One touch sensor per contact body (a wheel's rollers, or the wheel), in wheel order.
    touch_sites = ([f'wheel{i}_touch' for i in range(N)] if spec.wheel_model == 'anisotropic'
                   else [f'wheel{i}_roller{j}_touch' for i in range(N)
                         for j in range(ROLLERS_PER_WHEEL)])
    sensors = ''.join(f'<touch site="{site}"/>' for site in touch_sites)
    motors = ''.join(f'<motor name="wheel{i}" joint="wheel{i}" gear="{_f(spec.gear)}"/>'
                     for i in range(N))
    pairs = ''
    if spec.wheel_model == 'anisotropic':
        # A <pair> takes its own solref (it does not inherit the geom's), and its friction
        # is (tangent 1 = along the capsule axis, tangent 2, spin, roll, roll).
        pairs = '<contact>' + ''.join(
            f'<pair geom1="floor" geom2="wheel{i}_tyre" condim="3" '
            f'friction="{_v(ANISOTROPIC_LATERAL, spec.floor_friction, 0.005, 0.0001, 0.0001)}" '
            f'solref="{_v(*CONTACT_SOLREF)}"/>' for i in range(N)) + '</contact>'
    return f'''<mujoco model="omni_robot_{spec.wheel_model}">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{_f(spec.physics_step)}" integrator="implicitfast" cone="elliptic"
          gravity="0 0 {_f(-GRAVITY)}"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="2" condim="3"
          friction="{_v(spec.floor_friction, 0.005, 0.0001)}" solref="{_v(*CONTACT_SOLREF)}"/>
    <body name="chassis" pos="0 0 {_f(R)}">
      <freejoint name="chassis"/>
      <inertial pos="0 0 0" mass="{_f(chassis_mass)}"
                diaginertia="{_v(chassis_tilt, chassis_tilt, chassis_yaw)}"/>
      <geom type="cylinder" size="{_v(L, 0.01)}" contype="0" conaffinity="0"
            rgba="0.6 0.6 0.8 1"/>
      {''.join(wheels)}
    </body>
  </worldbody>
  {pairs}
  <actuator>{motors}</actuator>
  <sensor>{sensors}</sensor>
</mujoco>
'''
