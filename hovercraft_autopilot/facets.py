"""The 8 facets of the hovercraft's minimalistic compound eye (paper Fig. 1c, Table III).

Azimuths follow REP 103: measured counter-clockwise from the body's forward axis, so
positive azimuths look to the LEFT.  Each local motion sensor (LMS) reports the optic flow
magnitude in its preferred direction (front-to-back image motion), so a forward
translation gives positive readings on both sides; this is the quantity Eqs. 5, 8 and 12-15
of the paper use ("omega^m").
"""

from __future__ import annotations

import math

#: Facet names in their fixed order; every OF vector in this package uses this order.
FACET_NAMES: tuple[str, ...] = (
    "left_15", "right_15", "left_30", "right_30",
    "left_45", "right_45", "left_90", "right_90",
)
#: Azimuth of each facet [rad], same order as :data:`FACET_NAMES`.
FACET_AZIMUTHS: tuple[float, ...] = tuple(
    math.radians(a) for a in (15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 90.0, -90.0)
)
N_FACETS = len(FACET_NAMES)

# Indices, for readability in the cores.
L15, R15, L30, R30, L45, R45, L90, R90 = range(N_FACETS)

