"""The autopilot's records: every state and parameter field declared once and read by name.

A kernel reads ``prm["opening_ratio"]``, never ``prm[q + 12]``: these tests fail when a
declaration and its use part (a record field no kernel reads, a name a kernel reads that
no record declares, a dataclass field left out of its record, an integer index into a
record), when a record built from a dataclass does not hold every field under its name,
and when the tick depends on where a field lies rather than on its name.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math

import numpy as np
import pytest

from hovercraft_autopilot import (
    arbiter,
    autopilot,
    eye_check,
    filters,
    heading_lock,
    intersaccadic,
    saccade,
    thrusters,
    timing,
)
from hovercraft_autopilot.autopilot import (
    PARAMS,
    STATE,
    TICK,
    Autopilot,
    AutopilotParams,
    autopilot_tick,
    initial_state,
    kernel_params,
)
from hovercraft_autopilot.facets import L15, L30, L45, L90, R15, R30, R45, R90
from hovercraft_autopilot.heading_lock import HeadingLockParams
from hovercraft_autopilot.intersaccadic import INHIBIT_MODES, IntersaccadicParams
from hovercraft_autopilot.params import spec_of
from hovercraft_autopilot.records import Layout, new_record
from hovercraft_autopilot.saccade import SaccadeParams
from hovercraft_autopilot.thrusters import ThrusterParams
from hovercraft_sim.sim.fleet import loop

CORES = (arbiter, autopilot, eye_check, filters, heading_lock, intersaccadic, saccade, thrusters,
         timing)
#: each core's parameter record and its dataclass
LAYOUTS = {"saccade": saccade.PARAMS, "heading_lock": heading_lock.PARAMS,
           "intersaccadic": intersaccadic.PARAMS, "thrusters": thrusters.PARAMS,
           "eye_check": eye_check.PARAMS, "battery": arbiter.BATTERY}
#: the parameters a Layout leaves out, and why: read by Python, or through derived fields
OMITTED = {("saccade", "startup_as_saccade"): "initial_state sets the state from it",
           ("thrusters", "k_t"): "enters through the gains",
           ("thrusters", "u_batt"): "enters through the gains",
           ("thrusters", "arm"): "enters through the yaw gain"}


def kernels(module) -> list[ast.FunctionDef]:
    """The functions of ``module`` decorated with ``kernel``."""
    tree = ast.parse(inspect.getsource(module))

    def is_kernel(d: ast.expr) -> bool:
        return (isinstance(d, ast.Name) and d.id == "kernel") or (
            isinstance(d, ast.Call) and isinstance(d.func, ast.Name) and d.func.id == "kernel")

    return [node for node in tree.body
            if isinstance(node, ast.FunctionDef) and any(map(is_kernel, node.decorator_list))]


def field_names(dtype: np.dtype) -> set[str]:
    """Every field name of ``dtype``, nested records and arrays of records included."""
    out: set[str] = set()
    for name in dtype.names or ():
        sub = dtype.fields[name][0]
        out.add(name)
        base = sub.base if sub.subdtype is not None else sub
        if base.names:
            out |= field_names(base)
    return out


def declared() -> set[str]:
    """Every field of every record the cores declare."""
    names: set[str] = set()
    for module in CORES:
        for value in vars(module).values():
            if isinstance(value, np.dtype) and value.names:
                names |= field_names(value)
            elif isinstance(value, Layout):
                names |= field_names(value.dtype)
    return names


def read_names(functions) -> set[str]:
    """The constant field names the kernels ``functions`` subscript with."""
    return {node.slice.value for f in functions for node in ast.walk(f)
            if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant)
            and isinstance(node.slice.value, str)}


def all_kernels() -> list[ast.FunctionDef]:
    return [f for module in CORES for f in kernels(module)]


def test_every_name_a_kernel_reads_is_declared_and_every_field_is_read() -> None:
    used = read_names(all_kernels())
    fields = declared()
    assert used - fields == set(), "read by a kernel but declared by no record"
    assert fields - used == set(), "declared but read by no kernel"
    # the flight loop reads the tick's record by name too
    assert read_names(kernels(loop)) & field_names(TICK) >= {"fx", "fy", "tz", "lift_fan",
                                                             "fired", "isi_u_f"}
    assert read_names(kernels(loop)) & field_names(TICK) <= field_names(TICK)


def test_no_kernel_indexes_a_record_by_an_integer() -> None:
    """A record is read by field name; integers index only the arrays of a record (a ring's
    slots, the 8 facets, the axes)."""
    records = {"st", "prm", "out", "sac", "sac_prm", "th", "ring", "result", "rec"}
    bad = [f"{f.name}: {ast.unparse(node)}" for f in all_kernels() for node in ast.walk(f)
           if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)
           and node.value.id in records
           and not (isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, str))]
    assert bad == []


@pytest.mark.parametrize("group", sorted(LAYOUTS))
def test_every_parameter_is_a_record_field_or_left_out_for_a_reason(group: str) -> None:
    layout = LAYOUTS[group]
    fields = set(layout.dtype.names)
    for f in dataclasses.fields(layout.cls):
        if f.name in layout.omit:
            assert (group, f.name) in OMITTED
            assert f.name not in read_names(all_kernels()), f"{f.name} is left out but read"
        elif f.name in layout.convert:
            assert layout.convert[f.name][0] in fields
        else:
            assert f.name in fields
    assert set(layout.omit) == {name for g, name in OMITTED if g == group}
    # the tick's record holds each core's
    assert PARAMS.fields[group][0] == layout.dtype


def distinct(cls: type, salt: float):
    """A ``cls`` whose every number differs from its default and from the others."""
    values = {}
    for k, f in enumerate(dataclasses.fields(cls)):
        spec = spec_of(f)
        if isinstance(f.default, bool):
            values[f.name] = not f.default
        elif isinstance(f.default, float):
            lo = spec.lo if spec.lo is not None else 0.0
            hi = spec.hi if spec.hi is not None else lo + 10.0
            values[f.name] = lo + (hi - lo) * (0.1 + 0.8 * ((k * 0.137 + salt) % 1.0))
    if cls is SaccadeParams:
        values["trigger_quantity"] = "sum"
    if cls is IntersaccadicParams:
        values["inhibit"] = "forward_setpoint"
    return cls(**values)


@pytest.mark.parametrize("group", sorted(LAYOUTS))
def test_a_record_built_from_a_dataclass_holds_every_field_by_name(group: str) -> None:
    layout = LAYOUTS[group]
    for salt in (0.0, 0.31):
        p = distinct(layout.cls, salt)
        rec = layout.record(p)
        for f in dataclasses.fields(p):
            value = getattr(p, f.name)
            if f.name in layout.omit:
                continue
            if f.name in layout.convert:
                name, _, function = layout.convert[f.name]
                assert rec[name] == function(value)
            else:
                assert rec[f.name] == value, f.name
        for name, (_, function) in layout.derived.items():
            assert rec[name] == function(p)
    assert saccade.PARAMS.record(SaccadeParams(trigger_quantity="sum"))["inverse_ttc"] is \
        np.False_
    for mode in INHIBIT_MODES:
        rec = intersaccadic.PARAMS.record(IntersaccadicParams(inhibit=mode))
        assert INHIBIT_MODES[rec["mode"]] == mode
    with pytest.raises(TypeError, match="expected a SaccadeParams"):
        saccade.PARAMS.record(HeadingLockParams())


def test_the_tick_record_holds_the_arbiters_specs_by_name() -> None:
    ap = Autopilot(0.0)
    prm = ap.kernel_params
    for i, name in enumerate(autopilot.INPUTS):
        spec = ap.arbiter.inputs[name]
        rec = prm["inputs"][i]
        assert (rec["priority"], rec["timeout"], rec["required"], rec["strict"]) == (
            spec.priority, spec.timeout, spec.required, spec.strict)
        assert [bool(v) for v in rec["axes"]] == [a in spec.axes for a in arbiter.AXES]
    assert prm["locks"][0]["priority"] == ap.arbiter.locks["saccade"].priority
    assert prm["period"] == 0.01 and prm["of_period"] == pytest.approx(1 / 12)


def script(ap_params: AutopilotParams, prm: np.void | None = None,
           dtype: np.dtype | None = None) -> list[tuple]:
    """The ticks of one craft over 3 s of scripted sensors (a wall ahead from 2.5 s, so that
    a saccade fires): its wrench, lift fan, set-point and saccade of each tick.  ``prm``:
    another parameter record, of ``dtype``, in place of the one ``ap_params`` gives."""
    ap = Autopilot(0.2, ap_params)
    record = ap.kernel_params if prm is None else prm
    st = initial_state([0.2], ap_params, 0.0)[0]
    out = new_record(TICK)
    rows = []
    for k in range(300):
        t = k * 0.01
        near = 0.4 if t >= 2.5 else 0.1
        of = None
        if k % 8 == 0:
            of = np.zeros(8)
            of[[L15, R15, L30, R30, L45, R45, L90, R90]] = [near, near, 0.5, 0.3, 0.6, 0.35,
                                                            0.8, 0.3]
        autopilot_tick(st, record, t, 0.05 * math.sin(t), 0.2 + 0.01 * math.cos(t),
                       np.zeros(8) if of is None else of, of is not None, out)
        rows.append((float(out["fx"]), float(out["fy"]), float(out["tz"]),
                     float(out["lift_fan"]), float(out["setpoint"]), bool(out["fired"]),
                     float(out["amplitude"])))
    return rows


def test_swapping_two_parameters_changes_the_flight() -> None:
    """Two values exchanged in the dataclass reach the kernel under their names: the
    record holds them swapped and the ticks change (with offsets typed by hand, a swap in
    the list would have passed unnoticed)."""
    base = AutopilotParams()
    hl = base.heading_lock
    swapped = dataclasses.replace(base, heading_lock=dataclasses.replace(
        hl, k1=hl.tau1, tau1=hl.k1))
    rec = kernel_params(swapped, 0.01, 1 / 12, Autopilot(0.0, swapped).arbiter)
    assert (rec["heading_lock"]["k1"], rec["heading_lock"]["tau1"]) == (hl.tau1, hl.k1)
    assert script(base) != script(swapped)
    sc = base.saccade
    late = dataclasses.replace(base, saccade=dataclasses.replace(
        sc, min_isi=sc.trigger_threshold, trigger_threshold=sc.min_isi))
    fired = [row[5] for row in script(base)]
    assert any(fired)                                       # the script fires a saccade,
    assert fired != [row[5] for row in script(late)]        # the swap another


def reordered(dtype: np.dtype) -> np.dtype:
    """``dtype`` with its fields in the reverse order, nested records too."""
    fields = []
    for name in reversed(dtype.names):
        sub = dtype.fields[name][0]
        if sub.subdtype is not None:
            base, shape = sub.subdtype
            fields.append((name, reordered(base) if base.names else base, shape))
        else:
            fields.append((name, reordered(sub) if sub.names else sub))
    return np.dtype(fields)


def copy_by_name(dst: np.void, src: np.void) -> None:
    for name in src.dtype.names:
        value = src[name]
        if isinstance(value, np.void):
            copy_by_name(dst[name], value)
        elif isinstance(value, np.ndarray) and value.dtype.names:
            for i in range(len(value)):
                copy_by_name(dst[name][i], value[i])
        else:
            dst[name] = value


@pytest.mark.slow
def test_the_tick_reads_its_parameters_by_name_wherever_they_lie() -> None:
    """The same parameters in a record whose fields lie in the reverse order (every
    offset different) give the same ticks, bit for bit."""
    p = AutopilotParams()
    ap = Autopilot(0.0, p)
    other = new_record(reordered(PARAMS))
    copy_by_name(other, ap.kernel_params)
    assert other.dtype != PARAMS and other.dtype.names[0] == PARAMS.names[-1]
    assert script(p, other) == script(p)


def test_a_fleets_state_is_an_array_of_records() -> None:
    p = AutopilotParams(saccade=SaccadeParams(startup_as_saccade=False))
    states = initial_state([0.1, -0.2, 0.3], p, 1.5)
    assert states.dtype == STATE and states.shape == (3,)
    assert states["saccade"]["setpoint"].tolist() == [0.1, -0.2, 0.3]
    assert np.isnan(states["saccade"]["last_trigger"]).all()
    assert np.isneginf(states["of_used"]).all()
    assert initial_state([0.0], AutopilotParams(), 1.5)["saccade"]["last_trigger"][0] == 1.5
    # the rings are sub-array fields sized by their depth; the flags are booleans
    assert STATE.fields["of"][0].fields["value"][0].shape == (autopilot.DEPTH, 8)
    assert STATE.fields["saccade"][0].fields["in_saccade"][0] == np.bool_
    assert TICK.fields["lock"][0] == np.bool_ and TICK.fields["side"][0] == np.int64


def test_the_wrapper_classes_keep_their_state_in_records() -> None:
    """The nodes' classes hold their cores' records: their filters are views of them."""
    reg = intersaccadic.DualOFRegulator()
    reg.update(0.0, np.full(8, 0.2))
    assert reg.forward.integral == reg.state["forward"]["integral"] != 0.0
    assert reg.side.state["started"] and reg.state["side"]["started"]
    lock = heading_lock.HeadingLock()
    lock.update(0.05, 0.0, 0.0, 0.01)
    assert lock.rate_pi.integral == lock.state["rate_pi"]["integral"] != 0.0
    assert lock.rate_setpoint == lock.state["rate_setpoint"] > 0.0
    # a run-time parameter change rebuilds the record the kernel reads
    lock.params = HeadingLockParams(k_psi=2.0)
    assert lock._records[0]["k_psi"] == 2.0
    assert thrusters.PARAMS.record(ThrusterParams())["surge_gain"] == ThrusterParams().surge_gain
