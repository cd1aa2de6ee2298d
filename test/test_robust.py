"""The robust autopilot (config/robust.yaml), which goes beyond the paper: its mechanisms
one by one, the textureless walls the eye honours, the fleet mirror of both, and the
targets of a real craft (docs/model.md, "Beyond the paper")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_fleet import assert_same_flight

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.facets import FACET_AZIMUTHS, L15, L30, L45, L90, R15, R30, R45, R90
from hovercraft_autopilot.intersaccadic import DualOFRegulator, IntersaccadicParams
from hovercraft_autopilot.saccade import SaccadeGenerator, SaccadeParams, trigger_signal
from hovercraft_sim.data.config import load_params
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.sim.simulator import Simulator
from hovercraft_sim.world import StartPose, VectorWorld, load_world, world_from_dict
from hovercraft_sim.world.generator import NEW_WORLDS, PAPER_WORLDS

ROOT = Path(__file__).resolve().parents[1]
ROBUST = ROOT / "config" / "robust.yaml"
DEG = math.pi / 180.0


# ---------------------------------------------------------------------------------------------
# Each mechanism, off by default


def test_every_mechanism_is_off_in_the_paper_reading() -> None:
    s, i = SaccadeParams(), IntersaccadicParams()
    assert (s.trigger_one_facet, s.brake_time) == (False, 0.0)
    assert (s.loop_limit, s.side_weight_90, s.loop_memory) == (0.0, 0.0, 0.0)
    assert (s.silent_flow, s.opening_ratio, s.opening_amplitude) == (0.0, 0.0, 0.0)
    assert s.creep_ratio == 0.0
    assert i.blind_u_f_max >= i.u_f_max


def test_robust_yaml_turns_mechanisms_on_and_senses_nothing_else() -> None:
    """robust.yaml sets only autopilot nodes' values (the craft and its eye stay the
    default ones: it senses OF, gyro and compass only)."""
    sim, ap = load_params(ROBUST)
    default_sim, default_ap = load_params(None)
    assert sim == default_sim
    assert ap != default_ap
    assert ap.saccade.brake_time > 0.0
    assert ap.saccade.loop_limit > 0.0 and ap.saccade.side_weight_90 > 0.0
    assert ap.saccade.silent_flow > 0.0 and ap.saccade.opening_ratio > 0.0
    assert ap.saccade.opening_amplitude > 0.0 and ap.saccade.loop_memory > 0.0
    assert ap.saccade.creep_ratio > 0.0
    assert ap.intersaccadic.u_f_max < default_ap.intersaccadic.u_f_max


def of_vector(**readings: float) -> list[float]:
    of = [0.0] * 8
    names = {"l15": L15, "r15": R15, "l30": L30, "r30": R30, "l45": L45, "r45": R45,
             "l90": L90, "r90": R90}
    for k, v in readings.items():
        of[names[k]] = v
    return of


def test_trigger_one_facet_doubles_a_lone_reading() -> None:
    assert trigger_signal(0.2, 0.0, "inverse_ttc") == pytest.approx(0.4)
    assert trigger_signal(0.2, 0.0, "inverse_ttc", one_facet=True) == pytest.approx(0.8)
    assert trigger_signal(0.2, 0.1, "sum", one_facet=True) == pytest.approx(0.3)
    # a baffle's tip in one facet only: fires with the mechanism, not without
    of = of_vector(l15=0.2, l30=0.3, r30=0.1, r45=0.2, l45=0.1)
    plain = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False))
    robust = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False,
                                                      trigger_one_facet=True))
    assert plain.on_optic_flow(5.0, of) is None
    assert robust.on_optic_flow(5.0, of) is not None


def test_brake_time_holds_the_lock_then_turns() -> None:
    p = SaccadeParams(startup_as_saccade=False, brake_time=0.5)
    gen = SaccadeGenerator(90 * DEG, p)
    fire = of_vector(l15=0.3, r15=0.3, r45=0.5, l45=0.1)
    event = gen.on_optic_flow(5.0, fire)
    assert event is not None and event.amplitude == pytest.approx(90 * DEG, abs=1e-9)
    assert gen.setpoint == pytest.approx(90 * DEG)          # still braking
    assert gen.on_heading(90 * DEG) is True                  # the lock holds meanwhile
    quiet = of_vector()
    gen.on_optic_flow(5.4, quiet)
    assert gen.setpoint == pytest.approx(90 * DEG)
    gen.on_optic_flow(5.5, quiet)                            # due: the turn starts
    assert gen.setpoint == pytest.approx(event.setpoint_after)
    assert gen.last_trigger == 5.5                           # ISI from the turn
    assert gen.on_heading(event.setpoint_after) is False


def test_side_weight_90_lets_the_side_facets_choose_the_open_side() -> None:
    """Both +-45 deg facets on the same front wall, the right side wall near: the paper's
    rule turns right (its tie goes to -1), the weighted one turns away from the near wall."""
    of = of_vector(l15=0.4, r15=0.4, l45=0.3, r45=0.3, l90=0.2, r90=0.8)
    plain = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False))
    weighted = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False,
                                                        side_weight_90=1.0))
    assert plain.on_optic_flow(5.0, of).side == -1
    assert weighted.on_optic_flow(5.0, of).side == 1


def loop_of() -> list[float]:
    """A wall ahead, the left side nearer (the paper's side: turn right)."""
    return of_vector(l15=0.4, r15=0.4, l45=0.5, r45=0.45)


def test_loop_limit_flips_the_saccade_that_would_close_a_loop() -> None:
    """Three right turns of 90 deg under a 200 deg bound: the third turns left instead."""
    plain = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False))
    p = SaccadeParams(startup_as_saccade=False, loop_limit=200 * DEG)
    gen = SaccadeGenerator(90 * DEG, p)
    for k in range(3):
        for g in (plain, gen):
            g.on_optic_flow(5.0 * (k + 1), loop_of())
            g.on_heading(g.setpoint)                        # each turn done
    assert [e.side for e in plain.events] == [-1, -1, -1]
    assert [e.side for e in gen.events] == [-1, -1, 1]
    assert [round(math.degrees(e.amplitude)) for e in gen.events] == [-90, -90, 90]
    assert gen.turned == pytest.approx(-90 * DEG)


