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

"""Declare a node's parameters from the :mod:`~rangeguide_ros.params.param_spec` tables."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import UserError
from ..params.param_spec import ParamSpec

__all__ = ['declare_specs', 'descriptor', 'watch_parameters']


def descriptor(spec: ParamSpec, read_only: bool = False) -> ParameterDescriptor:
    """Return the ROS descriptor of a spec: description with unit, range, choices, read-only."""
    text = spec.description + (f' [{spec.unit}]' if spec.unit else '')
    desc = ParameterDescriptor(name=spec.name, description=text, read_only=read_only)
    if isinstance(spec.default, float) and spec.low is not None and spec.high is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                        to_value=float(spec.high), step=0.0)]
    elif (isinstance(spec.default, int) and not isinstance(spec.default, bool)
          and spec.low is not None and spec.high is not None):
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    if spec.choices:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    return desc


def declare_specs(node: Node, specs: Iterable[ParamSpec],
                  read_only: bool | Iterable[str] = ()) -> dict[str, Any]:
    """
    Declare every spec on ``node`` and return the checked values.

    :param read_only: True, or the names that are read at start-up only: their
        descriptors say so, and rclpy refuses a run-time change with its reason.

    :raises UserError: one line, if a value given at start-up is refused.
    """
    values = {}
    for spec in specs:
        frozen = read_only is True or (read_only is not False and spec.name in read_only)
        try:
            value = node.declare_parameter(spec.name, spec.default,
                                           descriptor(spec, frozen)).value
        except InvalidParameterTypeException:
            if not isinstance(spec.default, float):
                raise
            # An integer where a float is declared (`d0: 2` in a params file): accept it
            # as the float it means. rclpy refuses it for a statically typed parameter,
            # so this one is declared with dynamic typing and set to the float at once;
            # the run-time checks (ParamSpec.check) still refuse anything but a number.
            desc = descriptor(spec, frozen)
            desc.dynamic_typing = True
            value = node.declare_parameter(spec.name, spec.default, desc).value
            checked = spec.check(value)
            node.set_parameters([Parameter(spec.name, Parameter.Type.DOUBLE, checked)])
            value = checked
        values[spec.name] = spec.check(value)
    return values


def watch_parameters(node: Node, specs: Iterable[ParamSpec], current: Mapping[str, Any],
                     validate: Callable[[dict[str, Any]], None],
                     apply: Callable[[dict[str, Any]], None]) -> None:
    """
    Validate and apply run-time parameter changes (``ros2 param set``).

    ``validate`` gets the full proposed configuration and raises UserError to
    refuse it (the reason is returned to the caller; nothing changes);
    ``apply`` gets the same proposal after the change is accepted: each value is
    checked once, when it is proposed.
    """
    table = {spec.name: spec for spec in specs}
    state: dict[str, Any] = {'values': dict(current), 'proposed': None}

    def on_set(params: list[Parameter]) -> SetParametersResult:
        proposed = dict(state['values'])
        try:
            for p in params:
                if p.name in table:
                    proposed[p.name] = table[p.name].check(p.value)
            validate(proposed)
        except UserError as err:
            state['proposed'] = None
            return SetParametersResult(successful=False, reason=str(err))
        state['proposed'] = proposed
        return SetParametersResult(successful=True)

    def post_set(params: list[Parameter]) -> None:
        proposed, state['proposed'] = state['proposed'], None
        if proposed is not None and any(p.name in table for p in params):
            state['values'] = proposed
            apply(dict(proposed))

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)
