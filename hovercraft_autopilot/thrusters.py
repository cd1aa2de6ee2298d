"""The hovercraft's actuators as the autopilot sees them (paper section 2.2, Table II).

Control signals are dimensionless fractions of full thrust, as in Eq. 1: u_f (surge, the
two rear thrusters together), u_s (sway, the lateral thrusters), u_psi (yaw, the rear
thrusters driven differentially).  Commands travel as forces and a torque in the body frame
(``geometry_msgs/WrenchStamped``), so that a real hovercraft's driver can map them onto its
own thrusters:

    F_x = 2 K_T U_batt u_f   [N],   F_y = K_T U_batt u_s   [N],   T_z = 2 K_T U_batt r u_psi [N m]

The lift fan follows the forward control signal as in Table II (printed: 42 % for u_f >= 0,
one percentage point less per percent of negative u_f, down to 36 % at u_f = -6 %;
``lift_fan_nominal``, ``lift_fan_min``, config/hovercraft.yaml).  While a body saccade is in
progress it is held at ``lift_fan_saccade``: section 3.2.1 reasons on the saccade's yaw
dynamics "under u_LiftFan = 36 %", and section 4.2 says the craft is forced to slow down
during the turn (see :func:`lift_fan_command`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import Layout


@dataclass(frozen=True)
class ThrusterParams:
    """Actuator constants of section 2.2."""

    k_t: float = param(0.094, "static gain thrust/voltage K_T", "N/V", 1e-6, 10.0)
    u_batt: float = param(8.2, "battery voltage U_batt", "V", 0.1, 100.0)
    arm: float = param(0.095, "moment arm r of the rear thrusters", "m", 1e-4, 10.0)
    lift_fan_nominal: float = param(0.42, "lift fan signal for u_f >= 0 (Table II)", "", 0.0, 1.0)
    lift_fan_min: float = param(0.36, "lift fan signal at u_f <= -6 % (Table II)", "", 0.0, 1.0)
    lift_fan_saccade: float = param(
        0.36, "lift fan signal while the saccade lock holds (3.2.1: 'Assuming tau_psi ~ 72 ms "
        "(under u_LiftFan = 36 %, see table II)'; 4.2: the signals 'are clamped to zero ... "
        "forcing the speed to decrease'); 0: follow u_f as between saccades", "", 0.0, 1.0)

    def __post_init__(self) -> None:
        validate(self)

    @property
    def surge_gain(self) -> float:
        """F_x per unit u_f [N]."""
        return 2.0 * self.k_t * self.u_batt

    @property
    def sway_gain(self) -> float:
        """F_y per unit u_s [N]."""
        return self.k_t * self.u_batt

    @property
    def yaw_gain(self) -> float:
        """T_z per unit u_psi [N m]."""
        return 2.0 * self.k_t * self.u_batt * self.arm


#: the actuators' parameter record: the gains (:attr:`ThrusterParams.surge_gain`,
#: ``sway_gain``, ``yaw_gain``, which K_T, U_batt and r enter through) and the lift fan's
#: fields by name
PARAMS = Layout(ThrusterParams, omit=("k_t", "u_batt", "arm"),
                derived={name: (np.float64, lambda p, name=name: getattr(p, name))
                         for name in ("surge_gain", "sway_gain", "yaw_gain")})


@dataclass(frozen=True)
class Command:
    """A thrust command in the body frame: forces [N] and torque [N m]."""

    fx: float = 0.0
    fy: float = 0.0
    tz: float = 0.0

    def is_finite(self) -> bool:
        """True when no field is NaN or infinite."""
        return all(v == v and abs(v) != float("inf") for v in (self.fx, self.fy, self.tz))


ZERO = Command()


def to_command(u_f: float, u_s: float, u_psi: float, p: ThrusterParams) -> Command:
    """Control signals [-] to forces and torque [N, N m]."""
    return Command(u_f * p.surge_gain, u_s * p.sway_gain, u_psi * p.yaw_gain)


def lift_fan_signal(u_f: float, p: ThrusterParams) -> float:
    """Table II: lift fan control signal [-] for a forward control signal ``u_f`` [-]."""
    return lift_fan(u_f, False, nominal=p.lift_fan_nominal, minimum=p.lift_fan_min,
                    during_saccade=0.0)


def lift_fan_command(u_f: float, saccade: bool, p: ThrusterParams) -> float:
    """The lift fan signal [-] the arbiter sends with a command: ``lift_fan_saccade`` while
    the saccade lock ``saccade`` holds (unless it is 0), Table II's law of ``u_f`` otherwise."""
    return lift_fan(float(u_f), bool(saccade), nominal=p.lift_fan_nominal,
                    minimum=p.lift_fan_min, during_saccade=p.lift_fan_saccade)


@kernel
def lift_fan(u_f: float, saccade: bool, nominal: float, minimum: float,
             during_saccade: float) -> float:
    """:func:`lift_fan_command` in the kernels' form (the :class:`ThrusterParams` fields
    ``lift_fan_nominal``, ``lift_fan_min``, ``lift_fan_saccade``) [-]."""
    if saccade and during_saccade > 0.0:
        return during_saccade
    return max(minimum, min(nominal, nominal + u_f))
