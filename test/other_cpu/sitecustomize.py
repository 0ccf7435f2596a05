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


"""Another CPU's numpy, emulated: its transcendental kernels differ from this machine's libm.

Imported at interpreter start-up (``sitecustomize``) when this folder is on PYTHONPATH, as
``make test-other-cpu`` puts it, in the test processes and every node they start. Each
float64 result of numpy's ``sin``, ``cos``, ``exp``, ``arctan2`` and the other
transcendental ufuncs below moves one ulp up or down, except exact results (0, +-1,
non-finite ones), as numpy's AVX-512 kernels may differ from glibc's ``sin`` and ``cos``.
The direction is a hash of the input's bits, so the same input always gives the same
output, as on a real CPU: what must be bit-identical within one machine stays so.
``omni_msgs_config.numerics.ARRAY`` and every ``np.sin`` looked up after start-up see the
moved functions; ``math`` is left alone (glibc's other variants: GLIBC_TUNABLES).
"""

import numpy as np

#: Fibonacci hashing: the top bit of (input bits x this) picks the direction.
_HASH = np.uint64(0x9E3779B97F4A7C15)
MOVED = ('sin', 'cos', 'tan', 'arcsin', 'arccos', 'arctan', 'arctan2', 'exp', 'expm1',
         'log', 'log1p', 'tanh')


def _upward(inputs) -> np.ndarray:
    """Return, per element, whether the result of these inputs moves up."""
    mixed = np.uint64(0)
    for value in inputs:
        with np.errstate(over='ignore'):
            mixed = mixed ^ (np.asarray(value, dtype=np.float64).view(np.uint64) * _HASH)
    return (mixed >> np.uint64(63)).astype(bool)


def _moved(ufunc):
    """Return ``ufunc`` with its float64 results moved one ulp (module docstring)."""
    def other_cpu(*args, **kwargs):
        result = ufunc(*args, **kwargs)
        values = np.asarray(result)
        if values.dtype != np.float64:
            return result
        up = np.broadcast_to(_upward(args[:ufunc.nin]), values.shape)
        moved = np.where(up, np.nextafter(values, np.inf), np.nextafter(values, -np.inf))
        moved = np.where((values == 0.0) | (np.abs(values) == 1.0) | ~np.isfinite(values),
                         values, moved)
        out = kwargs.get('out')
        if out is not None:
            out = out[0] if isinstance(out, tuple) else out
            out[...] = moved
            return out
        return moved if isinstance(result, np.ndarray) else np.float64(moved)
    other_cpu.__name__ = ufunc.__name__
    return other_cpu


for _name in MOVED:
    setattr(np, _name, _moved(getattr(np, _name)))
