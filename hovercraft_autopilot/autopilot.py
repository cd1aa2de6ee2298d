"""The whole autopilot of Fig. 2b in one object, following the node graph's rules.

The ROS graph runs four nodes (saccade_generator, intersaccadic, heading_lock,
thrust_arbiter); the batch runner and the bag replay run this class instead.  It calls the
same cores in the same order and applies the same visibility rules
(:mod:`hovercraft_autopilot.timing`), so that for the same sensor readings the commands are
the same, bit for bit, as the nodes' in a lockstep run.  At each control tick t_k:

1. saccade_generator (triggered by the compass reading of t_k): takes the newest optic flow
   stamped before t_k (a saccade may fire), then the heading error of t_k gives the
   saccade lock; publishes the lock and the heading set-point of t_k;
2. heading_lock (gyro, compass and set-point of t_k): u_psi, sent as a yaw torque;
3. thrust_arbiter (heading-lock command of t_k, newest lock, newest intersaccadic command
   stamped before t_k): the wrench and the lift fan signal for [t_k, t_k+1);
4. intersaccadic (on each optic-flow set, stamped t_k): inhibited when the heading error of
   the set-point and compass stamped before t_k exceeds 2 deg; its command, stamped t_k,
   reaches the arbiter from the next tick on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from hovercraft_autopilot.arbiter import Arbitration, paper_arbiter, saccade_lock_priority
from hovercraft_autopilot.heading_lock import HeadingLock, HeadingLockParams
from hovercraft_autopilot.intersaccadic import (
    DualOFRegulator,
    IntersaccadicOutput,
    IntersaccadicParams,
)
from hovercraft_autopilot.saccade import SaccadeEvent, SaccadeGenerator, SaccadeParams
from hovercraft_autopilot.thrusters import Command, ThrusterParams, lift_fan_command, to_command
from hovercraft_autopilot.timing import StampedBuffer, eye_period, fresh_flow, inhibited


@dataclass(frozen=True)
class AutopilotParams:
    """All the autopilot's parameters (each group validates itself)."""

    intersaccadic: IntersaccadicParams = field(default_factory=IntersaccadicParams)
    saccade: SaccadeParams = field(default_factory=SaccadeParams)
    heading_lock: HeadingLockParams = field(default_factory=HeadingLockParams)
    thrusters: ThrusterParams = field(default_factory=ThrusterParams)


@dataclass
class TickOutput:
    """What the autopilot commands for one control period, and why."""

    command: Command
    lift_fan: float
    setpoint: float          #: heading set-point [rad]
    saccade_lock: bool
    u_f: float               #: arbitrated control signals [-]
    u_s: float
    u_psi: float
    arbitration: Arbitration
    heading_lock_tz: float = 0.0   #: the heading lock's own command [N m]
    saccade: SaccadeEvent | None = None
    intersaccadic: IntersaccadicOutput | None = None


class Autopilot:
    """Saccade generator, heading lock, intersaccadic regulator and arbiter, composed."""

    def __init__(self, initial_setpoint: float, params: AutopilotParams | None = None,
                 control_period: float = 0.01, t0: float = 0.0,
                 of_period: float = eye_period()) -> None:
        """``initial_setpoint`` [rad]; ``control_period`` [s]; flight start ``t0`` [s];
        ``of_period`` [s]: the eye's refresh period (the regulators' first step, the
        intersaccadic command's timeout in the arbiter)."""
        self.params = params or AutopilotParams()
        p = self.params
        self.control_period = control_period
        self.of_period = of_period
        self.saccades = SaccadeGenerator(initial_setpoint, p.saccade, t0)
        self.heading_lock = HeadingLock(p.heading_lock)
        self.intersaccadic = DualOFRegulator(p.intersaccadic, of_period)
        self.arbiter = paper_arbiter(
            control_period, of_period,
            saccade_lock_priority=saccade_lock_priority(p.intersaccadic.inhibit))
        self._of: StampedBuffer[tuple[float, ...]] = StampedBuffer()
        self._of_used: float = -math.inf
        self._setpoints: StampedBuffer[float] = StampedBuffer()
        self._headings: StampedBuffer[float] = StampedBuffer()

    def tick(self, t: float, yaw_rate: float, heading: float,
             of: Sequence[float] | None = None) -> TickOutput:
        """One control period at ``t`` [s]: gyro ``yaw_rate`` [rad/s], compass ``heading``
        [rad], and the 8 OF magnitudes [rad/s] if the eye refreshed at ``t``."""
        p = self.params
        # 1. saccade generator
        event = None
        newest = self._of.before(t)
        if newest is not None and fresh_flow(newest[0], self._of_used, t):
            self._of_used = newest[0]
            event = self.saccades.on_optic_flow(newest[0], newest[1])
        lock = self.saccades.on_heading(heading)
        setpoint = self.saccades.setpoint
        # 2. heading lock
        u_psi_cmd = self.heading_lock.update(setpoint, heading, yaw_rate, self.control_period)
        hl_cmd = to_command(0.0, 0.0, u_psi_cmd, p.thrusters)
        self.arbiter.submit("heading_lock", t, hl_cmd)
        self.arbiter.set_lock("saccade", t, lock)
        # 3. arbiter
        result = self.arbiter.arbitrate(t)
        cmd = result.command
        u_f = cmd.fx / p.thrusters.surge_gain
        lift = lift_fan_command(u_f, "saccade" in result.engaged, p.thrusters)
        # 4. intersaccadic, on a new OF set
        isi_out = None
        if of is not None:
            of_t = tuple(float(v) for v in of)
            self._of.push(t, of_t)
            sp = self._setpoints.before(t)
            hd = self._headings.before(t)
            clamp = inhibited(None if sp is None else sp[1], None if hd is None else hd[1],
                              p.saccade.saccade_end_error)
            isi_out = self.intersaccadic.update(t, of_t, clamp)
            self.arbiter.submit("intersaccadic", t,
                                to_command(isi_out.u_f, isi_out.u_s, 0.0, p.thrusters))
        self._setpoints.push(t, setpoint)
        self._headings.push(t, heading)
        return TickOutput(cmd, lift, setpoint, lock, u_f, cmd.fy / p.thrusters.sway_gain,
                          cmd.tz / p.thrusters.yaw_gain, result, hl_cmd.tz, event, isi_out)
