"""The fleet engine: many flights of the scalar model at once, as NumPy arrays.

:func:`fly_fleet` flies N starts and seeds in one world in lockstep (:mod:`.engine`); its
cores mirror the scalar ones concern by concern (:mod:`.dynamics`, :mod:`.world`,
:mod:`.autopilot`; the eye is :func:`hovercraft_sim.sim.eye.lms_readings` itself).
"""

from hovercraft_sim.sim.fleet.engine import FleetFlight, fly_fleet

__all__ = ["FleetFlight", "fly_fleet"]
