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

"""zero_on_error: an exception in a callback goes to on_internal_error, the callback returns."""

import pytest

from omni_relay_controller.zero_on_error import zero_on_error


class Callbacks:
    def __init__(self):
        self.errors = []

    def on_internal_error(self, where, error):
        self.errors.append((where, error))

    @zero_on_error
    def on_sample(self, a, b):
        return a + b

    @zero_on_error
    def on_tick(self, error):
        raise error


def test_a_callback_that_returns_is_untouched():
    callbacks = Callbacks()
    assert callbacks.on_sample(2, 3) == 5
    assert callbacks.errors == [] and Callbacks.on_sample.__name__ == 'on_sample'


def test_an_exception_is_handed_over_with_the_callbacks_name():
    callbacks = Callbacks()
    boom, again = RuntimeError('boom'), ValueError('again')
    assert callbacks.on_tick(boom) is None
    assert callbacks.on_tick(again) is None  # and the next call runs again
    assert callbacks.errors == [('on_tick', boom), ('on_tick', again)]


def test_a_base_exception_is_not_swallowed():
    # Ctrl-C and SystemExit end the spin (node_main stops the node): not an internal error.
    callbacks = Callbacks()
    with pytest.raises(KeyboardInterrupt):
        callbacks.on_tick(KeyboardInterrupt())
    assert callbacks.errors == []
