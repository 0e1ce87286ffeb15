"""Declare a node's ROS parameters from the core's parameter dataclasses, and keep them valid.

Each dataclass field (with its :class:`~prosthesis_base.params.Spec`) becomes one ROS parameter with a
descriptor: description, unit and allowed range. Values are checked by the dataclass itself, at start-up
and on every runtime change, so the node and the core agree on what is allowed.
"""

from __future__ import annotations

import dataclasses
from array import array
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from prosthesis_base.errors import ParameterError
from prosthesis_base.params import Spec, from_mapping, specs

T = TypeVar("T")


def descriptor(name: str, spec: Spec, integer: bool = False, read_only: bool = False) -> ParameterDescriptor:
    """A ROS descriptor that tells tools (and `ros2 param describe`) the unit, the allowed range and whether the
    value can change at run time."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    d = ParameterDescriptor(name=name, description=spec.description + unit, additional_constraints=spec.allowed(),
                            read_only=read_only)
    if spec.low is not None and spec.high is not None and spec.choices is None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high))]
    return d


def _default_value(cls: type[Any], name: str, value: Any) -> Any:
    """The default as rclpy wants it; an empty list carries no type, so name the type from the annotation."""
    if isinstance(value, tuple) and not value:
        annotation = str(next(f.type for f in dataclasses.fields(cls) if f.name == name))
        if "str" in annotation:
            return Parameter.Type.STRING_ARRAY
        return Parameter.Type.INTEGER_ARRAY if "int" in annotation else Parameter.Type.DOUBLE_ARRAY
    return list(value) if isinstance(value, tuple) else value


def _given_value(node: Node, name: str, default: Any) -> Any:
    """The value the user gave (``-p``/params-file) for a parameter rclpy refused to declare, for the error
    message: declared once more without a type or range (public API), the parameter takes that override. The
    node is failing its start-up, so the permissive declaration never serves a value."""
    given = node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True)).value
    return default if given is None else given


def declare(node: Node, cls: type[T], defaults: T | None = None, read_only: Iterable[str] = ()) -> T:
    """Declare every field of ``cls`` as a ROS parameter and return the validated dataclass.

    Values come from ``--params-file``/``-p`` overrides, else from ``defaults`` (or the field defaults).
    Raises :class:`ParameterError` naming the parameter when a value is impossible. The ``read_only`` ones are
    fixed for the node's life (rclpy refuses a runtime change, naming them).
    """
    fixed = set(read_only)
    base = defaults if defaults is not None else cls()
    values: dict[str, Any] = {}
    for name, spec in specs(cls).items():
        default = _default_value(cls, name, getattr(base, name))
        try:
            integer = isinstance(default, int) and not isinstance(default, bool)
            param = node.declare_parameter(name, default, descriptor(name, spec, integer, name in fixed))
        except InvalidParameterValueException:
            override = _given_value(node, name, default)
            spec.check(name, override)
            raise ParameterError(name, override, spec.allowed(), spec.unit) from None
        except InvalidParameterTypeException:
            override = _given_value(node, name, default)
            wanted = default.name if isinstance(default, Parameter.Type) else Parameter.Type.from_parameter_value(
                default).name
            raise ParameterError(name, override, f"must be of type {wanted}; {spec.allowed()}", spec.unit) from None
        values[name] = () if param.value is None else param.value
    return from_mapping(cls, values)


class LiveParameters:
    """Validates runtime parameter changes against several dataclasses and tells the node what changed.

    A change is applied only if the dataclass it belongs to accepts the new value; otherwise the set is
    refused with the dataclass's reason (e.g. ``r_int = 0.03 m: must be smaller than r_out = 0.02 m``).
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._groups: list[tuple[type[Any], Callable[[Any], None], list[Any]]] = []
        node.add_on_set_parameters_callback(self._check)

    def track(self, cls: type[T], current: T, on_change: Callable[[T], None]) -> None:
        """Validate changes to the fields of ``cls`` (now ``current``) and call ``on_change`` with the new value."""
        self._groups.append((cls, on_change, [current]))

    def _check(self, params: list[Parameter]) -> SetParametersResult:
        pending: list[tuple[Callable[[Any], None], list[Any], Any]] = []
        for cls, on_change, holder in self._groups:
            names = set(specs(cls))
            # over the wire an array arrives as array.array: the dataclasses take sequences as lists
            mine = {p.name: list(p.value) if isinstance(p.value, array) else p.value for p in params if p.name in names}
            if not mine:
                continue
            merged = {**dataclasses.asdict(holder[0]), **mine}
            try:
                updated = from_mapping(cls, merged)
            except (ParameterError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            pending.append((on_change, holder, updated))
        for on_change, holder, updated in pending:
            holder[0] = updated
            on_change(updated)
        return SetParametersResult(successful=True)
