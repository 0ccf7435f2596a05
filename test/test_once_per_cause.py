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

"""OncePerCause: the first warning of each cause is logged, the rest only counted."""

import pytest

from omni_msgs_config.once_per_cause import OncePerCause


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)

    def error(self, text):
        self.lines.append(('error', text))


@pytest.fixture
def logger():
    return Logger()


@pytest.fixture
def once(logger):
    return OncePerCause(logger)


def test_each_cause_is_said_once_with_where_the_rest_are(logger, once):
    for _ in range(3):
        once.warn('odom.future_stamp', 'rejected odometry: future_stamp')
    once.warn('zero.no_reference', 'zero torques: no_reference')
    once.warn('odom.future_stamp', 'a different text, the same cause')
    assert logger.lines == [
        'rejected odometry: future_stamp (logged once per cause; counted in /diagnostics)',
        'zero torques: no_reference (logged once per cause; counted in /diagnostics)']
    assert 'odom.future_stamp' in once and 'horizon' not in once
    assert set(once) == {'odom.future_stamp', 'zero.no_reference'}


def test_a_discarded_cause_is_said_again(logger, once):
    once.warn('horizon', 'h')
    once.discard('horizon')
    once.discard('never said')  # no error
    once.warn('horizon', 'h')
    once.warn('horizon', 'h')
    assert len(logger.lines) == 2 and 'horizon' in once


def test_an_error_is_said_once_per_cause_at_error_level(logger, once):
    for _ in range(3):
        once.error('reference.wrong_joint', 'rejected reference (wrong_joint)')
    once.warn('reference.wrong_joint', 'the same key: already said')
    assert logger.lines == [('error', 'rejected reference (wrong_joint) (logged once per '
                                      'cause; counted in /diagnostics)')]
