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
YAML from files a user or an attacker may have written: parsed with limits.

Every YAML input of the package (params files, ``metadata.yaml``, MCAP channel
metadata) goes through :func:`load_yaml`, which refuses, with one line and in
bounded time and memory:

* a text longer than ``max_bytes``;
* nesting deeper than ``max_depth`` (PyYAML would otherwise recurse until
  Python's recursion limit);
* a document whose tree, with every alias expanded, has more than
  ``max_nodes`` nodes (an "alias bomb": a kilobyte that expands to billions);
* tags other than the plain YAML ones (``!!python/...`` is never constructed);
* with ``max_entries``, a text that may hold more entries (mapping keys and list
  items: its ``:``, ``,`` and ``-`` characters, counted before parsing, an upper
  bound) than that: a params file of 90 000 names took PyYAML 20 s and rcl 15 s
  more before a node could start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..core.errors import UserError

__all__ = ['YamlError', 'dump_yaml', 'load_yaml', 'load_yaml_file']

MAX_BYTES = 1_000_000
MAX_DEPTH = 64
MAX_NODES = 200_000


class YamlError(UserError):
    """YAML that cannot be used; the message is one line."""


def _limited_loader(max_depth: int) -> type:
    class Loader(yaml.SafeLoader):
        """SafeLoader that refuses to compose beyond ``max_depth`` levels."""

        depth = 0

        def compose_node(self, parent: Any, index: Any) -> Any:
            self.depth += 1
            try:
                if self.depth > max_depth:
                    mark = self.peek_event().start_mark
                    raise YamlError(f'nested deeper than {max_depth} levels '
                                    f'(line {mark.line + 1})')
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1
    return Loader


def _flow_depth(text: str | bytes, max_depth: int) -> None:
    """
    Refuse flow nesting ([ and {) deeper than max_depth, in one linear pass.

    PyYAML's scanner keeps state per open flow level and slows down quadratically
    before the composer sees the depth: this catches ``[[[[...`` first.
    """
    if isinstance(text, bytes):
        text = text.decode('utf-8', errors='replace')
    depth = 0
    for ch in text:
        if ch in '[{':
            depth += 1
            if depth > max_depth:
                raise YamlError(f'nested deeper than {max_depth} levels')
        elif ch in ']}' and depth:
            depth -= 1


def _count(tree: Any, max_nodes: int) -> None:
    """Walk the tree as a reader would (aliases expanded); refuse more than max_nodes nodes."""
    stack, seen = [tree], 0
    while stack:
        node = stack.pop()
        seen += 1
        if seen > max_nodes:
            raise YamlError(f'more than {max_nodes} values once aliases are expanded '
                            '(an alias bomb?)')
        if isinstance(node, dict):
            stack.extend(node.keys())
            stack.extend(node.values())
        elif isinstance(node, (list, tuple, set)):
            stack.extend(node)


# libyaml's emitter where PyYAML has it: the same text, about 4x faster (a recorder
# rewrites metadata.yaml at every flush)
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


def dump_yaml(tree: Any, **options: Any) -> str:
    """Return ``tree`` as YAML text, as ``yaml.safe_dump`` writes it (``options`` alike)."""
    return yaml.dump(tree, Dumper=_DUMPER, **options)


def load_yaml(text: str | bytes, *, max_bytes: int = MAX_BYTES, max_depth: int = MAX_DEPTH,
              max_nodes: int = MAX_NODES, max_entries: int | None = None) -> Any:
    """
    Parse one YAML document within the limits of the module docstring.

    :raises YamlError: one line naming the violated limit or the syntax error.
    """
    if len(text) > max_bytes:
        raise YamlError(f'larger than {max_bytes} bytes')
    if max_entries is not None:
        raw = text.encode() if isinstance(text, str) else text
        entries = raw.count(b':') + raw.count(b',') + raw.count(b'-')
        if entries > max_entries:
            raise YamlError(f'up to {entries} entries (its colons, commas and dashes counted), '
                            f'more than {max_entries}: rcl would take minutes to read it')
    _flow_depth(text, max_depth)
    try:
        tree = yaml.load(text, Loader=_limited_loader(max_depth))   # noqa: S506 (SafeLoader)
    except YamlError:
        raise
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = (err.problem or err.context or 'syntax error').splitlines()[0][:120]
        raise YamlError(f'not valid YAML{where}: {problem}') from None
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as err:
        raise YamlError(f'not valid YAML ({type(err).__name__})') from None
    _count(tree, max_nodes)
    return tree


def load_yaml_file(path: str | Path, *, max_bytes: int = MAX_BYTES, **limits: Any) -> Any:
    """
    Read and parse a YAML file within limits (it is never read past ``max_bytes``).

    :raises YamlError: ``PATH: reason`` in one line, also when the file cannot be read.
    """
    path = Path(path)
    try:
        with open(path, 'rb') as f:
            data = f.read(max_bytes + 1)
    except OSError as err:
        raise YamlError(f'{path}: cannot read: {err.strerror or err}') from None
    try:
        return load_yaml(data, max_bytes=max_bytes, **limits)
    except YamlError as err:
        raise YamlError(f'{path}: {err}') from None
