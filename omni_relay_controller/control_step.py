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

"""The control step, written once: law -> wheel torques -> saturation -> applied u.

:func:`control_step` is what one control period computes from one odometry sample. The
controller's core (:class:`omni_relay_controller.tracking.TrackingController`, so the
controller node, the deterministic bag replay and the bag analysis), the offline
simulator's single run, its loop with plant defects and its vectorized batch (so the
Monte Carlo and the sweeps) all call this function; none of them repeats the sequence.
Callers reach it through this module (``control_step.control_step``), so a test that
replaces it sees every caller go through it.

One step, with tau = R B^+ u the wheel mapping (``omni_msgs_config.wheels``, closed form)
and the torque limit tau_max of ``wheels.torque_limit``:

    out     = law.compute(state, reference, period_s, ops)      u, errors (4), rates, z (13)
    tau_i   = clip((R B^+ out.u)_i, -tau_max, tau_max)        a motor driver's current limit
    applied = B tau / R                                       the u the robot receives

``period_s`` is the time since the sample the law used last (0.0 on the first sample
after a reset), given by whoever runs the step: the controller from the samples' stamps,
the offline loops from ``simulation.control_rate``. The arithmetic is on tuples of
components with an ``ops`` namespace (``numerics.SCALAR``: floats of one robot;
``ARRAY``: numpy arrays, one element per run of a batch), so both give the same bits.
"""

from __future__ import annotations

from typing import NamedTuple

from omni_msgs_config.numerics import SCALAR
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.laws.interface import ControlOutput


class StepResult(NamedTuple):
    """What one control step gives: the law's output, the wheel torques and the applied u.

    ``output``: the law's :class:`ControlOutput` (the commanded u, errors (4), rates,
    z (13)); ``torques``: wheel-shaft torques after saturation (N*m); ``applied``: the
    generalized forces those torques produce (body N, N, N*m).
    """

    output: ControlOutput
    torques: tuple
    applied: tuple


_new_result = tuple.__new__


def wheel_chain(wheels: WheelMapping, ops=SCALAR):
    """``chain(u) -> (tau, applied)``: wheel torques, saturation and applied u in one call.

    The same three steps as ``wheels.saturate(wheels.torques(u), ops)`` then
    ``wheels.generalized_forces(tau)``, with the same products in the same order (so the
    same bits; ``test_control_step`` checks it). For one robot with three wheels they are
    written out on the components, three times faster than the generic methods; built
    once per run (or per controller), as the rows do not change.
    """
    if ops is not SCALAR or wheels.geometry.count != 3:
        def chain(u):
            tau = wheels.saturate(wheels.torques(u), ops)
            return tau, wheels.generalized_forces(tau)
        return chain
    # The mapping's own rows: tau = R B^+ u and u = B tau / R (omni_msgs_config.wheels).
    (a1, b1, c1), (a2, b2, c2), (a3, b3, c3) = wheels.torque_rows
    (f11, f12, f13), (f21, f22, f23), (f31, f32, f33) = wheels.force_rows
    high = wheels.torque_limit
    low = -high

    def chain(u):
        u1, u2, u3 = u
        t1 = a1 * u1 + b1 * u2 + c1 * u3
        t2 = a2 * u1 + b2 * u2 + c2 * u3
        t3 = a3 * u1 + b3 * u2 + c3 * u3
        # Saturation as numerics.SCALAR.clip: a motor driver's current limit.
        t1 = low if t1 < low else (high if t1 > high else t1)
        t2 = low if t2 < low else (high if t2 > high else t2)
        t3 = low if t3 < low else (high if t3 > high else t3)
        return (t1, t2, t3), (f11 * t1 + f12 * t2 + f13 * t3, f21 * t1 + f22 * t2 + f23 * t3,
                              f31 * t1 + f32 * t2 + f33 * t3)

    return chain


def control_step(law, chain, state, reference, period_s, ops=SCALAR) -> StepResult:
    """One control step on one sample: law -> wheel torques -> saturation (module doc).

    ``law``: a :class:`~omni_relay_controller.laws.interface.ControlLaw`; ``chain``:
    :func:`wheel_chain` of the robot's wheels for the same ``ops``; ``state``: the sample
    (xi, eta, psi, xi', eta', psi') the law acts on; ``reference``: the reference sample
    at that sample's time; ``period_s``: seconds since the sample the law used last (0.0
    on the first after a reset; for a batch a float or an (R,) array).
    """
    out = law.compute(state, reference, period_s, ops)
    tau, applied = chain(out.u)
    # tuple.__new__ skips the NamedTuple's Python-level constructor (once per period).
    return _new_result(StepResult, (out, tau, applied))
