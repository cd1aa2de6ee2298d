"""Priority arbitration of thrust commands (Fig. 2b's subsumption), as a plain core.

Like ``twist_mux``: each input has a priority and a timeout and is live while its newest
command is no older than the timeout; each lock has a priority and, while engaged, masks
every input of lower priority.  Unlike twist_mux, arbitration is per axis (surge force,
sway force, yaw torque), so the heading lock can own the yaw torque while the intersaccadic
regulator owns the translation, and the output is zero on every axis that no live input
commands.  An input marked ``required`` must be live for anything to be commanded at all:
a hovercraft that cannot hold its heading must not keep thrusting.

The paper's order: the heading lock (yaw, required) above the saccadic lock, which masks
the intersaccadic regulator (surge and sway) while a saccade is in progress.

Beyond the paper, off by default: a battery cut-off (:class:`BatteryParams`).  Every force
is K_T U_batt u (Eq. 1), so a sagging battery takes the forces' authority away while the
autopilot, which assumes its nominal U_batt, commands as before; below the cut-off voltage
``battery.cutoff`` (the battery's reading: the simulator's ``battery`` topic, a
sensor_msgs/BatteryState) the arbiter commands no translation (fx = fy = 0) and the heading
lock's torque goes on, so the craft coasts to rest under friction, as with a dead eye.
The cut-off latches (:func:`battery_cut`): a LiPo's voltage recovers when its load drops,
and the craft must not start again on that recovery.  No reading yet: no cut-off.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.intersaccadic import INHIBIT_MODES
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import FLAGS, Layout
from hovercraft_autopilot.thrusters import ZERO, Command
from hovercraft_autopilot.timing import StampedBuffer

AXES = ("fx", "fy", "tz")

# -- the arbiter's records (:func:`arbitrate_held`'s arrays) --------------------------------

#: an input (:class:`InputSpec`): priority, timeout [s], the axes it commands (a flag per
#: axis of :data:`AXES`), required, strict
INPUT = np.dtype([("priority", np.float64), ("timeout", np.float64), ("axes", FLAGS, (3,)),
                  ("required", np.bool_), ("strict", np.bool_)])
#: what an input offers at the arbitration time: whether it holds a command, its stamp [s]
#: and the command (fx, fy, tz) [N, N, N m]
HELD = np.dtype([("held", np.bool_), ("stamp", np.float64), ("command", np.float64, (3,))])
#: a lock (:class:`LockSpec`): priority, timeout [s] (0: never expires)
LOCK = np.dtype([("priority", np.float64), ("timeout", np.float64)])
#: a lock's newest state (its stamp [s], engaged or not) and, written by
#: :func:`arbitrate_held`, whether it is engaged and not expired at the arbitration time
LOCK_STATE = np.dtype([("stamp", np.float64), ("on", np.bool_), ("engaged", np.bool_)])
#: an arbitration's result: the command (fx, fy, tz) and each axis's winning input (-1:
#: none)
RESULT = np.dtype([("command", np.float64, (3,)), ("source", np.int64, (3,))])


@dataclass(frozen=True)
class BatteryParams:
    """The battery cut-off (the module docstring); the default is off (the paper has none)."""

    cutoff: float = param(0.0, "battery voltage below which the arbiter commands no "
                          "translation, latched (0: off; beyond the paper; a 2S LiPo at "
                          "3.5 V a cell: 7.0 V)", "V", 0.0, 100.0)

    def __post_init__(self) -> None:
        validate(self)


#: the battery cut-off's parameter record: :class:`BatteryParams`' fields by name
BATTERY = Layout(BatteryParams)
#: its state: the newest battery reading [V] (NaN: none yet) and whether the cut-off has
#: latched
BATTERY_STATE = np.dtype([("voltage", np.float64), ("cut", np.bool_)])


@kernel(borrowed=True)
def battery_cut(st: np.void, prm: np.void) -> bool:
    """Whether the cut-off holds (``st``: :data:`BATTERY_STATE`, ``prm``: :data:`BATTERY`):
    latched once the reading [V] is below ``cutoff`` > 0."""
    cutoff = prm["cutoff"]
    if cutoff > 0.0 and st["voltage"] < cutoff:
        st["cut"] = True
    return st["cut"]


def input_records(specs: list[InputSpec]) -> np.ndarray:
    """The :data:`INPUT` records of ``specs``, in their order."""
    out = np.zeros(len(specs), INPUT)
    for rec, spec in zip(out, specs, strict=True):
        rec["priority"] = spec.priority
        rec["timeout"] = spec.timeout
        rec["axes"] = [a in spec.axes for a in AXES]
        rec["required"] = spec.required
        rec["strict"] = spec.strict
    return out


def lock_records(specs: list[LockSpec]) -> np.ndarray:
    """The :data:`LOCK` records of ``specs``, in their order."""
    out = np.zeros(len(specs), LOCK)
    for rec, spec in zip(out, specs, strict=True):
        rec["priority"] = spec.priority
        rec["timeout"] = spec.timeout
    return out


@dataclass(frozen=True)
class InputSpec:
    """One command source."""

    name: str
    priority: int                       #: 0..255, higher wins
    timeout: float                      #: [s], > 0
    axes: tuple[str, ...] = AXES        #: the axes this source commands
    required: bool = False
    #: use only commands stamped strictly before the arbitration time (for a source that
    #: publishes at another rate than the control period: see hovercraft_autopilot.timing)
    strict: bool = False

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 255:
            raise ParameterError(f"arbiter input {self.name!r}: priority {self.priority!r} "
                                 "not in 0..255")
        if not (self.timeout > 0.0 and math.isfinite(self.timeout)):
            raise ParameterError(f"arbiter input {self.name!r}: timeout {self.timeout!r} must be "
                                 "a positive number of seconds")
        bad = [a for a in self.axes if a not in AXES]
        if bad or not self.axes:
            raise ParameterError(f"arbiter input {self.name!r}: axes {list(self.axes)!r} must be "
                                 f"a non-empty subset of {list(AXES)}")


@dataclass(frozen=True)
class LockSpec:
    """A lock: while engaged it masks inputs of lower priority.  timeout 0: never expires."""

    name: str
    priority: int
    timeout: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 255:
            raise ParameterError(f"arbiter lock {self.name!r}: priority {self.priority!r} "
                                 "not in 0..255")
        if not (self.timeout >= 0.0 and math.isfinite(self.timeout)):
            raise ParameterError(f"arbiter lock {self.name!r}: timeout {self.timeout!r} must be "
                                 ">= 0 s")


#: The active-source texts of the zero commands an arbiter publishes on its own: when every
#: command has stopped (the stall watchdog), and when it shuts down.
STALLED = "idle (stalled)"
SHUT_DOWN = "idle (shut down)"


@dataclass
class Arbitration:
    """Result of one arbitration: the command and, per axis, the winning source or None."""

    command: Command
    sources: dict[str, str | None] = field(default_factory=dict)
    reason: str = ""
    #: the locks engaged (and not expired) at the arbitration time
    engaged: tuple[str, ...] = ()

    def describe(self) -> str:
        """A short text for the latched active-source topic, e.g. 'fx,fy:intersaccadic tz:...'
        (:func:`describe_sources`)."""
        return describe_sources(self.sources, self.reason)


def describe_sources(sources: Mapping[str, str | None], reason: str = "") -> str:
    """The active-source text of an arbitration: ``idle (<reason>)`` when it commanded
    zero for ``reason``, else the axes each source won, e.g. 'fx,fy:intersaccadic
    tz:heading_lock' (``sources``: the winner of each axis of :data:`AXES`, None: none),
    'idle' when none won."""
    if reason:
        return f"idle ({reason})"
    by_source: dict[str, list[str]] = {}
    for axis in AXES:
        src = sources.get(axis)
        if src is not None:
            by_source.setdefault(src, []).append(axis)
    if not by_source:
        return "idle"
    return " ".join(f"{','.join(axes)}:{src}" for src, axes in by_source.items())


class ThrustArbiter:
    """Holds the newest command of each input and the state of each lock."""

    def __init__(self, inputs: list[InputSpec], locks: list[LockSpec] | None = None) -> None:
        names = [i.name for i in inputs] + [lk.name for lk in (locks or [])]
        if len(set(names)) != len(names):
            raise ParameterError(f"arbiter: duplicate input or lock name in {names!r}")
        self.inputs = {i.name: i for i in inputs}
        self.locks = {lk.name: lk for lk in (locks or [])}
        self._input_records = input_records(inputs)
        self._cmd: dict[str, StampedBuffer[Command]] = {n: StampedBuffer() for n in self.inputs}
        self._lock: dict[str, tuple[float, bool]] = {}

    def submit(self, name: str, stamp: float, command: Command) -> bool:
        """Record ``command`` from input ``name`` stamped ``stamp`` [s]; False if refused
        (unknown input, non-finite values, or older than the one held)."""
        if name not in self.inputs or not command.is_finite() or not math.isfinite(stamp):
            return False
        return self._cmd[name].push(stamp, command)

    def set_lock(self, name: str, stamp: float, engaged: bool) -> bool:
        """Record lock ``name``'s state at ``stamp`` [s]; False if unknown."""
        if name not in self.locks or not math.isfinite(stamp):
            return False
        self._lock[name] = (stamp, bool(engaged))
        return True

    def current(self, name: str, now: float) -> tuple[float, Command] | None:
        """The (stamp, command) of input ``name`` usable at ``now`` [s], live or not
        (:func:`~hovercraft_autopilot.timing.ring_usable`)."""
        return self._cmd[name].usable(now, self.inputs[name].strict)

    def live(self, name: str, now: float) -> bool:
        """Whether input ``name`` has a command no older than its timeout at ``now`` [s]."""
        held = self.current(name, now)
        return held is not None and bool(input_live(float(now), True, held[0],
                                                    self.inputs[name].timeout))

    def engaged(self, now: float) -> tuple[str, ...]:
        """The names of the locks engaged and not expired at ``now`` [s]
        (:func:`lock_engaged`)."""
        return tuple(name for name, (stamp, on) in self._lock.items()
                     if lock_engaged(float(now), on, stamp, self.locks[name].timeout))

    def arbitrate(self, now: float) -> Arbitration:
        """The command to apply at ``now`` [s] (the rules: :func:`arbitrate_held`)."""
        specs = list(self.inputs.values())
        held = np.zeros(len(specs), HELD)
        for rec, spec in zip(held, specs, strict=True):
            offered = self.current(spec.name, now)
            if offered is not None:
                rec["held"] = True
                rec["stamp"] = offered[0]
                rec["command"] = [offered[1].fx, offered[1].fy, offered[1].tz]
        names = list(self._lock)
        locks = lock_records([self.locks[name] for name in names])
        states = np.zeros(len(names), LOCK_STATE)
        for rec, name in zip(states, names, strict=True):
            rec["stamp"], rec["on"] = self._lock[name]
        command = np.zeros(len(AXES))
        source = np.zeros(len(AXES), dtype=np.int64)
        missing = arbitrate_held(float(now), self._input_records, held, locks, states, command,
                                 source)
        engaged = tuple(name for name, rec in zip(names, states, strict=True) if rec["engaged"])
        if missing >= 0:
            return Arbitration(ZERO, dict.fromkeys(AXES), f"{specs[missing].name} not live",
                               engaged)
        return Arbitration(Command(*command.tolist()),
                           {a: specs[j].name if j >= 0 else None
                            for a, j in zip(AXES, source.tolist(), strict=True)},
                           "", engaged)