def test_loop_memory_forgets_the_turns_of_a_long_corridor() -> None:
    """The same three right turns 5 s apart under the same bound: with a memory of 5 s the
    total decays by e^-1 between two saccades, -90 - 90 / e - 90 / e^2 = -135 deg stays
    within 200 deg and the third turns right as the paper's; with 100 s it turns left."""
    short = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False,
                                                     loop_limit=200 * DEG, loop_memory=5.0))
    long = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False,
                                                    loop_limit=200 * DEG, loop_memory=100.0))
    for k in range(3):
        for g in (short, long):
            g.on_optic_flow(5.0 * (k + 1), loop_of())
            g.on_heading(g.setpoint)
    assert [e.side for e in short.events] == [-1, -1, -1]
    assert [e.side for e in long.events] == [-1, -1, 1]
    e1 = math.exp(-1.0)
    assert short.turned == pytest.approx(-90 * DEG * (1.0 + e1 + e1 * e1))


def test_silent_flow_bounds_the_incidence_of_a_silent_30_deg_facet() -> None:
    """A wall straight ahead seen by a slow craft that sways: the -30 deg facet's flow
    falls under its band and reads 0.  Eq. 15 then gives 60 deg whatever the wall; with
    silent_flow the silent facet counts as reading that much, so the estimate is the least
    oblique one the readings allow."""
    of = of_vector(l15=0.4, r15=0.4, l30=0.43, r30=0.0, l45=0.3, r45=0.31)
    plain = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False))
    bounded = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False,
                                                       silent_flow=0.218))
    e_plain, e_bounded = plain.on_optic_flow(5.0, of), bounded.on_optic_flow(5.0, of)
    assert math.degrees(e_plain.incidence) == pytest.approx(-60.0)
    expected = -math.atan((0.43 - 0.218) / ((0.43 + 0.218) * math.tan(30 * DEG)))
    assert e_bounded.incidence == pytest.approx(expected)
    assert math.degrees(e_bounded.incidence) == pytest.approx(-29.6, abs=0.1)
    # never beyond the reading that is there (no sign flip), and both silent: Eq. 15's 0
    low = of_vector(l15=0.4, r15=0.4, l30=0.1, r30=0.0, l45=0.3, r45=0.31)
    assert SaccadeGenerator(90 * DEG, bounded.params).on_optic_flow(5.0, low).incidence == 0.0


