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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.errors import ParameterError
from hovercraft_autopilot.intersaccadic import INHIBIT_MODES
from hovercraft_autopilot.thrusters import ZERO, Command
from hovercraft_autopilot.timing import StampedBuffer

AXES = ("fx", "fy", "tz")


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
        """A short text for the latched active-source topic, e.g. 'fx,fy:intersaccadic tz:...'."""
        if self.reason:
            return f"idle ({self.reason})"
        by_source: dict[str, list[str]] = {}
        for axis in AXES:
            src = self.sources.get(axis)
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
        return held is not None and now - held[0] <= self.inputs[name].timeout

    def engaged(self, now: float) -> tuple[str, ...]:
        """The names of the locks engaged and not expired at ``now`` [s]."""
        return tuple(name for name, (stamp, on) in self._lock.items()
                     if on and (self.locks[name].timeout == 0.0
                                or now - stamp <= self.locks[name].timeout))

    def arbitrate(self, now: float) -> Arbitration:
        """The command to apply at ``now`` [s] (the rules: :func:`arbitrate_held`)."""
        specs = list(self.inputs.values())
        n = len(specs)
        held = [self.current(spec.name, now) for spec in specs]
        locks = list(self._lock.items())
        lock_specs = [self.locks[name] for name, _ in locks]
        values = np.zeros(3)
        sources = np.full(3, -1, dtype=np.int64)
        engaged_flags = np.zeros(len(locks), dtype=np.bool_)
        missing = arbitrate_held(
            float(now), np.array([s.priority for s in specs], dtype=float),
            np.array([s.timeout for s in specs], dtype=float),
            np.array([[a in s.axes for a in AXES] for s in specs], dtype=np.bool_).reshape(n, 3),
            np.array([s.required for s in specs], dtype=np.bool_),
            np.array([h is not None for h in held], dtype=np.bool_),
            np.array([h[0] if h is not None else 0.0 for h in held], dtype=float),
            np.array([[h[1].fx, h[1].fy, h[1].tz] if h is not None else [0.0] * 3
                      for h in held], dtype=float).reshape(n, 3),
            np.array([lk.priority for lk in lock_specs], dtype=float),
            np.array([lk.timeout for lk in lock_specs], dtype=float),
            np.array([st for _, (st, _) in locks], dtype=float),
            np.array([on for _, (_, on) in locks], dtype=np.bool_), values, sources,
            engaged_flags)
        engaged = tuple(name for (name, _), on in zip(locks, engaged_flags, strict=True) if on)
        if missing >= 0:
            return Arbitration(ZERO, dict.fromkeys(AXES), f"{specs[missing].name} not live",
                               engaged)
        return Arbitration(Command(float(values[0]), float(values[1]), float(values[2])),
                           {a: specs[j].name if j >= 0 else None
                            for a, j in zip(AXES, sources.tolist(), strict=True)}, "", engaged)


@kernel(borrowed=True)
def arbitrate_held(now: float, priority: np.ndarray, timeout: np.ndarray, axes: np.ndarray,
                   required: np.ndarray, held: np.ndarray, stamps: np.ndarray,
                   commands: np.ndarray, lock_priority: np.ndarray, lock_timeout: np.ndarray,
                   lock_stamp: np.ndarray, lock_on: np.ndarray, values: np.ndarray,
                   sources: np.ndarray, engaged: np.ndarray) -> int:
    """The arbitration rules at ``now`` [s], on arrays: inputs i with their ``priority``,
    ``timeout`` [s], ``axes`` (n, 3) of fx, fy, tz, ``required`` flag, and the command
    they hold (``held``; its stamp [s] and (fx, fy, tz) [N, N, N m] row of ``commands``);
    locks j with their priority, timeout [s] (0: never expires), stamp [s] and state.
    Fills ``values`` (3,) with the command, ``sources`` (3,) with the winning input of
    each axis (-1: none) and ``engaged`` with the locks engaged and not expired; returns
    the first required input that is not live (the command is then zero), else -1."""
    mask = -1.0
    for j in range(lock_priority.shape[0]):
        on = lock_on[j] and (lock_timeout[j] == 0.0 or now - lock_stamp[j] <= lock_timeout[j])
        engaged[j] = on
        if on and lock_priority[j] > mask:
            mask = lock_priority[j]
    for a in range(3):
        values[a] = 0.0
        sources[a] = -1
    for i in range(priority.shape[0]):
        if required[i] and not (held[i] and now - stamps[i] <= timeout[i]):
            return i
    for i in range(priority.shape[0]):
        if priority[i] < mask or not held[i] or now - stamps[i] > timeout[i]:
            continue
        for a in range(3):
            # the best priority so far on the axis (-1: none)
            if axes[i, a] and (sources[a] < 0 or priority[i] > priority[sources[a]]):
                values[a] = commands[i, a]
                sources[a] = i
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