@kernel
def input_live(now: float, held: bool, stamp: float, timeout: float) -> bool:
    """Whether an input is live at ``now`` [s]: it ``held`` a command, stamped ``stamp``
    [s], no older than its ``timeout`` [s]."""
    return held and now - stamp <= timeout


@kernel
def lock_engaged(now: float, on: bool, stamp: float, timeout: float) -> bool:
    """Whether a lock set ``on`` at ``stamp`` [s] is engaged at ``now`` [s]: on and not
    expired (``timeout`` [s]; 0: never expires)."""
    return on and (timeout == 0.0 or now - stamp <= timeout)


@kernel(borrowed=True)
def arbitrate_held(now: float, inputs: np.ndarray, held: np.ndarray, locks: np.ndarray,
                   lock_states: np.ndarray, command: np.ndarray, source: np.ndarray) -> int:
    """The arbitration rules at ``now`` [s]: the inputs (:data:`INPUT` records) and what
    each offers (:data:`HELD`), the locks (:data:`LOCK`) and their states
    (:data:`LOCK_STATE`, whose ``engaged`` it writes).  Fills ``command`` (fx, fy, tz) and
    ``source``, the winning input of each axis (-1: none; a :data:`RESULT`'s fields);
    returns the first required input that is not live (the command is then zero), else
    -1."""
    mask = -1.0
    for j in range(locks.shape[0]):
        on = lock_engaged(now, lock_states[j]["on"], lock_states[j]["stamp"],
                          locks[j]["timeout"])
        lock_states[j]["engaged"] = on
        if on and locks[j]["priority"] > mask:
            mask = locks[j]["priority"]
    for a in range(3):
        command[a] = 0.0
        source[a] = -1
    for i in range(inputs.shape[0]):
        if inputs[i]["required"] and not input_live(now, held[i]["held"], held[i]["stamp"],
                                                    inputs[i]["timeout"]):
            return i
    for i in range(inputs.shape[0]):
        priority = inputs[i]["priority"]
        if priority < mask or not input_live(now, held[i]["held"], held[i]["stamp"],
                                             inputs[i]["timeout"]):
            continue
        for a in range(3):
            # the best priority so far on the axis (-1: none)
            if inputs[i]["axes"][a] and (source[a] < 0
                                         or priority > inputs[source[a]]["priority"]):
                command[a] = held[i]["command"][a]
                source[a] = i
    return -1


