"""The compiled rsc step (rsc_step in bench/plant/native.c) against its Python reference.

The compiled path is a port with the same operations in the same order, so the runs
must be bit-identical, not merely close: every trace column of whole rsc runs on the
plant (fishhooks at three speeds, one high-CG fishhook and a J-turn where RSC's stages 1
and 2 both happen and the ABS dumps, a low-mu road, a sine with dwell, the ESC sensor
set through the observer), the controller's and the ABS's state as read at every step,
and the run's metrics; then every command and state on synthetic measurement streams
(NaN steer, NaN speed, speeds below the ABS's v_min and the ESC's 1 m/s, resets midway,
no ABS) and a speed past the reference model's critical speed, where both raise.
"""

import json
import math

import numpy as np
import pytest

import controllers.compiled_rsc as compiled
from bench.plant.native import rsc_kernel
from bench.sim.config import RunConfig
from bench.sim.jsonable import jsonable
from bench.sim.loop import simulate
from bench.sim.runner import build, run_with_trace
from controllers.abs import ABS, DUMP
from controllers.compiled_rsc import CompiledRscLoop, compiled_loop
from controllers.distributor import Distributor
from controllers.interface import Measurement
from controllers.rsc import RollStabilityControl
from controllers.runtime import ClosedLoop, make
from models.params import ParamError, load_vehicle, load_weights

KERNEL = rsc_kernel()
pytestmark = pytest.mark.skipif(KERNEL is None, reason="no C compiler")
VEH = load_vehicle("paper")
W = load_weights("paper")
DT = 0.01


