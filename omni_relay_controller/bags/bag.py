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

"""An opened bag and its topics: what the reader builds and the salvager builds alike.

:func:`omni_relay_controller.bags.reader.open_bag` returns a :class:`Bag` for a complete
bag and hands an incomplete or damaged one to ``bags.salvage``, which returns the same
type; both import it from here (no import circle between them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

from omni_relay_controller.bags.errors import BagError, one_line
from omni_relay_controller.bags.provenance import run_info

#: What to pass to read the undamaged part of a damaged bag.
SALVAGE_HINT = 'pass --salvage to use the undamaged part'
#: custom_data key (after the package prefix) of a bag recovered from one that could not
#: be verified (``salvage.write_recovered``); its value says why.
UNVERIFIED_SOURCE = 'unverified_source'


@dataclass
class BagTopic:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    offered_qos: list = field(default_factory=list)
    type_hash: str = ''


@dataclass
class Bag:
    """An opened bag: complete (read by rosbags) or salvaged (complete chunks only).

    ``notes`` say what was wrong and what was recovered, one line each. A complete bag
    keeps its rosbags reader open for every :meth:`messages` pass (metadata.yaml is parsed
    once); :meth:`close` (or ``with``) closes it, as does dropping the last reference.
    """

    path: Path
    storage: str
    status: str  # 'complete' or 'salvaged'
    topics: dict[str, BagTopic]
    custom_data: dict[str, str]
    start_ns: int
    end_ns: int
    notes: list = field(default_factory=list)
    iterate: object = None  # wanted topics -> (topic, stamp, data) iterator
    #: Whether checksums cover every message (MCAP CRCs); False: damage may go unnoticed.
    verified: bool = True
    #: Closes what ``iterate`` holds open (a complete bag's reader); None: nothing held.
    release: object = field(default=None, repr=False, compare=False)

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def run(self) -> dict[str, str]:
        """This package's run metadata (package_version, git_commit, config_yaml...)."""
        return run_info(self.custom_data)

    def messages(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, timestamp ns, CDR bytes) in log-time order, salvaged or not.

        Equal stamps come in file order. The file order itself is the recorder's take
        order, which across topics need not be the order of its receive stamps.
        """
        wanted = set(self.topics if topics is None else topics)
        try:
            yield from self.iterate(wanted)
        except BagError:
            raise
        except Exception as error:  # noqa: B902 - rosbags raises several types on corrupt data
            raise BagError(f'{self.path}: cannot read messages: {one_line(error)}') from None

    def close(self) -> None:
        """Close the reader the bag holds open; a later :meth:`messages` opens its own."""
        if self.release is not None:
            self.release()

    def __enter__(self) -> Bag:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def resolve_topic(bag: Bag, name: str) -> str | None:
    """Find the bag topic ``name``, or ``/name`` / ``<ns>/name`` for a relative name."""
    if name in bag.topics:
        return name
    matches = [t for t in bag.topics if t.endswith('/' + name.lstrip('/'))]
    return matches[0] if len(matches) == 1 else None


def resolve_loop_topics(bag: Bag, purpose: str, odom_topic: str, torques_topic: str,
                        diagnostics_topic: str | None) -> tuple:
    """Resolve a recorded loop's odometry, torques and (optional) diagnostics topics.

    Returns ``(odom, torques, diagnostics)`` bag topic names, diagnostics None when not
    asked for or absent; BagError naming ``purpose`` when odometry or torque messages lack.
    """
    odom = resolve_topic(bag, odom_topic)
    tau = resolve_topic(bag, torques_topic)
    diag = resolve_topic(bag, diagnostics_topic) if diagnostics_topic else None
    if odom is None or tau is None or not bag.topics[tau].count:
        raise BagError(f'{bag.path}: {purpose} needs {odom_topic} and {torques_topic} '
                       f'messages (topics: {", ".join(bag.topics) or "none"})')
    return odom, tau, diag
