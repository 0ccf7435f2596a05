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

"""The Jazzy typestore of rosbags: known types, (de)serialization, RIHS01 type hashes."""

from __future__ import annotations

from rosbags.typesys import get_typestore, Stores

from omni_relay_controller.bags.errors import BagError, one_line

_TYPESTORE = None


def typestore():
    """Return the Jazzy typestore of rosbags (built once: it takes a fraction of a second)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def known_type(msgtype: str) -> bool:
    """Tell whether ``msgtype`` (e.g. ``nav_msgs/msg/Odometry``) is in the Jazzy typestore."""
    return msgtype in typestore().fielddefs


def type_hash(msgtype: str) -> str:
    """Return the RIHS01 hash of a known type ('' for an unknown one)."""
    return typestore().hash_rihs01(msgtype) if known_type(msgtype) else ''


def deserialize(data: bytes, msgtype: str, where: str = ''):
    """Decode CDR bytes to a rosbags message object (attribute access like an rclpy message).

    Bytes that do not decode (a damaged length or string) raise a one-line
    :class:`~omni_relay_controller.bags.errors.BagError` (exit 1) naming ``where``.
    """
    try:
        return typestore().deserialize_cdr(data, msgtype)
    except Exception as error:  # noqa: B902 - rosbags raises SerdeError, struct, Unicode...
        place = f' ({where})' if where else ''
        raise BagError(f'a {msgtype} message{place} does not decode: {one_line(error)}; '
                       'the bag is damaged') from None


def serialize(message, msgtype: str) -> bytes:
    """Serialize a rosbags message object to CDR bytes."""
    return bytes(typestore().serialize_cdr(message, msgtype))