def opening_flight(p: SaccadeParams) -> SaccadeGenerator:
    """Under a wall on the left (L90 high), then past its end (L90 silent) to a wall
    ahead whose +-45 deg readings favour a right turn (the left side nearer)."""
    gen = SaccadeGenerator(0.0, p)
    for k in range(12):                                       # 1 s beside the wall
        gen.on_optic_flow(4.0 + k / 12, of_vector(l90=1.6, r90=0.5))
    gen.on_optic_flow(5.05, of_vector(l90=0.0, r90=0.5))     # the wall has ended
    gen.on_optic_flow(5.2, of_vector(l15=0.4, r15=0.4, l45=0.5, r45=0.45, r90=0.5))
    return gen


def test_opening_ratio_turns_towards_the_wall_that_has_just_ended() -> None:
    """The S-turn's first baffle: the craft flies under it, past its end, to the right
    wall; the paper's side rule turns right (the left +-45 deg facet is nearer), the opening
    rule turns left, into the gap where the left wall ended."""
    plain = opening_flight(SaccadeParams(startup_as_saccade=False))
    p = SaccadeParams(startup_as_saccade=False, opening_ratio=2.0, opening_floor=0.01)
    gen = opening_flight(p)
    assert [e.side for e in plain.events] == [-1]
    assert [e.side for e in gen.events] == [1]
    assert gen.peaks[0] == 0.0 and math.isnan(gen.peaks[2])   # forgotten at the turn
    # a floor over the left wall's peak: no opening (the far wall read at the band's bottom)
    floored = opening_flight(SaccadeParams(startup_as_saccade=False, opening_ratio=2.0,
                                           opening_floor=1.0))
    assert [e.side for e in floored.events] == [-1]
    # a short memory forgets the wall: the paper's choice again
    short = opening_flight(SaccadeParams(startup_as_saccade=False, opening_ratio=2.0,
                                         opening_floor=0.01, opening_memory=0.05))
    assert [e.side for e in short.events] == [-1]


def test_opening_amplitude_turns_at_least_that_far_towards_the_opening() -> None:
    """The same flight: Eq. 15's incidence of the frontal wall (the +-30 deg facets read 0,
    i_hat 0) gives a turn of turn_base, 90 deg; with the floor at 110 deg the saccade the
    opening rule chose turns 110 deg, capped by max_amplitude; a saccade whose side the
    opening rule did not choose keeps Eq. 15's amplitude."""
    base = dict(startup_as_saccade=False, opening_ratio=2.0, opening_floor=0.01)
    plain = opening_flight(SaccadeParams(**base))
    floored = opening_flight(SaccadeParams(**base, opening_amplitude=110.0 * DEG,
                                           max_amplitude=120.0 * DEG))
    capped = opening_flight(SaccadeParams(**base, opening_amplitude=110.0 * DEG,
                                          max_amplitude=100.0 * DEG))
    assert plain.events[0].amplitude == pytest.approx(90.0 * DEG)
    assert floored.events[0].amplitude == pytest.approx(110.0 * DEG)
    assert capped.events[0].amplitude == pytest.approx(100.0 * DEG)
    no_opening = opening_flight(SaccadeParams(**{**base, "opening_floor": 1.0},
                                              opening_amplitude=110.0 * DEG,
                                              max_amplitude=120.0 * DEG))
    assert no_opening.events[0].side == -1
    assert no_opening.events[0].amplitude == pytest.approx(-90.0 * DEG)


def test_opening_memory_is_not_fed_while_the_body_turns() -> None:
    """During a saccade the rotation's flow reads on one side's facets: it is no wall."""
    p = SaccadeParams(startup_as_saccade=False, opening_ratio=2.0, opening_floor=0.01)
    gen = SaccadeGenerator(0.0, p)
    gen.in_saccade = True
    gen.on_optic_flow(4.0, of_vector(l90=1.6, r90=0.5))
    assert list(gen.peaks[:2]) == [0.0, 0.0]
    gen.in_saccade = False
    gen.on_optic_flow(4.1, of_vector(l90=1.6, r90=0.5))
    assert list(gen.peaks) == [1.6, 0.5, 4.1]


