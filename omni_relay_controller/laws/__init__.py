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

"""The control laws, peers behind one interface (:class:`.interface.ControlLaw`).

``law.name`` of the config picks one; :func:`make_law` builds it. Every law takes the
state (xi, eta, psi, xi', eta', psi') and a reference sample and returns a
:class:`.interface.ControlOutput` (body u, errors (4), their rates, z of (13)), on floats
(``SCALAR``) or on a batch of numpy arrays (``ARRAY``) with the same bits:

* ``relay``: law (7) (:mod:`omni_relay_controller.laws.relay`, the default);
* ``boundary_layer``: -sigma sat(z/eps) (:mod:`.boundary_layer`);
* ``feedforward_relay``: nominal inverse dynamics along the reference plus a relay
  (:mod:`.feedforward_relay`, condition in :mod:`omni_relay_controller.theorem1.feedforward`);
* ``super_twisting``: -k1 |z|^(1/2) sign z + w, w' = -k2 sign z (:mod:`.super_twisting`,
  the only law with state: it has ``reset()`` and ``stateful = True``, and integrates w
  over the ``period_s`` its runner passes);
* ``computed_torque_pd``: nominal computed torque with PD (:mod:`.computed_torque_pd`).

Every law also reports its own stability condition, ``law.condition(config,
control_rate_hz)``, as a structured :class:`.conditions.ConditionReport` (the controller,
``check_gains`` and ``strict_theorem`` ask that one method). The equations are in each
module's docstring and in docs/paper/laws.md.
"""

from __future__ import annotations

from omni_msgs_config.params import Config, LAW_NAMES
from omni_relay_controller.laws.boundary_layer import (boundary_layer_band, BoundaryLayerBand,
                                                       BoundaryLayerLaw)
from omni_relay_controller.laws.computed_torque_pd import ComputedTorquePDLaw
from omni_relay_controller.laws.feedforward_relay import FeedforwardRelayLaw
from omni_relay_controller.laws.interface import ControlLaw
from omni_relay_controller.laws.relay import RelayLaw
from omni_relay_controller.laws.super_twisting import (check_super_twisting, moreno_osorio_k2_min,
                                                       perturbation_rate_bounds, SuperTwistingLaw,
                                                       SuperTwistingReport)


def _relay(config: Config):
    return RelayLaw(config.gains, config.coefficients.kappa)


#: law.name -> builder(config); the keys are params.LAW_NAMES.
LAWS = {
    'relay': _relay,
    'boundary_layer': BoundaryLayerLaw.from_config,
    'feedforward_relay': FeedforwardRelayLaw.from_config,
    'super_twisting': SuperTwistingLaw.from_config,
    'computed_torque_pd': ComputedTorquePDLaw.from_config,
}
assert tuple(LAWS) == LAW_NAMES


def make_law(config: Config, name: str | None = None) -> ControlLaw:
    """Build the law ``name`` (default ``config.law.name``) with the config's parameters.

    A law has no rate: whoever runs it passes the period to ``compute`` (the ControlLaw
    interface). An unknown name raises ValueError naming ``law.name`` and the choices.
    """
    name = config.law.name if name is None else name
    if name not in LAWS:
        raise ValueError(f'law.name: must be one of {", ".join(LAW_NAMES)}, got {name!r}')
    return LAWS[name](config)


__all__ = ['boundary_layer_band', 'BoundaryLayerBand', 'BoundaryLayerLaw',
           'check_super_twisting', 'ComputedTorquePDLaw', 'FeedforwardRelayLaw',
           'LAWS', 'make_law', 'moreno_osorio_k2_min', 'perturbation_rate_bounds', 'RelayLaw',
           'SuperTwistingLaw', 'SuperTwistingReport']
