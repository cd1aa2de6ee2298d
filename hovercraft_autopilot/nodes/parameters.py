"""Parameters from the cores' dataclasses (:mod:`hovercraft_autopilot.params`): each field
becomes a ROS parameter with its default (the paper's value) and a ParameterDescriptor
(description with the unit, range).  A value set at run time is checked by building the
dataclass with it; a :class:`ParameterError` refuses the change with its message as the
reason."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from rcl_interfaces.msg import (
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.params import Declared, ParamSpec, build, coerce, declared, flatten

T = TypeVar("T")


def descriptor(spec: ParamSpec, value: Any, read_only: bool = False,
               dynamic: bool = True) -> ParameterDescriptor:
    """A ParameterDescriptor for a parameter of default ``value`` described by ``spec``.

    The range is stated in ``additional_constraints`` and checked by the node's own
    validator (:func:`~hovercraft_autopilot.params.coerce`), not by rclpy's
    ``floating_point_range``: rclpy would refuse an out-of-range value (and an integer where
    a double is declared) with messages of its own, before the node could.  So a value gets
    the same verdict and the same message in a node, in ``hovercraft run`` and in
    ``hovercraft graph``.  ``dynamic``: the type is checked by that validator too."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    d = ParameterDescriptor(description=f"{spec.description}{unit}", read_only=read_only,
                            dynamic_typing=dynamic)
    if (spec.lo is None and spec.hi is None) or isinstance(value, bool):
        return d
    d.additional_constraints = (f"{'-inf' if spec.lo is None else spec.lo!r} <= value <= "
                                f"{'inf' if spec.hi is None else spec.hi!r}{unit}")
    return d


_ROS_TYPES = {str: Parameter.Type.STRING, int: Parameter.Type.INTEGER,
              float: Parameter.Type.DOUBLE, bool: Parameter.Type.BOOL,
              list: Parameter.Type.STRING_ARRAY}


def given_parameters(node: Node) -> dict[str, Parameter]:
    """The parameters given to ``node`` (``--params-file``, ``-p``, the constructor's
    ``parameter_overrides``) by name, as :class:`~hovercraft_autopilot.nodes.lean_node.
    LeanNode` recorded them at its construction; empty for another node (whose overrides
    rclpy applies when it declares a parameter)."""
    return getattr(node, "given_parameters", {})


def _declare(node: Node, name: str, value: Any, desc: ParameterDescriptor,
             convert: Callable[[Any], Any] | None = None) -> Any:
    """Declare ``name`` with ``value`` (a default, or a Parameter.Type) and ``desc``, taking
    the value given to the node if any (converted by ``convert``).  A LeanNode's given
    parameters were declared by rclpy when it was made (plain, without descriptor): such
    one is declared again with its descriptor and the given value, through the public
    parameter API (undeclare, then declare ignoring the override)."""
    given = given_parameters(node).get(name)
    if given is None or not node.has_parameter(name):
        return node.declare_parameter(name, value, desc)
    node.undeclare_parameter(name)
    value = given.value if convert is None else convert(given)
    return node.declare_parameter(name, value, desc, ignore_override=True)


def declared_names(node: Node) -> dict[str, Declared]:
    """The parameters declared by :func:`declare_all`, by name."""
    return node.__dict__.setdefault("_declared", {})


def declare_all(node: Node, declarations: Sequence[Declared]) -> None:
    """Declare every parameter of ``declarations`` (see :class:`~hovercraft_autopilot.params.
    Declared`) and remember them for :func:`watch_parameters`'s validation.  One without a
    default is declared by its type and must be given (ParameterError otherwise).  An
    integer given where a double is declared (``k2: 1`` in a parameter file) is that double,
    as ``hovercraft run`` reads it."""
    table = declared_names(node)
    for d in declarations:
        table[d.name] = d

        def convert(given: Parameter, d: Declared = d) -> Any:
            if d.type is float and given.type_ == Parameter.Type.INTEGER:
                return float(given.value)
            return given.value
        if d.default is not None:
            _declare(node, d.name, d.default, descriptor(d.spec, d.default, d.read_only),
                     convert)
            continue
        desc = descriptor(d.spec, None, d.read_only, dynamic=False)
        if _declare(node, d.name, _ROS_TYPES[d.type], desc, convert).value is None:
            raise ParameterError(f"{node.get_name()}.{d.name}: not set (it has no default)")


def declare_read_only(node: Node, declarations: Sequence[Declared]) -> None:
    """Declare the read-only parameters of a node that checks its own values once at start
    (recorder, player, live view): each with its schema's description, typed by its
    default (rclpy refuses another type), a list without a default as a string array."""
    for d in declarations:
        desc = ParameterDescriptor(description=d.spec.description, read_only=True)
        if d.default is None:
            desc.type = ParameterType.PARAMETER_STRING_ARRAY
            _declare(node, d.name, Parameter.Type.STRING_ARRAY, desc)
        else:
            _declare(node, d.name, d.default, desc)