def creeping_of(fraction: float) -> list[float]:
    """A wall ahead whose trigger signal (Eq. 9's 1/TTC) is ``fraction`` of the paper's
    threshold, the right side nearer (the paper's side: turn left)."""
    each = 0.5 * fraction * SaccadeParams().trigger_threshold * 0.5    # 1/TTC = sum / sin 30
    return of_vector(l15=each, r15=each, l30=0.3, r30=0.3, l45=0.3, r45=0.5)


def fed(gen: SaccadeGenerator, t0: float, seconds: float, of: list[float]) -> list[float]:
    """Feed ``of`` at the eye's 12 Hz from ``t0`` for ``seconds``; the times it fired."""
    fired = []
    for k in range(round(12 * seconds)):
        t = t0 + k / 12
        if gen.on_optic_flow(t, of) is not None:
            fired.append(t)
            gen.on_heading(gen.setpoint)                    # the turn is over at once
    return fired


def test_creep_ratio_fires_when_the_trigger_stays_just_under_its_threshold() -> None:
    """The closed end of a hairpin: the forward regulator holds the trigger signal at 90 %
    of its threshold while the craft creeps in.  The paper's trigger never fires; with
    creep_ratio 0.85 and creep_time 1 s the saccade fires 1 s after the signal rose above
    85 % of the threshold, with the paper's side and amplitude (turn_base - i_hat)."""
    of = creeping_of(0.9)
    threshold = SaccadeParams().trigger_threshold
    assert trigger_signal(of[L15], of[R15]) == pytest.approx(0.9 * threshold)
    plain = SaccadeGenerator(90 * DEG, SaccadeParams(startup_as_saccade=False))
    assert fed(plain, 5.0, 4.0, of) == []
    p = SaccadeParams(startup_as_saccade=False, creep_ratio=0.85, creep_time=1.0)
    gen = SaccadeGenerator(90 * DEG, p)
    fired = fed(gen, 5.0, 1.5, of)
    assert fired == [pytest.approx(6.0)]
    e = gen.events[0]
    assert (e.side, e.incidence) == (1, 0.0) and e.amplitude == pytest.approx(90 * DEG)
    # under the ratio (80 % of the threshold) it never fires
    low = SaccadeGenerator(90 * DEG, p)
    assert fed(low, 5.0, 4.0, creeping_of(0.8)) == []


def test_creep_time_restarts_when_the_signal_falls_or_the_body_turns() -> None:
    """One reading under the ratio restarts the wait; so does a saccade in progress (the
    rotation's own flow on the +-15 deg facets is no wall), and the minimum ISI still holds."""
    p = SaccadeParams(startup_as_saccade=False, creep_ratio=0.85, creep_time=1.0)
    gen = SaccadeGenerator(90 * DEG, p)
    assert fed(gen, 5.0, 11 / 12, creeping_of(0.9)) == []        # 5.0 .. 5.83 s
    assert fed(gen, 5.0 + 11 / 12, 1 / 12, creeping_of(0.5)) == []   # a break at 5.92 s
    assert fed(gen, 6.0, 1.5, creeping_of(0.9)) == [pytest.approx(7.0)]
    turning = SaccadeGenerator(90 * DEG, p)
    turning.in_saccade = True
    assert fed(turning, 5.0, 2.0, creeping_of(0.9)) == []
    assert turning.state["creep_since"] != turning.state["creep_since"]   # NaN: not counted
    isi = SaccadeGenerator(90 * DEG, SaccadeParams(creep_ratio=0.85, creep_time=1.0),
                           t0=5.0)                                   # the start: ISI 2.25 s
    assert fed(isi, 5.0, 3.0, creeping_of(0.9)) == [pytest.approx(5.0 + 27 / 12)]


def test_blind_cap_bounds_the_forward_command_when_the_eye_reads_nothing() -> None:
    blind = [0.0] * 8
    plain = DualOFRegulator(IntersaccadicParams())
    capped = DualOFRegulator(IntersaccadicParams(blind_u_f_max=0.2))
    u_plain = [plain.update(t, blind).u_f for t in np.arange(0.0, 3.0, 1 / 12)]
    u_capped = [capped.update(t, blind).u_f for t in np.arange(0.0, 3.0, 1 / 12)]
    assert max(u_plain) > 0.5
    assert max(u_capped) == pytest.approx(0.2)
    assert capped.forward.integral == 0.0                    # held: no wind-up


