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


"""One broken inequality of a stability condition, as data: quantity, value, bound, unit.

Every law's condition (:mod:`omni_relay_controller.laws.conditions`) reports its failures
as :class:`ConditionFailure` values, so the controller, ``check_gains`` and the tests read
the quantity and its bound instead of parsing a sentence. It lives here, below the laws,
because Theorem 1's own reports (:mod:`.report`, :mod:`.feedforward`) build them.
"""

from __future__ import annotations

from dataclasses import dataclass

#: How ``value`` must compare with ``bound`` for the inequality to hold.
RELATIONS = ('>', '<')


@dataclass(frozen=True)
class ConditionFailure:
    """``quantity`` = ``value`` must be ``relation`` ``bound`` (both in ``unit``), and is not.

    quantity: the config key it is read from (``gains.sigma[0]``, ``law.super_twisting_k2[0]``)
    or a named quantity of the condition; unit: '' for a pure number; message: the
    one-line reason the node logs and ``check_gains`` prints.
    """

    quantity: str
    value: float
    relation: str
    bound: float
    unit: str
    message: str

    def __post_init__(self):
        if self.relation not in RELATIONS:
            raise ValueError(f'relation must be one of {RELATIONS}, got {self.relation!r}')

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        return {'quantity': self.quantity, 'value': self.value, 'relation': self.relation,
                'bound': self.bound, 'unit': self.unit, 'message': self.message}