def declare(node: Node, name: str, default: Any, spec: ParamSpec,
            read_only: bool = False) -> Any:
    """Declare one parameter (its type is the default's) and return its value."""
    declare_all(node, [Declared(name, default, spec, read_only)])
    return node.get_parameter(name).value


def declare_dataclass(node: Node, cls: type, prefix: str = "", read_only: bool = False) -> None:
    """Declare a ROS parameter for every field of the parameter dataclass ``cls`` (nested
    groups as ``group.field``, names as :func:`~hovercraft_autopilot.params.flatten`)."""
    declare_all(node, declared(cls, prefix, read_only))


def build_dataclass(cls: type[T], get: Callable[[str], Any], prefix: str = "") -> T:
    """Build ``cls`` from parameter values (``get(name)``); ParameterError if refused."""
    return build(cls, {name: get(prefix + name) for name, _, _ in flatten(cls)})


#: parameters every rclpy node has, and the prefix of rclpy's QoS overrides
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")
QOS_OVERRIDES = "qos_overrides."


def unknown_overrides(node: Node) -> list[str]:
    """Names given to the node (``--params-file``, ``-p``, overrides) that it does not
    declare: misspelt or meant for another node."""
    table = declared_names(node)
    return sorted(n for n in given_parameters(node)
                  if n not in table and n not in ROS_PARAMETERS
                  and not n.startswith(QOS_OVERRIDES))


def watch_parameters(node: Node, build: Callable[[Callable[[str], Any]], T],
                     apply: Callable[[T], None] | None = None) -> T:
    """Validate the node's parameters now and at every change.

    Each value of a parameter declared with :func:`declare_all` is first checked with
    :func:`~hovercraft_autopilot.params.coerce` (type, finite, range; an integer where a
    double is declared is taken as that double), the validator of ``hovercraft run`` and
    ``hovercraft graph`` too.  ``build(get)`` then turns the values into the node's
    configuration and raises :class:`ParameterError` (or ValueError) on a bad combination.
    A change is refused with that error as the reason; an accepted one is passed to
    ``apply``.  A parameter given to the node that it does not declare is refused at start.
    Returns the initial configuration (raises ParameterError if the values are bad).
    """
    owner = node.get_name()
    table: dict[str, Declared] = node.__dict__.setdefault("_declared", {})

    def checked(name: str, value: Any) -> Any:
        d = table.get(name)
        return value if d is None or value is None else coerce(owner, d, value)

    def current(name: str) -> Any:
        try:
            return checked(name, node.get_parameter(name).value)
        except ParameterUninitializedException:    # declared by type, with no default
            return None

    def named(error: Exception) -> str:
        """The one error format, ``<node>.<name>: <problem>``: a message of ``build`` that
        starts with its parameters' names (``mode: ...``, ``start_x, start_y: ...``) gets the
        node's name in front; one naming no parameter, ``<node>: <problem>``."""
        text = str(error)
        if text.startswith(f"{owner}."):
            return text
        head, sep, _rest = text.partition(": ")
        if sep and all(n.strip() in table or node.has_parameter(n.strip())
                       for n in head.split(",")):
            return f"{owner}.{text}"
        return f"{owner}: {text}"

    unknown = unknown_overrides(node)
    if unknown:
        raise ParameterError(f"{owner}: unknown parameter {unknown[0]!r} (not one of the "
                             "node's; see config/hovercraft.yaml)")
    try:
        config = build(current)
    except (ParameterError, ValueError) as e:
        raise ParameterError(named(e)) from e

    def as_declared(params: list[Parameter]) -> list[Parameter]:
        """An integer set where a double is declared becomes that double (so that the
        parameter keeps its type); the rest is checked in on_set."""
        out = []
        for p in params:
            d = table.get(p.name)
            if d is not None and d.type is float and p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    def on_set(params: list[Parameter]) -> SetParametersResult:
        try:
            proposed = {p.name: checked(p.name, p.value) for p in params}

            def get(name: str) -> Any:
                return proposed[name] if name in proposed else current(name)

            build(get)
        except (ParameterError, ValueError) as e:
            return SetParametersResult(successful=False, reason=named(e))
        return SetParametersResult(successful=True)

    def on_applied(_params: list[Parameter]) -> None:
        if apply is not None:
            apply(build(current))

    node.add_pre_set_parameters_callback(as_declared)
    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(on_applied)
    return config


def retune(target: object, fresh: object, attributes: Sequence[str]) -> None:
    """Copy the gains ``attributes`` of a freshly built filter onto ``target``, which keeps
    its state (integral, last sample): how a run-time parameter change reaches a core."""
    for name in attributes:
        setattr(target, name, getattr(fresh, name))
