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

"""Theorem 1 of the paper: conditions (8)-(10), the region (12) and inverse problems.

Reading (docs/paper/reading.md, "Theorem 1"), checked against the proof (14)-(17):

* (8)-(10) are the bounds on V1', V2' of the proof evaluated at V1 = delta1, V2 = delta2
  and multiplied through by mu1 mu2 (m + dm) (for V1) and mu2 (I + dI) (for V2); they
  must be <= -eps < 0, i.e. the left-hand side (LHS) must be strictly negative.
* ``v|v mu2 (m +- dm0) - h mu1 mu2|`` is the larger over both signs, and likewise
  ``v|v (I +- dI0) - 2a^2 h mu2|``; ``a`` is L, ``2n mu_F / R`` is c_F and ``2a^2 h`` is
  the yaw damping h_rotation = 2L^2h of :func:`omni_msgs_config.params.model_coefficients`
  (so the ``n_wheel`` coefficient model flows through).
* xi1/eta1/psi1 and xi2/eta2/psi2 (the printed ``^1_max``, ``^2_max``) bound the first
  and second derivatives of the reference (see :mod:`omni_msgs_config.references`).
* Theorem 1 also assumes v > 1 and Section 2 assumes dm0 < m, dI0 < I; :func:`evaluate`
  checks them and never passes a configuration that breaks them.

Layers (each module imports only the ones above it):

* :mod:`.inputs`: the numbers (8)-(10) use, from a config (:func:`theorem_inputs`);
* :mod:`.initial_region`: the region (12) read as (16) (:func:`in_initial_region`);
* :mod:`.conditions`: (8)-(10) written once, as affine forms whose coefficients give the
  LHS, the sigma each condition needs and the inverse problems;
* :mod:`.intervals`: solution sets of one affine inequality (:class:`Interval`);
* :mod:`.inverse`: sigma_min, the largest region (12) and uncertainty bounds;
* :mod:`.failure`: one broken inequality as data (:class:`ConditionFailure`);
* :mod:`.report`: the verdict (:func:`evaluate`, :class:`TheoremReport`).
* :mod:`.feedforward`: the analogue of (8)-(10) for the feed-forward relay
  (:func:`evaluate_feedforward`, :func:`feedforward_sigma_min`).

Every public name is importable from this package.
"""

from omni_msgs_config.references import DerivativeBounds
from omni_relay_controller.theorem1.conditions import (condition10, condition8, condition9,
                                                       lhs10_si, lhs8_si, lhs9_si, lhs_si,
                                                       RotationCondition, sigma_required_si,
                                                       translation_conditions,
                                                       TranslationCondition)
from omni_relay_controller.theorem1.failure import ConditionFailure
from omni_relay_controller.theorem1.feedforward import (evaluate_feedforward,
                                                        feedforward_conditions,
                                                        FEEDFORWARD_LHS_UNITS,
                                                        feedforward_sigma_min, FeedforwardReport)
from omni_relay_controller.theorem1.initial_region import in_initial_region
from omni_relay_controller.theorem1.inputs import (LHS_UNITS, SIGMA_UNITS, theorem_inputs,
                                                   TheoremInputs)
from omni_relay_controller.theorem1.intervals import (EMPTY, EVERYTHING_POSITIVE, intersect,
                                                      Interval, solve_affine)
from omni_relay_controller.theorem1.inverse import (delta1_interval, delta2_interval,
                                                    largest_delta1, max_region, max_uncertainty,
                                                    RegionReport, sigma_min, sigma_min_newton,
                                                    UncertaintyReport)
from omni_relay_controller.theorem1.report import evaluate, TheoremReport

__all__ = [
    'condition10', 'condition8', 'condition9', 'ConditionFailure', 'delta1_interval',
    'delta2_interval',
    'DerivativeBounds', 'EMPTY', 'evaluate', 'evaluate_feedforward', 'EVERYTHING_POSITIVE',
    'FEEDFORWARD_LHS_UNITS', 'feedforward_conditions', 'feedforward_sigma_min',
    'FeedforwardReport', 'in_initial_region',
    'intersect', 'Interval', 'largest_delta1', 'lhs10_si', 'lhs8_si', 'lhs9_si', 'lhs_si',
    'LHS_UNITS', 'max_region', 'max_uncertainty', 'RegionReport', 'RotationCondition',
    'sigma_min', 'sigma_min_newton', 'sigma_required_si', 'SIGMA_UNITS', 'solve_affine',
    'theorem_inputs', 'TheoremInputs', 'TheoremReport', 'translation_conditions',
    'TranslationCondition', 'UncertaintyReport',
]