def _same(a, b, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_array_equal(a, b, err_msg=what)  # (NaN equals NaN here)
    np.testing.assert_array_equal(np.signbit(a), np.signbit(b), err_msg=f"{what}: sign of zero")


def _state(loop) -> list[float]:
    """What anyone can read of the controller's and the ABS's state (a pull each read)."""
    c, a = loop.controller, loop.abs
    out = [c.index, c.stage, c.outer, c.activations, c.reference.value]
    out += list(c.metrics().values())
    if a is not None:
        out += [*a.phase, *a.pressure_estimate, *a.active]
    return out


def _private(loop) -> list[float]:
    """Every state variable of the controller, its reference and the ABS (for the compiled
    loop: as copied back by ``pull``), flattened."""
    c, r, a = loop.controller, loop.controller.reference, loop.abs
    if isinstance(loop, CompiledRscLoop):
        loop.pull()
    out = [c._stage, c._outer, c._index, c._activations, c._active_steps, *c._p_rsc]
    out += [r.value, r._v_prev]
    if a is not None:
        if a._pending:
            a._catch_up()
        out += [a._idle, *a._phase, *a._p_est, *a._active, *a._dumped, *a._last_cmd]
        out += a._b_prev
    return out


def _probed_run(config, monkeypatch, native):
    """The run's trace and its state at every step, read after each control call."""
    monkeypatch.setattr(compiled, "NATIVE_OFF", not native)
    parts = build(config)
    cb = parts.callback
    assert isinstance(cb, CompiledRscLoop) == native
    states = []

    def probe(meas):
        out = cb(meas)
        states.append(_state(cb))
        return out

    probe.signals, probe.values = cb.signals, cb.values  # (the sensing's trace columns)
    cb.reset()
    trace = simulate(
        parts.plant, parts.scenario, callback=probe, control_dt=parts.control_dt,
        duration=config.duration_s,
    )  # fmt: skip
    return trace, np.array(states), parts


CASES = {
    "fishhook 50 km/h": {"speed_kmh": 50.0, "duration_s": 6.0},
    "fishhook 80 km/h": {},
    "fishhook 100 km/h": {"speed_kmh": 100.0, "duration_s": 6.0},
    "fishhook, stages 1 and 2": {"cg_height_m": 1.0, "duration_s": 4.0},
    "fishhook mu 0.5": {"mu": 0.5, "duration_s": 6.0},
    "jturn, stages 1 and 2": {"scenario": "jturn", "cg_height_m": 0.9},
    "sine-dwell": {"scenario": "sine-dwell"},
    "fishhook, esc sensors": {"sensors": "esc", "duration_s": 6.0},
}


@pytest.mark.parametrize("case", list(CASES))
def test_runs_on_the_plant_are_bit_identical(case, monkeypatch):
    config = RunConfig(**({"scenario": "fishhook", "controller": "rsc"} | CASES[case]))
    a, sa, pa = _probed_run(config, monkeypatch, native=False)
    b, sb, pb = _probed_run(config, monkeypatch, native=True)
    assert a.names == b.names and len(a) == len(b) > 300
    for n in a.names:
        _same(b[n], a[n], f"{case}: {n}")
    _same(sb, sa, f"{case}: state")
    assert pb.controller.metrics() == pa.controller.metrics()
    stages = set(sb[:, 1])
    dumps = (sb[:, 7:11] == DUMP).any()  # (_state: the phases after seven numbers)
    assert dumps  # the ABS dumps in every one of these
    if "stages 1 and 2" in case:
        assert stages == {0, 1, 2}
    elif case != "fishhook mu 0.5":  # (on mu 0.5 the tyres slide before the index is high)
        assert stages == {0, 1}
    if config.sensors == "esc":  # the observer compiled too, feeding the compiled rsc
        assert pb.callback.observer._native is not None
        assert np.isfinite(b["est_vx"]).all()


def test_the_runner_runs_rsc_compiled_with_the_same_result(monkeypatch):
    config = RunConfig(scenario="fishhook", controller="rsc", duration_s=5.0)
    monkeypatch.setattr(compiled, "NATIVE_OFF", True)
    ra, a = run_with_trace(config)
    monkeypatch.setattr(compiled, "NATIVE_OFF", False)
    rb, b = run_with_trace(config)
    for n in a.names:
        _same(b[n], a[n], n)
    assert rb.metrics["rsc_activations"] == ra.metrics["rsc_activations"] >= 2
    assert rb.metrics["rsc_active_s"] == ra.metrics["rsc_active_s"] > 0.5
    same = json.dumps(jsonable(rb.metrics), sort_keys=True)  # (NaN as NaN: equal)
    assert same == json.dumps(jsonable(ra.metrics), sort_keys=True)


def _loops(vehicle=VEH, with_abs=True):
    def loop():
        abs_ = ABS(DT, vehicle.brake_tau) if with_abs else None
        return ClosedLoop(make("rsc", vehicle, W, DT), Distributor.for_vehicle(vehicle), abs_)

    ref, fast = loop(), compiled_loop(loop(), KERNEL)
    assert type(ref) is ClosedLoop and type(fast) is CompiledRscLoop
    return ref, fast


def _meas(k: int) -> Measurement:
    """A synthetic stream: the index swept through every stage on both sides, the yaw rate
    off the reference, braking slips that make the ABS dump, the speed down through 2 m/s
    (v_min), 1 m/s (ESC off) and 0.1 m/s (no reference) and back, NaN steer and speed."""
    t = k * DT
    vx = 22.0 if k < 200 else max(0.0, 22.0 - 0.2 * (k - 200)) if k < 320 else 0.1 * (k - 320)
    if 250 <= k < 255:
        vx = math.nan  # (the C step refuses: the Python step runs, then C again)
    steer = math.nan if 100 <= k < 110 else 0.06 * math.sin(1.3 * t)
    ay = 12.0 * math.sin(2.1 * t)  # (|LTR| = 1 near 11 m/s^2)
    slip = [-0.3 * (1 + math.sin(5.0 * t + i)) * (k % 7 < 4) for i in range(4)]
    z = np.zeros(4)
    return Measurement(
        t, vx, 0.0, 0.35 * math.sin(3.0 * t), 0.03 * math.sin(2.0 * t), 0.2 * math.cos(2.0 * t),
        ay, steer, z, np.array(slip), z,
    )  # fmt: skip


@pytest.mark.parametrize("with_abs", [True, False])
def test_every_command_and_state_on_a_synthetic_stream(with_abs, monkeypatch):
    ref, fast = _loops(with_abs=with_abs)
    refused = []
    step = CompiledRscLoop._python_step
    monkeypatch.setattr(
        CompiledRscLoop, "_python_step", lambda self, m: refused.append(m.t) or step(self, m)
    )
    stages, dumps = set(), 0
    for k in range(600):
        if k == 300:  # a reset midway starts again
            ref.reset(), fast.reset()
        if k == 420:  # and so do the controller's and the ABS's own resets
            ref.controller.reset(), fast.controller.reset()
        if k == 470 and with_abs:
            ref.abs.reset(), fast.abs.reset()
        m = _meas(k)
        x, y = ref(m), fast(m)
        _same(y.brake_pressure, x.brake_pressure, f"step {k}: pressure")
        _same(y.suspension_force, x.suspension_force, f"step {k}: force")
        _same(
            [y.yaw_moment, y.roll_moment, y.yaw_rate_ref],
            [x.yaw_moment, x.roll_moment, x.yaw_rate_ref],
            f"step {k}: moments, r_d",
        )
        assert type(y.yaw_moment) is type(x.yaw_moment) is float
        # the reference's value is written back every step (before any other read)
        _same(fast.controller.reference.value, ref.controller.reference.value, f"step {k}: r_d")
        if k % 3 == 0:  # (reading the state now and then: the C keeps it in between)
            _same(_state(fast), _state(ref), f"step {k}: state")
        if k % 5 == 0:
            _same(_private(fast), _private(ref), f"step {k}: the whole state")
        stages.add(ref.controller.stage)
        dumps += with_abs and bool((ref.abs.phase == DUMP).any())
    _same(_state(fast), _state(ref), "state at the end")
    assert stages == {0, 1, 2} and (dumps > 10 or not with_abs)
    assert refused == [_meas(k).t for k in range(250, 255)]


def test_past_the_critical_speed_both_raise_the_same_error():
    # an oversteering variant (lr Cr < lf Cf): K_r's denominator Cf Cr L^2 + m vx^2 (lr Cr -
    # lf Cf) crosses 0 at the critical speed; reference_yaw_gain refuses past it
    veh = VEH.replace(Cr=0.5 * VEH.Cf * VEH.lf / VEH.lr)
    L = veh.lf + veh.lr
    v_crit = math.sqrt(veh.Cf * veh.Cr * L**2 / (veh.m * (veh.lf * veh.Cf - veh.lr * veh.Cr)))
    ref, fast = _loops(veh)
    for k in range(20):
        m = _meas(k)
        m = Measurement(**{**m.__dict__, "vx": v_crit * (0.9 if k != 10 else 1.1)})
        if k == 10:
            errors = []
            for loop in (ref, fast):
                with pytest.raises(ParamError, match="critical speed") as e:
                    loop(m)
                errors.append(str(e.value))
            assert errors[0] == errors[1]
            continue
        x, y = ref(m), fast(m)
        _same(y.brake_pressure, x.brake_pressure, f"step {k}")
        assert y.yaw_rate_ref == x.yaw_rate_ref
    _same(_state(fast), _state(ref), "state")


def test_what_the_compiled_step_does_not_cover_stays_in_python(monkeypatch):
    dist = Distributor.for_vehicle(VEH)

    def loop(ctrl, abs_=None):
        return ClosedLoop(ctrl, dist, abs_ or ABS(DT, VEH.brake_tau))

    class Mine(RollStabilityControl):  # a subclass may change the step
        pass

    rsc = make("rsc", VEH, W, DT)
    mine = Mine(VEH, DT, rsc.settings)
    for lp in (loop(make("h2", VEH, W, DT)), loop(mine), loop(rsc, ABS(DT, VEH.brake_tau, n=2))):
        assert compiled_loop(lp, KERNEL) is lp
    lp = loop(make("rsc", VEH, W, DT))
    assert compiled_loop(lp, None) is lp  # no compiler: the Python callback
    monkeypatch.setattr(compiled, "NATIVE_OFF", True)
    assert compiled_loop(lp, KERNEL) is lp


def test_the_controller_state_is_read_only():
    ctrl = make("rsc", VEH, W, DT)
    for name in ("index", "stage", "outer", "activations"):
        with pytest.raises(AttributeError, match=name):
            setattr(ctrl, name, 1)