# ---------------------------------------------------------------------------------------------
# Textureless walls


def blank_corridor() -> VectorWorld:
    """A 1 m corridor along +x whose left wall (y = 1) has no texture for x in [2, 4]."""
    walls = [np.array([[0.0, 0.0], [8.0, 0.0]]), np.array([[0.0, 1.0], [2.0, 1.0]]),
             np.array([[2.0, 1.0], [4.0, 1.0]]), np.array([[4.0, 1.0], [8.0, 1.0]])]
    return VectorWorld(walls, textured=[True, True, False, True], bounds=(0, -1, 8, 2),
                       validate=False)


def test_a_textureless_wall_hides_but_gives_no_flow() -> None:
    w = blank_corridor()
    angles = np.array([90 * DEG, -90 * DEG, 45 * DEG])
    dist = w.raycast(3.0, 0.5, angles)
    np.testing.assert_allclose(dist, [0.5, 0.5, 0.5 * math.sqrt(2)])   # still a wall
    np.testing.assert_array_equal(w.seen(3.0, 0.5, angles, dist), [False, True, False])
    assert w.seen(1.0, 0.5, angles, w.raycast(1.0, 0.5, angles)).all()
    # every wall textured: no mask at all (the default path, unchanged)
    plain = VectorWorld([np.array([[0.0, 0.0], [1.0, 0.0]])], bounds=(0, -1, 1, 1),
                        validate=False)
    assert plain.seen(0.5, 0.5, angles, dist) is None


def test_the_eye_reads_nothing_from_a_textureless_wall() -> None:
    w = blank_corridor()
    sim = Simulator(w, StartPose(3.0, 0.5, 0.0, 0.0), seed=0)
    sim.craft.state.v_f = 0.4
    frame = sim.sense()
    assert frame.of is not None
    left = [k for k, a in enumerate(FACET_AZIMUTHS) if a > 0]
    assert all(frame.of[k] == 0.0 for k in left)             # the blank left wall
    assert frame.of[7] > 0.0                                 # the textured right wall


def test_the_textureless_world_file_flags_its_blank_stretches() -> None:
    w = load_world("textureless")
    assert w.textured.count(False) == 2
    data = {"name": "t", "bounds": [0, 0, 2, 2], "walls": [
        {"points": [[0, 0], [2, 0]], "textured": False}, {"points": [[0, 1], [2, 1]]}]}
    assert world_from_dict(data).textured == (False, True)


# ---------------------------------------------------------------------------------------------
# The fleet mirror flies robust.yaml as the scalar cores do


@pytest.mark.slow
@pytest.mark.parametrize("name", ["s_turn", "lmaze_1.0", "baffles", "textureless"])
def test_robust_yaml_flies_the_same_in_the_fleet(name: str) -> None:
    sim, ap = load_params(ROBUST)
    assert isinstance(ap, AutopilotParams)
    world = load_world(name)
    starts = [p for s in world.start_sets.values() for p in s.poses][::2]
    seeds = list(range(len(starts)))
    fleet = fly_fleet(world, starts, seeds, duration=25.0, trace=True, sim_params=sim,
                      autopilot_params=ap)
    for s, seed, f in zip(starts, seeds, fleet, strict=True):
        assert_same_flight(fly(world, s, seed=seed, duration=25.0, sim_params=sim,
                               autopilot_params=ap), f)


# ---------------------------------------------------------------------------------------------
# The targets of a real craft: dense maps (+-30 deg headings) with config/robust.yaml

