"""Declare a node's parameters from :mod:`rangeguide_ros.param_spec` tables, with descriptors."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import UserError
from ..param_spec import ParamSpec

__all__ = ['declare_specs', 'descriptor', 'freeze_parameters', 'watch_parameters']


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of a spec: description with unit, range, choices."""
    text = spec.description + (f' [{spec.unit}]' if spec.unit else '')
    desc = ParameterDescriptor(name=spec.name, description=text)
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


def declare_specs(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """
    Declare every spec on ``node`` and return the checked values.

    :raises UserError: one line, if a value given at start-up is refused.
    """
    values = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, descriptor(spec)).value
        except InvalidParameterTypeException:
            if not isinstance(spec.default, float):
                raise
            # An integer where a float is declared (`d0: 2` in a params file): accept it
            # as the float it means. rclpy refuses it for a statically typed parameter,
            # so this one is declared with dynamic typing and set to the float at once;
            # the run-time checks (ParamSpec.check) still refuse anything but a number.
            desc = descriptor(spec)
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


def freeze_parameters(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Refuse run-time changes of these parameters, with a reason (they are read at start-up)."""
    names = {spec.name for spec in specs}

    def on_set(params: list[Parameter]) -> SetParametersResult:
        frozen = sorted(p.name for p in params if p.name in names)
        if frozen:
            return SetParametersResult(
                successful=False,
                reason=f'{", ".join(frozen)}: read at start-up only; restart the node to change')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
