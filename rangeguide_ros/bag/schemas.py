# Copyright 2026 The rangeguide_ros developers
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

"""
Bags of other ROS 2 distributions: decoded with the schema they carry.

An MCAP bag holds each message type's definition (``ros2msg``: the type's fields,
then ``====`` lines and ``MSG: pkg/Type`` blocks for the types it uses). Where that
definition is not Jazzy's (Humble's ``sensor_msgs/Range`` has no ``variance``), the
messages are decoded with it and re-encoded as the Jazzy message: a field Jazzy added
takes its zero value (``variance`` 0: "unknown", as the pursuer reads it), a field
Jazzy dropped is left out. :func:`to_jazzy` returns that conversion for one schema,
or None when the schema is Jazzy's own (the messages are read as they are).
"""

from __future__ import annotations

import re
from typing import Any, Callable

from rosbags.interfaces import Nodetype
from rosbags.typesys import get_types_from_msg, get_typestore, Stores

__all__ = ['Converter', 'SchemaError', 'to_jazzy']

Converter = Callable[[bytes], bytes]

_BLOCKS = re.compile(r'\n=+\n')


class SchemaError(ValueError):
    """A schema that cannot be read, or a message of it that Jazzy cannot hold."""


def _types_of(name: str, text: str) -> dict[str, Any]:
    """Return ``{pkg/msg/Type: fielddefs}`` of a ``ros2msg`` schema and the types it uses."""
    blocks = _BLOCKS.split(text.replace('\r\n', '\n'))
    types = dict(get_types_from_msg(blocks[0], name))
    for block in blocks[1:]:
        head, _, body = block.partition('\n')
        sub = head.strip().removeprefix('MSG:').strip()
        if sub.count('/') == 1:
            sub = sub.replace('/', '/msg/')
        types.update(get_types_from_msg(body, sub))
    return types


def _zero(detail: Any) -> Any:
    kind = detail[0]
    return '' if kind in ('string', 'wstring') else False if kind == 'bool' else \
        0.0 if kind.startswith('float') else 0


def to_jazzy(name: str, text: str, jazzy: Any) -> Converter | None:
    """
    Return CDR bytes of schema ``name`` (definition ``text``) -> Jazzy CDR, or None.

    :param jazzy: the Jazzy typestore.
    :raises SchemaError: one line, for a definition that does not parse.
    """
    try:
        types = _types_of(name, text)
    except Exception as err:  # noqa: B902 - rosbags raises its own parse errors
        raise SchemaError(f'{name}: the schema in the bag does not parse '
                          f'({type(err).__name__})') \
            from None
    if all(k in jazzy.fielddefs and jazzy.fielddefs[k][1] == v[1] for k, v in types.items()):
        return None
    own = get_typestore(Stores.EMPTY)
    own.register(types)

    def convert(msg: Any, msgtype: str) -> Any:
        fields = jazzy.fielddefs[msgtype][1]
        values = {}
        for field, (kind, detail) in fields:
            if not hasattr(msg, field):
                if kind != Nodetype.BASE:
                    raise SchemaError(f'{msgtype}: no {field} in the schema of the bag, and '
                                      'it has no zero value (another ROS distribution?)')
                values[field] = _zero(detail)
                continue
            value = getattr(msg, field)
            if kind == Nodetype.NAME:
                value = convert(value, detail)
            elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and detail[0][0] == Nodetype.NAME:
                value = [convert(v, detail[0][1]) for v in value]
            values[field] = value
        return jazzy.types[msgtype](**values)

    def converter(data: bytes) -> bytes:
        return bytes(jazzy.serialize_cdr(convert(own.deserialize_cdr(data, name), name), name))
    return converter