PAPER_TARGET = 0.99   #: every paper corridor
OWN_TARGET = 0.97     #: every corridor of the project's own that the paper did not fly
#: exit rates measured (hovercraft robustness --world W --n 500 --seeds 3 --heading-span 30
#: --params config/robust.yaml; docs/model.md, "Beyond the paper"): world -> (rate, timeouts)
MEASURED: dict[str, tuple[float, int]] = {
    "bend45": (1.0, 0), "lmaze_0.8": (1.0, 0), "lmaze_1.0": (1.0, 0),
    "lmaze_1.2": (1.0, 0), "tapered": (0.9945, 0), "s_turn": (0.9084, 14),
    "u_turn": (1.0, 0), "zigzag60": (1.0, 0), "lmaze_right_0.9": (1.0, 0),
    "wide_1.5": (1.0, 0), "tjunction": (1.0, 0), "bend120_1.2": (1.0, 0),
    "narrow_0.7": (0.9982, 0), "baffles": (0.9689, 1), "textureless": (1.0, 0),
}
#: s_turn and baffles moved with the blind side's share (#24): the values searched on the
#: corridor families with it fly them at 99.3 % and 100 % with the share at 0, and the file
#: before, 100 % and 100 %, at 96.2 % and 98.7 % with it (docs/model.md, "The blind side
#: and the families' search"); the values of the families' second search (trial 136, the
#: loop breaker's memory) lose more of s_turn: 95.1 % -> 90.8 %, its timeouts 2 -> 14


@pytest.fixture(scope="module")
def robust_maps() -> dict:
    """The dense map of every corridor (paper and own) with config/robust.yaml, flown once for
    the module: all 15 in one pool of the batch engine, so that both cores stay busy from the
    first map's flights to the last's (a map flown alone leaves a core idle while its last
    chunk finishes)."""
    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.robustness import fly_maps, plan_map
    from hovercraft_sim.world.generator import default_duration

    names = [*PAPER_WORLDS, *NEW_WORLDS]
    plans = [plan_map(WorldSpec(w), n=500, n_seeds=3, heading_span=30.0 * DEG,
                      duration=default_duration(w), params_file=str(ROBUST)) for w in names]
    return dict(zip(names, fly_maps(plans, progress=False), strict=True))


def target_params(worlds, target: float) -> list:
    out = []
    for w in worlds:
        rate, timeouts = MEASURED[w]
        if rate >= target and timeouts == 0:
            out.append(w)
        else:
            out.append(pytest.param(w, marks=pytest.mark.xfail(
                strict=True, raises=AssertionError,
                reason=f"measured {100 * rate:.1f} % exit with {timeouts} timeouts (target "
                       f"{100 * target:.0f} % and none; docs/model.md, 'Beyond the "
                       f"paper')")))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("world", target_params(PAPER_WORLDS, PAPER_TARGET))
def test_robust_flies_every_paper_corridor_at_99_percent(robust_maps, world: str) -> None:
    """The dense map of every paper corridor: at least 99 % exit, no timeout."""
    m = robust_maps[world]
    assert m.totals()["timed_out"] == 0, m.totals()
    assert m.success_rate >= PAPER_TARGET, m.totals()


@pytest.mark.slow
@pytest.mark.parametrize("world", target_params(NEW_WORLDS, OWN_TARGET))
def test_robust_flies_every_corridor_of_our_own_at_97_percent(robust_maps, world: str) -> None:
    """The dense map of every corridor the paper did not fly (the harder ones included):
    at least 97 % exit, no timeout."""
    m = robust_maps[world]
    assert m.totals()["timed_out"] == 0, m.totals()
    assert m.success_rate >= OWN_TARGET, m.totals()


# ---------------------------------------------------------------------------------------------
# The issue's targets on the families' test corridors (#24): the one met


@pytest.mark.slow
def test_robust_yaml_flies_the_tapered_test_corridors_at_98_percent_without_a_timeout() -> None:
    """Here on the first 20 test corridors (60 flights), as the other families' targets
    (test/test_generalise.py, strict xfails), which robust.yaml meets.  On all 334 of them
    (1,002 flights) it flies 99.8 % (99.3-100.0 %) with 2 timeouts (corridors 1,000,117 and
    1,000,191), so the target (no timeout) is missed there by two flights (docs/model.md,
    "How it generalises: corridor families")."""
    from hovercraft_sim.runs import generalise as gen

    report = gen.generalise(["tapered"], [("robust", str(ROBUST))], count=20, progress=False)
    row = report["rows"][0]
    assert row["flights"] == 60
    assert row["rate"] >= 0.98 and row["kinds"].get("timed_out", 0) == 0, row["kinds"]
