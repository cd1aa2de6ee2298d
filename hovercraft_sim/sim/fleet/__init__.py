"""The fleet engine: many flights of the model at once.

:func:`fly_fleet` flies N starts and seeds in one world (:mod:`.engine`) by the compiled
flight loop (:mod:`.loop`), which calls the model's own kernels for each craft.
"""

from hovercraft_sim.sim.fleet.engine import FleetFlight, fly_fleet

__all__ = ["FleetFlight", "fly_fleet"]
