"""The optic-flow sets the autopilot can use: an unusable set and a frozen eye read as no set.

Two rules, one kernel each, applied where a set enters the autopilot's cores (the batch
autopilot's tick, :func:`~hovercraft_autopilot.autopilot.autopilot_tick`; the nodes: the
input guard and the intersaccadic node):

* **an unusable set** (:func:`usable_set`): a set in which a facet reads a value that is not
  finite or is negative is no set.  The nodes' input guard drops such a facet's message
  (:func:`~hovercraft_autopilot.messages.read_range`), so its set never completes and
  neither core gets it; the batch autopilot drops the set as a whole by the same rule, so
  that an eye whose facets read NaN (PX4's failure ``off``) stops the craft in the batch
  engine as in the graph: the intersaccadic command lapses in the arbiter and the craft
  coasts to rest.
* **a frozen eye** (:func:`frozen_set`, beyond the paper, off by default): a set that is,
  bit for bit, the same as each of the last ``stuck_refreshes`` sets, with a facet that
  does not read 0, is frozen, and the intersaccadic regulators do not take it (the saccade
  generator still does: with no intersaccadic command the arbiter commands no
  translation, so a saccade only turns the craft where it is).  What a real eye's frozen
  output looks like: the LMS's microcontroller hangs or its bus stops refreshing, and the
  last values it sent are read again and again, all eight at once.  One facet repeating
  is no sign of it: an LMS holds its reading until the next contrast has crossed its two
  photoreceptors (the black box of Table III), so on the ideal craft 13 % of the non-zero
  facet readings equal the refresh before bit for bit (11,939 of 89,480, the 55 paper
  flights, 60 s each).  Whole sets do not: 42 of 23,169 sets equal the one before, 2 the
  two before, none the three before; with 30 % of the readings lost (held: the
  simulator's ``eye_drop_rate``) 98 equal the two before and 25 the three before.  An
  all-silent set (every facet 0: no contrast in view, textureless walls or walls out of
  range) is not frozen: an eye stuck at 0 cannot be told from it and is left to the
  silent-facet rules.  A frozen set stops the craft (fail safe) rather than flying on what
  is left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hovercraft_autopilot.compiled import kernel
from hovercraft_autopilot.facets import N_FACETS
from hovercraft_autopilot.params import param, validate
from hovercraft_autopilot.records import Layout, RecordedParams


@dataclass(frozen=True)
class EyeCheckParams:
    """The frozen-eye detector; the default is off (the paper's autopilot has none)."""

    stuck_refreshes: int = param(0, "an optic-flow set equal, bit for bit, to each of the "
                                 "last this many sets (not all 0) is frozen: the "
                                 "intersaccadic regulators do not take it (0: off; beyond "
                                 "the paper)", "", 0, 1000)

    def __post_init__(self) -> None:
        validate(self)


#: the detector's parameter record: :class:`EyeCheckParams`' fields by name
PARAMS = Layout(EyeCheckParams)
#: its state: the last usable set [rad/s] and how many sets in a row have repeated it, and
#: the sets found frozen and unusable (counts)
STATE = np.dtype([("last", np.float64, (N_FACETS,)), ("repeats", np.int64),
                  ("frozen", np.int64), ("unusable", np.int64)])


@kernel(borrowed=True)
def usable_set(st: np.void, of: np.ndarray) -> bool:
    """Whether every facet of the set ``of`` [rad/s] is finite and not negative (the input
    guard's rule for a value, :func:`~hovercraft_autopilot.messages.read_range`, which also
    drops a reading above its message's ``max_range``: the batch engine's readings carry
    none); an unusable set is counted in ``st`` (:data:`STATE`)."""
    for f in range(N_FACETS):
        v = of[f]
        if not (math.isfinite(v) and v >= 0.0):
            st["unusable"] += 1
            return False
    return True


@kernel(borrowed=True)
def frozen_set(st: np.void, prm: np.void, of: np.ndarray) -> bool:
    """Whether the usable set ``of`` [rad/s] is frozen (the module docstring): updates the
    repeat count in ``st`` (:data:`STATE`) with the parameters ``prm`` (:data:`PARAMS`);
    always False when the detector is off."""
    n = prm["stuck_refreshes"]
    if n <= 0:
        return False
    last = st["last"]
    same = True
    silent = True
    for f in range(N_FACETS):
        v = of[f]
        if v != last[f]:
            same = False
        if v != 0.0:
            silent = False
        last[f] = v
    st["repeats"] = st["repeats"] + 1 if same and not silent else 0
    frozen = st["repeats"] >= n
    if frozen:
        st["frozen"] += 1
    return frozen


class EyeCheck:
    """The frozen-eye detector of one consumer of optic-flow sets (a node): its state and
    parameters, :func:`frozen_set` on each set in stamp order."""

    def __init__(self, params: EyeCheckParams | None = None) -> None:
        self.params = params or EyeCheckParams()
        self._states = np.zeros(1, STATE)
        #: the state (:data:`STATE`)
        self.state = self._states[0]

    params = RecordedParams(PARAMS)

    @property
    def frozen(self) -> int:
        """Sets found frozen so far."""
        return int(self.state["frozen"])

    def is_frozen(self, of) -> bool:
        """:func:`frozen_set` of the set ``of`` (8 values [rad/s], FACET_NAMES order)."""
        return bool(frozen_set_row(self._states, self._records,
                                   np.asarray(of, dtype=np.float64)))


@kernel(borrowed=True)
def frozen_set_row(states: np.ndarray, prms: np.ndarray, of: np.ndarray) -> bool:
    """:func:`frozen_set` on the first record of ``states`` and of ``prms`` (arrays of one:
    the call from Python)."""
    return frozen_set(states[0], prms[0], of)


__all__ = ["PARAMS", "STATE", "EyeCheck", "EyeCheckParams", "frozen_set", "usable_set"]
