"""Tests of bench.plant.plant: the model files, how the parameter set is realised, overrides, errors."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from bench.plant.plant import MODEL_DIR, Plant, SimulationError
from bench.sim.config import ConfigError
from bench.sim.loop import simulate
from bench.sim.trace import CORNERS, SENSING_SIGNALS, SIGNALS
from controllers.interface import Commands
from models.params import G, load_vehicle

V = load_vehicle("paper")


@dataclass(frozen=True)
class Steer:
    """Handwheel ramp to ``deg`` over 0.5 s from t = 0.1 s, then held."""

    deg: float = 30.0
    duration: float = 1.0

    def steer_program(self):
        a = math.radians(self.deg)
        return lambda t, meas: a * min(max(t - 0.1, 0.0) / 0.5, 1.0)


@pytest.fixture(scope="module")
def plant():
    # at CG 0.65 m = roll centre 0.27 m + Table 1's hs 0.38 m, where the plant realises
    # Table 1 exactly (a tyre set's calibrated CG moves hs, and with it Ix about the axis)
    return Plant(V, cg_height_m=0.65)


@pytest.mark.parametrize("name", ["small_suv.xml", "scene.xml"])
def test_model_files_load_and_step_without_warnings(name):
    # DESIGN.md: every model file loads and steps without warnings
    m = mujoco.MjModel.from_xml_path(str(MODEL_DIR / name))
    d = mujoco.MjData(m)
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert not d.warning.number.any()
    assert np.all(np.isfinite(d.qpos))


def test_named_readouts_exist():
    m = mujoco.MjModel.from_xml_path(str(MODEL_DIR / "scene.xml"))
    for c in CORNERS:
        for kind in ("load", "wheel_speed", "travel"):
            assert m.sensor(f"{kind}_{c}").id >= 0
        for j in ("susp", "spin"):
            assert m.joint(f"{j}_{c}").id >= 0
        for a in ("brake", "active"):
            assert m.actuator(f"{a}_{c}").id >= 0
    for s in ("cg_velocity", "cg_gyro", "cg_accel"):
        assert m.sensor(s).id >= 0


def test_xml_defaults_are_the_paper_set_realised():
    # the numbers written in small_suv.xml are suspension_design() of paper.toml at the
    # XML's own default CG height (<numeric name="cg_height_default">; a run's default CG
    # is its tyre set's calibration)
    m = mujoco.MjModel.from_xml_path(str(MODEL_DIR / "scene.xml"))
    cg = float(m.numeric("cg_height_default").data[0])
    p = Plant(V, cg_height_m=cg)
    for c in CORNERS:
        j = m.joint(f"susp_{c}").id
        jp = p.model.joint(f"susp_{c}").id
        np.testing.assert_allclose(m.jnt_stiffness[j], p.model.jnt_stiffness[jp], rtol=1e-4)
        np.testing.assert_allclose(
            m.qpos_spring[m.jnt_qposadr[j]], p.model.qpos_spring[p.model.jnt_qposadr[jp]], rtol=1e-4
        )
        np.testing.assert_allclose(m.jnt_pos[j], p.model.jnt_pos[jp], atol=1e-9)
    for t in ("heave_front", "heave_rear"):
        np.testing.assert_allclose(
            m.tendon_stiffness[m.tendon(t).id],
            p.model.tendon_stiffness[p.model.tendon(t).id],
            rtol=1e-4,
        )
    ch = m.body("chassis").id
    np.testing.assert_allclose(m.body_inertia[ch], p.model.body_inertia[ch], rtol=1e-4)
    np.testing.assert_allclose(m.body_ipos[ch], p.model.body_ipos[ch], atol=1e-6)


def test_masses_inertias_and_roll_rates_realise_the_parameter_set(plant):
    m, d = plant.model, mujoco.MjData(plant.model)
    mujoco.mj_forward(m, d)
    ch = plant.model.body("chassis").id
    # Table 1 (Yim & Park 2011): total mass m, sprung mass ms
    np.testing.assert_allclose(m.body_subtreemass[ch], V.m, rtol=1e-9)
    np.testing.assert_allclose(m.body_mass[ch], V.ms, rtol=1e-12)
    # whole-vehicle CG lf behind the front axle (Table 1)
    com = d.subtree_com[ch]
    np.testing.assert_allclose(com[0], 0.0, atol=1e-9)
    # yaw inertia of the whole vehicle about its CG = Iz (Table 1)
    izz = 0.0
    for b in range(1, m.nbody):
        R = d.ximat[b].reshape(3, 3)
        inertia = R @ np.diag(m.body_inertia[b]) @ R.T
        r = d.xipos[b] - com
        izz += inertia[2, 2] + m.body_mass[b] * (r[0] ** 2 + r[1] ** 2)
    np.testing.assert_allclose(izz, V.Iz, rtol=1e-6)
    # sprung roll inertia about the roll axis = Ix (Table 1 reading, README "Inertia")
    hs = plant.cg_height_m - plant.roll_centre_height_m
    np.testing.assert_allclose(m.body_inertia[ch][0] + V.ms * hs**2, V.Ix, rtol=1e-9)
    np.testing.assert_allclose(hs, V.hs, atol=1e-9)  # default CG: hs of Table 1
    # each hinge is its arm's instant centre: L inboard of the wheel, on the line from the
    # contact patch through the roll centre (models/small_suv/README.md, "Swing arms")
    jid = [m.joint(f"susp_{c}").id for c in CORNERS]
    L, t2, h_rc = plant.suspension.arm, V.track / 2, plant.roll_centre_height_m
    np.testing.assert_allclose(L, 1.5)
    for j, c in zip(jid, CORNERS, strict=True):
        hub = m.body(f"hub_{c}").id
        anchor = m.body_pos[hub] + m.jnt_pos[j]  # chassis frame; origin on the road
        side = 1.0 if c[1] == "l" else -1.0
        np.testing.assert_allclose(anchor[1], side * (t2 - L), atol=1e-12)
        # on the line from the contact (side t2, 0) to the roll centre (0, h_rc)
        np.testing.assert_allclose(anchor[2], h_rc * (1 + (L - t2) / t2), atol=1e-12)
    # roll phi about the roll centre turns every arm by phi t2 / L: K_phi, C_phi exact
    lever2 = (t2 / L) ** 2
    np.testing.assert_allclose(m.jnt_stiffness[jid].sum() * lever2, V.K_phi, rtol=1e-12)
    np.testing.assert_allclose(m.dof_damping[m.jnt_dofadr[jid]].sum() * lever2, V.C_phi, rtol=1e-12)


def test_static_state(plant):
    # settled: loads carry the weight split lr/lf, suspension at its design trim, at speed
    fz = plant.measure().normal_load
    np.testing.assert_allclose(fz.sum(), V.m * G, rtol=1e-3)
    # issue 3 item 7: within 1 %
    np.testing.assert_allclose((fz[0] + fz[1]) / fz.sum(), V.lr / V.wheelbase, rtol=1e-2)
    meas = plant.measure()
    np.testing.assert_allclose(meas.vx, 80 / 3.6, rtol=1e-6)
    np.testing.assert_allclose(meas.wheel_speed, 80 / 3.6 / V.wheel_radius, rtol=1e-9)
    assert abs(meas.roll) < 1e-9 and abs(meas.vy) < 1e-9 and abs(meas.yaw_rate) < 1e-9
    travel = plant.data.qpos[plant._susp_qpos]
    np.testing.assert_allclose(travel, 0.0, atol=2e-3)


def test_overrides_edit_the_spec():
    p = Plant(V, cg_height_m=0.75, mu=0.8, speed_kmh=60.0, payload_kg=100.0, physics_dt=0.0005)
    m = p.model
    ch = m.body("chassis").id
    np.testing.assert_allclose(m.body_ipos[ch][2], 0.75)
    np.testing.assert_allclose(m.body_mass[ch], V.ms + 100.0)
    np.testing.assert_allclose(m.geom_friction[m.geom("road").id][0], 0.8)
    np.testing.assert_allclose(m.opt.timestep, 0.0005)
    np.testing.assert_allclose(p.measure().vx, 60 / 3.6, rtol=1e-5)
    assert p.cg_height_m == 0.75 and p.mu == 0.8
    np.testing.assert_allclose(p.hs_m, 0.75 - p.roll_centre_height_m)
    # the payload sits on the springs: loads carry it
    np.testing.assert_allclose(p.measure().normal_load.sum(), (V.m + 100) * G, rtol=1e-3)
    # the attachment XML compiles back to the same model
    m2 = mujoco.MjModel.from_xml_string(p.mjcf_xml())
    np.testing.assert_allclose(m2.body_mass, m.body_mass)
    np.testing.assert_allclose(m2.jnt_stiffness, m.jnt_stiffness)
    # the per-process XML cache hands back this plant's model, not a neighbour's
    other = Plant(V, cg_height_m=0.70, mu=0.8, payload_kg=100.0, physics_dt=0.0005)
    m3 = mujoco.MjModel.from_xml_string(other.mjcf_xml())
    np.testing.assert_allclose(m3.body_ipos[m3.body("chassis").id][2], 0.70)
    assert p.mjcf_xml() == p._spec.to_xml()


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"cg_height_m": float("nan")}, "cg_height_m"),
        ({"cg_height_m": 0.2}, "cg_height_m"),
        ({"cg_height_m": 2.0}, "cg_height_m"),
        ({"mu": -0.1}, "mu"),
        ({"mu": float("inf")}, "mu"),
        ({"speed_kmh": -5.0}, "speed_kmh"),
        ({"payload_kg": -1.0}, "payload_kg"),
        ({"physics_dt": 0.0}, "physics_dt"),
        ({"physics_dt": "0.001"}, "physics_dt"),
    ],
)
def test_bad_overrides_are_refused(kw, match):
    with pytest.raises(ConfigError, match=match):
        Plant(V, **kw)


def test_commands_are_clipped_to_the_limits():
    p = Plant(V, speed_kmh=30.0)
    p.apply(Commands(np.full(4, 1e9), np.array([1e6, -1e6, 10.0, -10.0])))
    np.testing.assert_allclose(p.data.ctrl[p._brake_act], V.brake_pressure_max)
    np.testing.assert_allclose(
        p.data.ctrl[p._active_act], [V.suspension_force_max, -V.suspension_force_max, 10, -10]
    )
    p.apply(Commands(np.full(4, -5.0), np.zeros(4)))
    np.testing.assert_allclose(p.data.ctrl[p._brake_act], 0.0)
    assert p.brake_pressure_max == V.brake_pressure_max
    assert p.suspension_force_max == V.suspension_force_max


def test_apply_clips_as_np_clip_and_refuses_nan():
    # apply() clips on plain floats: the same values as np.clip, +-inf to the limit, NaN refused
    p = Plant(V, speed_kmh=30.0)
    pres = np.array([math.inf, -math.inf, 3.0e6, V.brake_pressure_max * 2])
    force = np.array([-math.inf, math.inf, -1.5, 0.0])
    p.apply(Commands(pres, force))
    np.testing.assert_array_equal(
        p.data.ctrl[p._brake_act], np.clip(pres, 0.0, V.brake_pressure_max)
    )
    lim = V.suspension_force_max
    np.testing.assert_array_equal(p.data.ctrl[p._active_act], np.clip(force, -lim, lim))
    for bad in (
        Commands(np.array([0.0, math.nan, 0.0, 0.0]), np.zeros(4)),
        Commands(np.zeros(4), np.array([math.nan, 0.0, 0.0, 0.0])),
    ):
        with pytest.raises(SimulationError, match="non-finite actuator command"):
            p.apply(bad)


def test_iso_signs_in_a_left_turn():
    p = Plant(V, speed_kmh=60.0)
    tr = simulate(p, Steer(30.0))
    late = tr.t > 0.8
    # left handwheel -> left yaw, left a_y, body leans right (phi > 0), outer (right) wheels loaded
    assert np.all(tr["yaw_rate"][late] > 0) and np.all(tr["ay"][late] > 0)
    assert np.all(tr["roll"][late] > 0)
    fz = tr.corners("normal_load")[late]
    assert np.all(fz[:, 1] > fz[:, 0]) and np.all(tr["ltr"][late] < 0)
    # front wheels steered by handwheel / steering ratio (position servo, ~ms lag)
    # (rtol 5e-3: the servo's 20 kN m/rad gives ~2 N m of tyre moment about the cambered
    # steer axis 0.2 % of the angle)
    np.testing.assert_allclose(tr["steer"][late], math.radians(30) / p.steering_ratio, rtol=5e-3)
    # the right (outer) suspension compresses
    trav = tr.corners("suspension_travel")[late]
    assert np.all(trav[:, 1] > 0) and np.all(trav[:, 0] < 0)
    assert len(SIGNALS) + len(SENSING_SIGNALS) == len(tr.names)  # sensing columns NaN here


@pytest.mark.parametrize("tyre", ["realistic", "matched"])
def test_native_and_numpy_paths_agree(tyre):
    # the compiled fast path is a port of the NumPy reference: same trace to rounding,
    # for each tyre set (realistic uses the load-dependent curvature, slip-stiffness and
    # combined-slip curvature terms the matched set has at zero)
    def run(native):
        p = Plant(V, speed_kmh=70.0, native=native, tyre=tyre)
        cmd = Commands(np.array([3e6, 0, 3e6, 0]), np.array([300.0, -300, 300, -300]))
        return p, simulate(p, Steer(60.0, 0.8), callback=lambda meas: cmd)

    pn, a = run(True)
    if not pn.native:
        pytest.skip("no C compiler: the native path is not available")
    _, b = run(False)
    for n in a.names:
        np.testing.assert_allclose(a[n], b[n], rtol=1e-7, atol=1e-7, err_msg=n)


def test_native_and_numpy_paths_agree_on_the_stops_and_the_tipping_geometry():
    # a fishhook that loads the bump stops and tips the car onto its outer wheels
    from scenarios.fishhook import Fishhook

    def run(native):
        p = Plant(V, speed_kmh=80.0, native=native)
        return p, simulate(p, Fishhook(amplitude_deg=221.0), duration=3.2)

    pn, a = run(True)
    if not pn.native:
        pytest.skip("no C compiler: the native path is not available")
    _, b = run(False)
    assert np.abs(a.corners("stop_force")).max() > 1000.0  # the stops are in play
    margins = np.minimum(a["tip_margin_left"], a["tip_margin_right"])
    assert margins.min() < 0.1  # the CG near the outer tipping plane
    for n in a.names:
        np.testing.assert_allclose(a[n], b[n], rtol=1e-6, atol=1e-6, err_msg=n)


def test_non_finite_state_and_warnings_raise(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the cwd
    p = Plant(V, speed_kmh=30.0)
    p.data.qvel[0] = np.nan
    # MuJoCo itself flags the NaN (BADQVEL) and resets; either way the step raises
    with pytest.raises(SimulationError, match="BADQVEL|non-finite"):
        p.step(1)
    p = Plant(V, speed_kmh=30.0)
    p.data.warning.number[mujoco.mjtWarning.mjWARN_BADQACC] = 1
    with pytest.raises(SimulationError, match="BADQACC"):
        p.step(1)


def test_overturned_vehicle_lands_without_blowing_up():
    # CG 0.8 m at 80 km/h with a 221-deg fishhook-like steer: it rolls over; the chassis
    # boxes land on the road and the run ends without warnings (SimulationError otherwise)
    @dataclass(frozen=True)
    class Hook:
        duration: float = 4.0

        def steer_program(self):
            a = math.radians(221.0)
            return lambda t, meas: (
                a * float(np.interp(t, [0, 0.3, 0.6, 0.85, 1.45], [0, 0, 1, 1, -1]))
            )

    tr = simulate(Plant(V, speed_kmh=80.0, cg_height_m=0.8), Hook())
    assert np.abs(tr["body_roll"]).max() > math.radians(90)
    assert np.all(np.isfinite(tr["z"]))
    # no energy from nowhere: the sprung mass's translational + potential energy never
    # exceeds what the vehicle started with (a tripped car may vault, but not gain energy)
    vz = np.gradient(tr["z"], tr.t)
    e = 0.5 * V.ms * (tr["speed"] ** 2 + vz**2) + V.ms * G * tr["z"]
    spin = 4 * 0.5 * 1.0 * (80 / 3.6 / V.wheel_radius) ** 2  # wheels' spin energy at the start
    assert e.max() <= e[0] + spin + 0.5 * (V.m - V.ms) * (80 / 3.6) ** 2


@pytest.mark.parametrize("native", [True, False])
def test_a_released_brake_carries_no_torque_and_leaves_no_friction_row(native):
    # the brake is the spin joint's friction loss K_B P (Eq. 15) with P the 60 ms lag of the
    # command; after a release the lag's exponential tail never reaches zero, so without a
    # floor each released wheel kept a friction-loss constraint row for the rest of the run
    from bench.plant.reference import BRAKE_OFF_PA

    p = Plant(V, speed_kmh=60.0, native=native)
    if native and not p.native:
        pytest.skip("no C compiler: the native path is not available")
    m, d = p.model, p.data
    full = Commands(np.full(4, 5e6), np.zeros(4))
    for _ in range(20):  # 0.2 s of 5 MPa on every wheel
        p.apply(full)
        p.step(10)
    assert d.nf == 4  # one friction row per braked wheel
    released = Commands(np.zeros(4), np.zeros(4))
    seen_tail = False
    for _ in range(150):  # 1.5 s released: 5 MPa e^(-t / 60 ms) falls through 1 Pa at ~0.93 s
        p.apply(released)
        p.step(10)
        lagged = d.act[p._brake_actadr]
        loss = m.dof_frictionloss[p._spin_dof]
        on = lagged > BRAKE_OFF_PA
        np.testing.assert_array_equal(loss[on], p._kb * lagged[on])  # K_B P above the floor
        np.testing.assert_array_equal(loss[~on], 0.0)
        seen_tail |= bool(on.any())
    assert seen_tail and d.nf == 0 and np.all(d.act[p._brake_actadr] < BRAKE_OFF_PA)