def saccade_lock_priority(inhibit: str = "outputs") -> int:
    """Priority of the saccade lock for the intersaccadic layer's ``inhibit`` mode
    (:class:`~hovercraft_autopilot.intersaccadic.IntersaccadicParams`): above the
    intersaccadic input (150 > 100) with ``outputs``, where the lock masks the regulator's
    commands in the arbiter; below it (50) with a set-point mode, where the regulator itself
    reacts to the lock through its set-points and its commands must pass."""
    if inhibit not in INHIBIT_MODES:
        raise ParameterError(f"intersaccadic inhibit: {inhibit!r} is not one of "
                             f"{', '.join(INHIBIT_MODES)}")
    return 150 if inhibit == "outputs" else 50


def paper_arbiter(control_period: float = 0.01, of_period: float = 1.0 / 12.0,
                  saccade_lock_priority: int = 150) -> ThrustArbiter:
    """The subsumption order of Fig. 2b with timeouts scaled to the input rates.

    heading_lock: yaw torque, priority 200, required, timeout 1.5 control periods (zero
    thrust from the second period without a yaw command);
    saccade lock: priority 150; intersaccadic: surge and sway, priority 100, timeout
    2.5 OF periods (it publishes at the 12 Hz OF rate).
    """
    return ThrustArbiter(
        [InputSpec("heading_lock", 200, 1.5 * control_period, ("tz",), required=True),
         InputSpec("intersaccadic", 100, 2.5 * of_period, ("fx", "fy"), strict=True)],
        [LockSpec("saccade", saccade_lock_priority, 0.0)],
    )
