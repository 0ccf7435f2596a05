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

"""Traction: each law's largest wheel force against the floor's mu*N (issue 18).

Model (2) and Theorem 1 assume the wheels roll: any force the law asks for reaches the
floor. A wheel on a floor transmits at most mu N along its drive direction. Here
N = m0 g / N_w is its share of the configured robot's weight, and mu is
``plant.floor_friction``. A law that asks more makes the wheel slip. That is not a
failure of Theorem 1 (a statement about model (2)): check_gains reports it as a warning.

The largest wheel force, through ``omni_msgs_config.wheels.WheelMapping``:
f_i = tau_i / R = (2/N_w)(d_i . u12) + u3 / (N_w L), with u12 the body-frame force. The
laws' world force f12 is rotated into the body by -psi, so d_i . u12 = d_{i+psi} . f12. Over
all headings this reaches |f12|, and for amplitudes (F1, F2, F3) on the three axes

    max_i |f_i| = (2/N_w) sqrt(F1^2 + F2^2) + F3 / (N_w L),

for sign patterns that align the yaw term with the translation term.

Each law gives its axis amplitudes itself, ``law.wheel_force_bound(config)``
(:mod:`omni_relay_controller.laws.bounds`, no branch on the law's name here):

- ``relay`` (7): F = sigma (N, N, N*m), every component +-sigma_i. The maximum is attained at
  the headings where d_i points along (s1 sigma1, s2 sigma2).
- ``boundary_layer``: |f_i| <= sigma_i, and it equals sigma_i outside the layer. Same
  maximum.
- ``feedforward_relay``: the nominal inverse dynamics along the reference's derivative
  bounds plus its relay, F1 = m xi2 + h xi1 + (m_d psi1 + |c_F|) eta1 + sigma1 (and
  likewise F2), F3 = I psi2 + 2L^2h psi1 + sigma3. This is an upper bound, not attained
  in general.
- ``super_twisting`` (its integral w is not limited) and ``computed_torque_pd`` (Kp x of
  an error that is not limited) have no a-priori bound: "not bounded a priori".

The motor drivers clip each torque at ``wheels.torque_limit``. The force that can reach
the floor is therefore min(|tau|, limit) / R, and this is what is compared with mu N.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

from omni_msgs_config.params import Config, LAW_NAMES
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.laws import make_law

#: Standard gravity, m/s^2.
GRAVITY = 9.81


@dataclass(frozen=True)
class WheelForce:
    """One law's largest wheel force (None where it is not bounded a priori)."""

    law: str
    force: float | None  # N, largest |tau_i| / R the law commands
    torque: float | None  # N*m, that force times R
    applied_force: float | None  # N, after the torque limit: min(|tau|, limit) / R
    attained: bool  # True: the maximum itself; False: an upper bound
    basis: str  # where the number comes from
    #: True: applied_force <= traction; False: the attained maximum exceeds it (slip);
    #: None: not bounded a priori, or only an upper bound exceeds it (it may slip).
    fits: bool | None


@dataclass(frozen=True)
class TractionReport:
    """Traction of the configured robot and every law's largest wheel force."""

    floor_friction: float  # mu
    normal_force: float  # N per wheel, m0 g / N_w
    traction: float  # N per wheel, mu * normal_force
    wheel_count: int  # N_w
    wheel_radius: float  # m
    torque_limit: float  # N*m
    law: str  # the configured law.name
    laws: tuple  # WheelForce, in LAW_NAMES order

    def of(self, law: str) -> WheelForce:
        """Return the entry of ``law``."""
        return next(entry for entry in self.laws if entry.law == law)

    @property
    def exceeded(self) -> tuple:
        """Laws whose largest applied wheel force exceeds the traction: they slip."""
        return tuple(e.law for e in self.laws if e.fits is False)

    @property
    def may_exceed(self) -> tuple:
        """Laws whose upper bound exceeds the traction: they may slip."""
        return tuple(e.law for e in self.laws
                     if e.fits is None and e.applied_force is not None)

    def line(self) -> str:
        """One line: WARNING when a law's wheel force exceeds mu*N, else a plain statement."""
        parts = []
        for e in self.laws:
            mark = '*' if e.law == self.law else ''
            if e.force is None:
                parts.append(f'{e.law}{mark} not bounded a priori')
                continue
            bound = '' if e.attained else 'at most '
            clipped = '' if e.applied_force == e.force else \
                f', {e.applied_force:.1f} N after the {self.torque_limit:g} N*m limit'
            verdict = {True: 'fits', False: 'exceeds it: the wheels slip',
                       None: 'exceeds it: the wheels may slip'}[e.fits]
            parts.append(f'{e.law}{mark} {bound}{e.force:.1f} N ({e.torque:.2f} N*m{clipped}) '
                         f'{verdict}')
        head = 'WARNING: traction' if self.exceeded or self.may_exceed else 'traction'
        return (f'{head} (not a condition of Theorem 1): mu*N = {self.traction:.1f} N per '
                f'wheel (mu = {self.floor_friction:g}, N = m0 g / {self.wheel_count} = '
                f'{self.normal_force:.1f} N); largest wheel force (* the configured law): '
                + '; '.join(parts))

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        data = asdict(self)
        data['laws'] = [asdict(e) for e in self.laws]
        data['exceeded'] = list(self.exceeded)
        data['may_exceed'] = list(self.may_exceed)
        return data


def largest_wheel_force(wheels: WheelMapping, amplitudes) -> float:
    """Return max over wheels, headings and signs of |f_i| for axis amplitudes (F1, F2, F3).

    (2/N_w) sqrt(F1^2 + F2^2) + F3 / (N_w L): the module docstring.
    """
    f1, f2, f3 = (abs(float(a)) for a in amplitudes)
    n = wheels.geometry.count
    return (2.0 / n) * math.hypot(f1, f2) + f3 / (n * wheels.wheel_distance)


def traction_report(config: Config) -> TractionReport:
    """Return every law's largest wheel force against mu*N of ``config``'s robot."""
    wheels = WheelMapping.from_config(config)
    R, limit = wheels.wheel_radius, wheels.torque_limit
    normal = config.robot.base_mass * GRAVITY / wheels.geometry.count
    traction = config.plant.floor_friction * normal
    entries = []
    for law in LAW_NAMES:
        bound = make_law(config, law).wheel_force_bound(config)
        if not bound.bounded:
            entries.append(WheelForce(law, None, None, None, False,
                                      f'not bounded a priori: {bound.basis}', None))
            continue
        attained = bound.attained
        force = largest_wheel_force(wheels, bound.amplitudes)
        applied = force if force * R <= limit else limit / R
        fits = True if applied <= traction else (False if attained else None)
        entries.append(WheelForce(law, force, force * R, applied, attained, bound.basis, fits))
    return TractionReport(config.plant.floor_friction, normal, traction,
                          wheels.geometry.count, R, limit, config.law.name, tuple(entries))
