"""Declaring ROS parameters with descriptors (description, ranges) in one line each."""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter


def declare(node: Node, name: str, default: object, description: str,
            low: float | None = None, high: float | None = None, read_only: bool = False) -> object:
    """The parameter's value; ``SystemExit`` with one line for an override of the wrong type or out
    of its range (a runner prints it and exits 2). A float parameter takes a whole number too
    (``-p speed:=3000``): it is the same quantity."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    is_float = isinstance(default, float)
    if low is not None and high is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        elif is_float:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
    if is_float:
        descriptor.dynamic_typing = True  # else rclpy refuses 3000 for a float, with a traceback
    where = f"{node.get_name()}: parameter {name}"
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except ParameterException as error:
        raise SystemExit(f"{where}: {error}") from None
    if is_float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SystemExit(f"{where}: {value!r} is not a number")
        value = float(value)
        if low is not None and high is not None and not low <= value <= high:
            raise SystemExit(f"{where}: {value:g} is outside {low:g}..{high:g}")
        node.set_parameters([Parameter(name, Parameter.Type.DOUBLE, value)])
    return value
