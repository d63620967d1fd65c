"""
Declarative parameter tables for the nodes: one :class:`Param` per parameter.

Each is declared once with a full ``ParameterDescriptor`` (description, range, read-only) and a
validator whose message names the parameter and the value. Values are cached on the node and
refreshed only when a parameter changes (never read per tick).

Floating-point parameters (and lists of them) are declared with dynamic typing and coerced:
``-p kp:=60``, ``kp:=60.0``, ``kp:=[60, 60, 60, 60, 60, 60]`` and (for a list) the scalar
``kp:=60`` (a list of one) are all accepted; anything else is refused naming the parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

#: A validator returns None when the value is fine, else the reason it is not.
Validator = Callable[[Any], str | None]
#: Types declared with dynamic typing and coerced (integers accepted as floats).
NUMERIC = (Parameter.Type.DOUBLE, Parameter.Type.DOUBLE_ARRAY)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True)
class Param:
    """
    One node parameter.

    :param name: Parameter name.
    :param default: Default value; None declares a typed parameter without a value ("unset").
    :param description: What it means, with units.
    :param type_: Parameter type (needed when ``default`` is None or an empty list).
    :param low: Inclusive lower bound of a numeric parameter (descriptor range).
    :param high: Inclusive upper bound of a numeric parameter (descriptor range).
    :param choices: Allowed values of a string parameter.
    :param read_only: True when a change needs a restart (or a lifecycle re-configure).
    :param validator: Extra check; returns the reason a value is bad, or None.
    :param node_default: Computes the default from the node when it is declared (the frame
        prefix: the namespace's); ``default`` is then the value without a namespace.
    """

    name: str
    default: Any
    description: str
    type_: Parameter.Type | None = None
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    validator: Validator | None = None
    node_default: Callable[[Node], Any] | None = None

    def ptype(self) -> Parameter.Type:
        """Return the declared parameter type."""
        if self.type_ is not None:
            return self.type_
        return Parameter(self.name, value=self.default).type_

    def numeric(self) -> bool:
        """Return True for a float or float-list parameter (dynamically typed, coerced)."""
        return self.ptype() in NUMERIC

    def coerce(self, value: Any) -> Any:
        """
        Return ``value`` as the declared type.

        An int becomes a float; a number or numbers become a float list.

        :raises ValueError: Naming the parameter, for a value of another type.
        """
        if value is None or not self.numeric():
            return value
        if self.ptype() == Parameter.Type.DOUBLE:
            if _number(value):
                return float(value)
            raise ValueError(f"parameter '{self.name}' = {value!r}: must be a number")
        vals = [value] if _number(value) else list(value) if isinstance(
            value, (list, tuple)) or hasattr(value, "tolist") else None
        if vals is None or not all(_number(v) for v in vals):
            raise ValueError(f"parameter '{self.name}' = {value!r}: must be a number or a "
                             "list of numbers")
        return [float(v) for v in vals]

    def descriptor(self) -> ParameterDescriptor:
        """Return the ROS descriptor: description, type, range, read-only flag."""
        desc = self.description
        if self.choices:
            desc += " (one of: " + ", ".join(self.choices) + ")"
        d = ParameterDescriptor(description=desc, type=self.ptype().value,
                                read_only=self.read_only, dynamic_typing=self.numeric())
        if self.low is not None or self.high is not None:
            if self.ptype() == Parameter.Type.INTEGER:
                d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high),
                                                step=0)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.low),
                                                             to_value=float(self.high), step=0.0)]
        return d

    def check(self, value: Any) -> str | None:
        """Return why ``value`` is not acceptable (naming parameter and value), or None."""
        if value is None:
            return None
        if isinstance(value, float) and not math.isfinite(value):
            return f"parameter '{self.name}' = {value!r}: must be finite"
        if isinstance(value, (int, float)) and not isinstance(value, bool) and (
                (self.low is not None and value < self.low)
                or (self.high is not None and value > self.high)):
            return (f"parameter '{self.name}' = {value!r}: must lie in "
                    f"[{self.low}, {self.high}]")
        if self.choices and value not in self.choices:
            return (f"parameter '{self.name}' = {value!r}: must be one of "
                    + ", ".join(repr(c) for c in self.choices))
        if self.validator is not None:
            reason = self.validator(value)
            if reason:
                return f"parameter '{self.name}' = {value!r}: {reason}"
        return None


def ignore_sim_time(node: Node, why: str) -> None:
    """Set ``use_sim_time`` false on ``node`` (a clock source), warning when it was set."""
    if node.get_parameter("use_sim_time").value:
        node.get_logger().warn(f"use_sim_time:=true ignored: {why}")
        node.set_parameters([Parameter("use_sim_time", value=False)])


def finite_list(n: int | None = None) -> Validator:
    """Return a validator of a list of finite numbers (of length ``n`` if given)."""

    def check(value: Any) -> str | None:
        vals = list(value)
        if n is not None and len(vals) not in (0, n):
            return f"needs {n} numbers (or none), got {len(vals)}"
        if not all(math.isfinite(v) for v in vals):
            return "all entries must be finite"
        return None

    return check


class ParamTable:
    """
    The parameters of one node, declared from a table and cached as attributes of ``values``.

    :param node: The node to declare them on.
    :param table: The parameter specifications.
    :param on_change: Called with the names of parameters changed at run time (after caching).
    :param check_all: Called with every value as a run-time set would leave them; returns why
        the combination is refused (e.g. gains violating Theorem 1), or None.
    :raises ValueError: If a value given at start-up fails its validator.
    """

    def __init__(self, node: Node, table: list[Param],
                 on_change: Callable[[set[str]], None] | None = None,
                 check_all: Callable[[dict], str | None] | None = None) -> None:
        self._node = node
        self._specs = {p.name: p for p in table}
        self.on_change = on_change
        self.check_all = check_all
        self.values: dict[str, Any] = {}
        for p in table:
            default = p.default if p.node_default is None else p.node_default(node)
            unset = default is None or (isinstance(default, list) and not default)
            if p.numeric():
                node.declare_parameter(p.name, None if unset else default, p.descriptor())
            elif unset:
                node.declare_parameter(p.name, p.ptype(), p.descriptor())
            else:
                node.declare_parameter(p.name, default, p.descriptor())
            value = p.coerce(self._read(p.name))
            reason = p.check(value)
            if reason:
                raise ValueError(reason)
            self.values[p.name] = value
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._changed)

    def _read(self, name: str) -> Any:
        try:
            value = self._node.get_parameter(name).value
        except ParameterUninitializedException:
            return None
        return list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") \
            else value

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        try:
            for prm in params:
                spec = self._specs.get(prm.name)
                if spec is None:
                    continue
                value = prm.value
                value = spec.coerce(list(value) if hasattr(value, "tolist") else value)
                reason = spec.check(value)
                if reason:
                    raise ValueError(reason)
                candidate[prm.name] = value
            if self.check_all is not None and candidate != self.values:
                reason = self.check_all(candidate)
                if reason:
                    raise ValueError("refused: " + reason)
        except ValueError as exc:
            self._node.get_logger().error(str(exc))
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _changed(self, params: list[Parameter]) -> None:
        names = {p.name for p in params if p.name in self._specs}
        for name in names:
            self.values[name] = self._specs[name].coerce(self._read(name))
        if names and self.on_change is not None:
            self.on_change(names)
        self._keep_types(names)

    def _keep_types(self, names: set[str]) -> None:
        """
        Store a coerced value back with its declared type (``param set kp 80``: an integer).

        A numeric parameter accepts integers (dynamic typing), but would then stay an integer
        for ``param get`` and every later reader; it is set again as the double (list) it is.
        The second set has the declared type, so it ends here.
        """
        retyped = []
        for name in sorted(names):
            spec, value = self._specs[name], self.values[name]
            if (spec.numeric() and value is not None
                    and self._node.get_parameter(name).type_ != spec.ptype()):
                retyped.append(Parameter(name, spec.ptype(), value))
        if retyped:
            self._node.set_parameters(retyped)
