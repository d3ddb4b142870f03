"""The MuJoCo small SUV as a plant: compile with per-run overrides, step with tyres, read out.

:class:`Plant` compiles ``models/small_suv/scene.xml`` through :class:`mujoco.MjSpec`
with the vehicle parameter set and the run's overrides applied (CG height,
payload, road mu, entry speed, physics timestep; never by copying XML),
settles the vehicle on its suspension, and puts it at the entry speed with
the wheels spinning to match. Every physics step the Magic Formula tyres
(:mod:`bench.plant.tyre`) turn the previous step's normal loads (MuJoCo's wheel
contacts, read by touch sensors after ``mj_step``: the documented 1 ms lag)
and the wheel slips into forces applied at the contact points.

How the model realises the design parameters (SPEC §1) is in
``models/small_suv/README.md``; :func:`suspension_design` computes it.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import mujoco
import numpy as np

from bench.plant import settled
from bench.plant.controls import ControlWriter
from bench.plant.geometry import StopLaw, arm_geometry
from bench.plant.payload import laden_inertia, payload_inputs, scaled_tyre
from bench.plant.readout import Readout
from bench.plant.reference import BRAKE_OFF_PA, numpy_tyre_step
from bench.plant.signals import CORNERS, SIGNALS
from bench.plant.suspension import SuspensionDesign, suspension_design
from bench.plant.tyre import TyreParams, Tyres, tyre_params
from controllers.interface import Commands
from models.params import DEFAULT_TYRE, TyreSet, VehicleParams, load_tyre
from models.validate import finite_in_range as _check

__all__ = ["Plant", "SimulationError", "SuspensionDesign", "suspension_design", "MODEL_DIR"]

MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "small_suv"
SCENE_XML = MODEL_DIR / "scene.xml"


class SimulationError(RuntimeError):
    """MuJoCo warned (instability, contact overflow, ...) or the state went non-finite."""


def _numeric(spec: mujoco.MjSpec, name: str) -> np.ndarray:
    n = spec.numeric(name)
    if n is None:
        raise ValueError(f"model {SCENE_XML} lacks <numeric name='{name}'>")
    return np.array(n.data, dtype=float)


class Plant(Readout):
    """The small SUV, compiled for one run.

    Parameters
    ----------
    vehicle : VehicleParams
        Parameter set (masses, inertias, geometry, roll stiffness/damping,
        cornering stiffness, steering ratio, actuator lags and limits).
    cg_height_m : float or None
        Sprung-mass CG height above the road, m (None: the tyre set's
        calibrated height; with explicit ``TyreParams`` the model's
        ``<numeric name="cg_height_default">``). The roll centre stays
        where the suspension puts it, so ``hs = cg_height_m - roll_centre_height``.
    mu : float
        Road friction coefficient, 1.
    speed_kmh : float
        Entry speed, km/h.
    payload_kg, payload_height_m, cornering_stiffness_scale : float, float or None, float
        Payload kg, its height m (None: at the CG; :mod:`bench.plant.payload`); tyre Calpha x.
    physics_dt : float
        Physics timestep, s.
    tyre : str, TyreSet, TyreParams or None
        The tyre set (``models/params/tyre``, by name or loaded; None:
        :data:`DEFAULT_TYRE`), turned into the four tyres at the static corner
        loads (:func:`bench.plant.tyre.tyre_params`); or explicit
        ``TyreParams``.
    steering_ratio : float or None
        Handwheel / road-wheel angle (None: the tyre set's calibrated ratio;
        with explicit ``TyreParams`` the vehicle set's).
    native : bool
        Use the compiled fast path (:mod:`bench.plant.native`) when it is available;
        False forces the NumPy reference implementation (same trace, slower).
    tyre_static_friction : float or None
        Coulomb friction of the tyres on the road (MuJoCo contacts with
        ``condim 3``) on top of the Magic Formula, 1: for a vehicle parked on a
        tilt table, whose slip-based tyres would creep (None: off, the tyre
        contacts carry normal force only).
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        *,
        cg_height_m: float | None = None,
        mu: float = 1.1,
        speed_kmh: float = 80.0,
        payload_kg: float = 0.0,
        physics_dt: float = 0.001,
        tyre: str | TyreSet | TyreParams | None = None,
        steering_ratio: float | None = None,
        native: bool = True,
        tyre_static_friction: float | None = None,
        payload_height_m: float | None = None,
        cornering_stiffness_scale: float = 1.0,
    ) -> None:
        self.vehicle = vehicle
        if tyre is None or isinstance(tyre, str):
            tyre = load_tyre(DEFAULT_TYRE if tyre is None else tyre)
        self.tyre_set = tyre if isinstance(tyre, TyreSet) else None
        """The tyre set the tyres come from (None: explicit ``TyreParams``)."""
        if steering_ratio is None:
            steering_ratio = (
                vehicle.steering_ratio if self.tyre_set is None else tyre.steering_ratio
            )
        self.steering_ratio = _check("steering_ratio", steering_ratio, 1.0, 100.0)
        """Handwheel / road-wheel angle of this plant, 1."""
        self.mu = _check("mu", mu, 0.05, 2.0)
        self.speed_kmh = _check("speed_kmh", speed_kmh, 0.0, 250.0)
        self.payload_kg = _check("payload_kg", payload_kg, 0.0, 2000.0)
        self._dt = _check("physics_dt", physics_dt, 1e-5, 0.005)
        self._static_friction = (
            None
            if tyre_static_friction is None
            else _check("tyre_static_friction", tyre_static_friction, 0.1, 5.0)
        )
        spec = mujoco.MjSpec.from_file(str(SCENE_XML))
        h_rc = float(_numeric(spec, "roll_centre_height")[0])
        if cg_height_m is None and self.tyre_set is not None:
            cg_height_m = self.tyre_set.cg_height_m
        elif cg_height_m is None:
            cg_height_m = float(_numeric(spec, "cg_height_default")[0])
        lo = round(h_rc + 0.05, 3)
        self.unladen_cg_height_m = _check("cg_height_m", cg_height_m, max(0.3, lo), 1.5)
        self.payload_height_m, self.cornering_stiffness_scale, self._cg = payload_inputs(
            vehicle.ms, self.unladen_cg_height_m, payload_kg, payload_height_m, cornering_stiffness_scale, lo)  # fmt: skip
        unsprung_izz = np.zeros(4)
        for i, c in enumerate(CORNERS):
            for name in (f"hub_{c}", f"knuckle_{c}", f"wheel_{c}"):
                b = spec.body(name)
                if b is not None:
                    unsprung_izz[i] += b.inertia[2]
        wheel_mass = spec.body("wheel_fl").mass
        self.suspension = des = suspension_design(
            vehicle,
            roll_centre_height=h_rc,
            front_share=float(_numeric(spec, "roll_stiffness_front_share")[0]),
            ride_frequency=tuple(_numeric(spec, "ride_frequency")[:2]),
            wheel_mass=wheel_mass,
            knuckle_mass=spec.body("knuckle_fl").mass,
            unsprung_izz=unsprung_izz,
            swing_arm_length=float(_numeric(spec, "swing_arm_length")[0]),
        )
        self.bump_stop = StopLaw.from_numeric(_numeric(spec, "bump_stop"))
        self.rebound_stop = StopLaw.from_numeric(_numeric(spec, "rebound_stop"))
        self._apply_spec(spec, des)
        self._spec = spec
        self.model = m = spec.compile()
        self.data = mujoco.MjData(m)
        self._index(m)
        if self.tyre_set is not None:
            tyre = tyre_params(self.tyre_set, vehicle, des.static_load)
        self.tyres = Tyres(scaled_tyre(tyre, self.cornering_stiffness_scale))
        self._vmin = self.tyres.params.v_min
        self._native = self._setup_native() if native else None
        self._handwheel = 0.0
        self._last = None
        v = vehicle
        self._controls = ControlWriter(
            self.data.ctrl, self._brake_act, self._active_act,
            v.brake_pressure_max, v.suspension_force_max)  # fmt: skip
        self.apply(Commands.zero())
        self._settled_key = ck = settled.key(
            vehicle=vehicle, tyre=tyre, cg=self.unladen_cg_height_m, payload=(
                self.payload_kg, self.payload_height_m, self.cornering_stiffness_scale),
            ratio=self.steering_ratio, mu=self.mu, dt=self._dt, table=self._static_friction,
            native=self._native is not None)  # fmt: skip
        if (hit := settled.get(ck, m)) is None:
            self._settle_at_rest()
            settled.put(ck, m, self.data)
        else:  # settled before: the same state (bench.plant.settled)
            settled.restore(m, self.data, hit)
        self._launch()

    # ------------------------------------------------------------------ build
    def _apply_spec(self, spec: mujoco.MjSpec, des: SuspensionDesign) -> None:
        v = self.vehicle
        r = v.wheel_radius
        t2 = v.track / 2
        spec.option.timestep = self._dt
        ch = spec.body("chassis")
        ch.mass = v.ms + self.payload_kg
        ch.ipos = [des.x_sprung, 0.0, self._cg]
        ch.inertia = laden_inertia(des.sprung_inertia, v.ms, self.unladen_cg_height_m,
                                   self.payload_kg, self.payload_height_m, self._cg)  # fmt: skip
        spec.site("cg").pos = [des.x_sprung, 0.0, self._cg]
        x = {"f": v.lf, "r": -v.lr}
        for i, corner in enumerate(CORNERS):
            side = 1.0 if corner[1] == "l" else -1.0
            spec.body(f"hub_{corner}").pos = [x[corner[0]], side * t2, r]
            spec.body(f"hub_{corner}").mass = des.hub_mass[i]
            j = spec.joint(f"susp_{corner}")
            # hinge at the instant centre: des.arm inboard, on the contact-roll centre line
            h_ic = des.roll_centre_height * des.arm / t2
            j.pos = [0.0, -side * des.arm, h_ic - r]
            j.axis = [side, 0.0, 0.0]
            j.range = [-self.rebound_stop.end_travel / des.arm, self.bump_stop.end_travel / des.arm]
            j.stiffness[0] = des.corner_spring[i]
            j.springref = des.springref[i]
            j.damping[0] = des.damping
            tyre = spec.geom(f"tyre_{corner}")
            tyre.size = [r, tyre.size[1], r]
            if self._static_friction is not None:
                tyre.condim = 3
                tyre.friction[0] = self._static_friction
            spec.geom(f"tyre_{corner}_visual").size[0] = r
            spec.site(f"contact_{corner}").size[0] = r + 0.02
            a = spec.actuator(f"brake_{corner}")
            a.dynprm[0] = v.brake_tau
            a.ctrlrange = [0.0, v.brake_pressure_max]
            a = spec.actuator(f"active_{corner}")
            a.dynprm[0] = v.suspension_tau
            a.ctrlrange = [-v.suspension_force_max, v.suspension_force_max]
            a.gear[0] = -des.arm  # force F at the wheel: hinge torque -F L (positive F lifts)
        for k, axle in enumerate(("front", "rear")):
            t = spec.tendon(f"heave_{axle}")
            t.stiffness[0] = des.heave_spring[k]
            t.springlength = [2 * des.springref[2 * k]] * 2
        spec.geom("road").friction[0] = self.mu
        for g in ("body_lower", "body_upper"):
            spec.geom(g).friction[0] = self.mu

    def _index(self, m: mujoco.MjModel) -> None:
        def jid(name: str) -> int:
            return m.joint(name).id

        self._chassis = m.body("chassis").id
        self._root_qpos = m.jnt_qposadr[jid("root")]
        self._root_dof = m.jnt_dofadr[jid("root")]
        self._wheel_b = np.array([m.body(f"wheel_{c}").id for c in CORNERS])
        self._carrier_b = np.array(
            [m.body(f"knuckle_{c}" if c[0] == "f" else f"hub_{c}").id for c in CORNERS]
        )
        self._spin_dof = np.array([m.jnt_dofadr[jid(f"spin_{c}")] for c in CORNERS])
        self._susp_qpos = np.array([m.jnt_qposadr[jid(f"susp_{c}")] for c in CORNERS])
        self._susp_dof = np.array([m.jnt_dofadr[jid(f"susp_{c}")] for c in CORNERS])
        self._steer_qpos = np.array([m.jnt_qposadr[jid(f"steer_{c}")] for c in ("fl", "fr")])
        self._steer_act = np.array([m.actuator(f"steer_{c}").id for c in ("fl", "fr")])
        self._brake_act = np.array([m.actuator(f"brake_{c}").id for c in CORNERS])
        self._active_act = np.array([m.actuator(f"active_{c}").id for c in CORNERS])
        self._brake_actadr = m.actuator_actadr[self._brake_act]
        self._active_actadr = m.actuator_actadr[self._active_act]
        self._touch = np.array([m.sensor_adr[m.sensor(f"load_{c}").id] for c in CORNERS])
        a = m.sensor_adr[m.sensor("cg_accel").id]
        self._accel = slice(a, a + 3)
        self._ipos = m.body_ipos[self._chassis].copy()
        self._r = self.vehicle.wheel_radius
        self._half_width = float(m.geom_size[m.geom("tyre_fl").id][1])
        self._arm = self.suspension.arm
        self._kb = self.vehicle.brake_gain
        self._xfrc = np.zeros((4, 6))
        # per-wheel tyre state of the last physics step (for the trace and measure)
        self._fz = np.zeros(4)
        self._fx = np.zeros(4)
        self._fy = np.zeros(4)
        self._kappa = np.zeros(4)
        self._alpha = np.zeros(4)
        self._travel0 = np.zeros(4)
        self._lift = np.zeros(4)
        self._stop = np.zeros(4)
        self._margin = np.zeros(2)
        self._arm_geo = arm_geometry(m, CORNERS)
        self._h_rc = self.suspension.roll_centre_height
        self._gravity_tilt = 0.0  # the model's gravity is the road normal until set_gravity
        self._R9 = np.empty(9)
        self._ipos_t = tuple(float(x) for x in self._ipos)
        self._kin = None
        self._kin_time = None
        self._vec = np.empty(len(SIGNALS))

    def _setup_native(self):
        from bench.plant import native

        lib = native.load()
        if lib is None:
            return None
        c = native.SuvTyre()
        for name in (
            "wheel_b",
            "carrier_b",
            "spin_dof",
            "touch_adr",
            "brake_actadr",
            "susp_qpos",
            "susp_dof",
        ):
            arr = {"touch_adr": self._touch, "brake_actadr": self._brake_actadr}.get(name)
            arr = getattr(self, "_" + name) if arr is None else arr
            getattr(c, name)[:] = [int(x) for x in arr]
        c.chassis = int(self._chassis)
        c.r, c.kb, c.mu, c.vmin = self._r, self._kb, self.mu, self._vmin
        c.p_off = BRAKE_OFF_PA
        c.half_width = self._half_width
        c.arm = self._arm
        c.bump[:] = self.bump_stop.as_array()
        c.rebound[:] = self.rebound_stop.as_array()
        c.arm_geo[:] = [x for corner in self._arm_geo for x in corner]
        t = self.tyres
        c.ca_scale[:] = list(t._ca_scale)
        c.inv_a4fz0[:] = list(t._inv_a4fz0)
        c.inv_fz0[:] = list(t._inv_fz0)
        p = t.params
        for n in native.TYRE_COEFFICIENTS:
            setattr(c, n, float(getattr(p, n)))
        c.muyx = float(p.mu_y_over_mu_x)
        self._c = c
        self._cref = ctypes.byref(c)
        self._maddr = ctypes.c_void_p(self.model._address)
        self._daddr = ctypes.c_void_p(self.data._address)
        # zero-copy views of the last-step tyre outputs
        self._cview = {
            n: np.ctypeslib.as_array(getattr(c, n))
            for n in ("fz", "fx", "fy", "kappa", "alpha", "lift", "stop", "margin", "susp_roll")
        }
        self._roll_fn = lib.suv_suspension_roll
        return lib

    def _settle_at_rest(self, seconds: float = 3.0) -> None:
        """Let the vehicle settle at rest (up to ``seconds``, until every velocity is below 1e-4)."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        self._tyre_step()
        chunk = int(round(0.25 / self._dt))
        for _ in range(int(round(seconds / 0.25))):
            self.step(chunk, when="settling")
            if np.abs(d.qvel).max() < 1e-4:
                break

    def _launch(self) -> None:
        """From rest, set the entry speed (wheels spinning to match) and start the clock."""
        m, d = self.model, self.data
        q0, v0 = self._root_qpos, self._root_dof
        d.qpos[q0 : q0 + 2] = 0.0
        d.qvel[:] = 0.0
        v = self.speed_kmh / 3.6
        # straight ahead along the road (horizontal: a vertical component from the static
        # pitch would load the stiff tyre contacts' damping)
        d.qvel[v0 : v0 + 3] = (v, 0.0, 0.0)
        d.qvel[self._spin_dof] = v / self._r
        d.act[:] = 0.0
        d.ctrl[:] = 0.0
        self._controls.forget()
        d.time = 0.0
        d.xfrc_applied[:] = 0.0
        d.qfrc_applied[:] = 0.0
        m.dof_damping[self._spin_dof] = 0.0
        d.warning.number[:] = 0
        mujoco.mj_forward(m, d)
        self._travel0 = d.qpos[self._susp_qpos].copy()
        self._tyre_step()

    # ------------------------------------------------------------------ properties
    @property
    def physics_dt(self) -> float:
        """Physics timestep, s."""
        return self._dt

    @property
    def cg_height_m(self) -> float:
        """Sprung-mass CG height above the road used for this run, m."""
        return self._cg

    @property
    def roll_centre_height_m(self) -> float:
        """Roll-axis height above the road, m (a property of the suspension geometry)."""
        return self.suspension.roll_centre_height

    @property
    def hs_m(self) -> float:
        """Sprung CG height above the roll axis for this run, m."""
        return self._cg - self.suspension.roll_centre_height

    @property
    def brake_pressure_max(self) -> float:
        """Brake pressure limit, Pa."""
        return self.vehicle.brake_pressure_max

    @property
    def suspension_force_max(self) -> float:
        """Active-suspension force limit per corner, N."""
        return self.vehicle.suspension_force_max

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return self.data.time

    def mjcf_xml(self) -> str:
        """The compiled model (with this run's overrides) as MJCF text.

        ``MjSpec.to_xml`` costs ~20 ms, a tenth of a 10 s run, so the text is
        kept per process by :func:`bench.plant.settled.xml` under the plant's
        settled-vehicle key: the runs of a sweep or of several controllers on
        one plant pay it once.
        """
        return settled.xml(self._settled_key, self._spec)

    # ------------------------------------------------------------------ inputs
    def set_handwheel(self, angle_rad: float) -> None:
        """Set the handwheel angle, rad (road-wheel angle = angle / steering ratio)."""
        if not math.isfinite(angle_rad):
            raise SimulationError(f"handwheel angle is not finite ({angle_rad})")
        self._handwheel = float(angle_rad)
        self.data.ctrl[self._steer_act] = angle_rad / self.steering_ratio

    def set_gravity(self, gravity: tuple[float, float, float]) -> None:
        """Set the gravity vector in the world (road) frame, m/s^2 (the tilt table tilts it)."""
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise SimulationError(f"gravity must be 3 finite numbers, got {gravity!r}")
        self.model.opt.gravity[:] = g
        n = float(np.linalg.norm(g))
        self._gravity_tilt = math.acos(max(-1.0, min(1.0, -g[2] / n))) if n > 0 else 0.0

    @property
    def wheel_lift(self) -> np.ndarray:
        """(4,) height of each tyre's lowest point above the road at the last step, m."""
        return self._lift.copy()

    @property
    def gravity_tilt(self) -> float:
        """Angle between gravity and the road's downward normal, rad (the tilt-table angle)."""
        return self._gravity_tilt

    def apply(self, commands: Commands) -> None:
        """Set brake pressure (Pa) and active-suspension force (N) demands, clipped to the limits.

        Re-applying the same all-zero :class:`Commands` object (the loop's
        "no control") is skipped as nothing changes; a group of demands whose bytes are
        the last written ones is not written again (:class:`bench.plant.controls.ControlWriter`).
        """
        if (
            commands is self._last
            and not commands.brake_pressure.any()
            and not commands.suspension_force.any()
        ):
            return
        if not self._controls.write(commands.brake_pressure, commands.suspension_force):
            raise SimulationError("non-finite actuator command")
        self._last = commands

    # ------------------------------------------------------------------ stepping
    def _tyre_step(self) -> None:
        """Tyre forces from the last forward pass, applied for the next step (the hot path)."""
        if self._native is not None:
            self._native.suv_tyre_step(self._maddr, self._daddr, self._cref)
            v = self._cview
            self._fz, self._fx, self._fy = v["fz"], v["fx"], v["fy"]
            self._kappa, self._alpha, self._lift = v["kappa"], v["alpha"], v["lift"]
            self._stop, self._margin = v["stop"], v["margin"]
            return
        numpy_tyre_step(self)

    def step(self, n: int = 1, *, when: str | None = None) -> None:
        """Advance ``n`` physics steps (tyre forces every step); raise on MuJoCo warnings."""
        m, d = self.model, self.data
        if self._native is not None:
            self._native.suv_step(self._maddr, self._daddr, self._cref, int(n))
            v = self._cview
            self._fz, self._fx, self._fy = v["fz"], v["fx"], v["fy"]
            self._kappa, self._alpha, self._lift = v["kappa"], v["alpha"], v["lift"]
            self._stop, self._margin = v["stop"], v["margin"]
        else:
            tyre_step, mj_step = self._tyre_step, mujoco.mj_step
            for _ in range(n):
                mj_step(m, d)
                tyre_step()
        self._check_state(when or f"t = {d.time:.3f} s")

    @property
    def native(self) -> bool:
        """True if the compiled fast path is stepping this plant."""
        return self._native is not None

    def _check_state(self, when: str) -> None:
        d = self.data
        if d.warning.number.any():
            names = [
                name.removeprefix("mjWARN_")
                for name, w in mujoco.mjtWarning.__members__.items()
                if int(w) < len(d.warning.number) and d.warning.number[int(w)] > 0
            ]
            raise SimulationError(f"MuJoCo warning(s) {', '.join(names)} at {when}")
        # a NaN or inf anywhere makes the sum non-finite (one reduction per array)
        if not math.isfinite(d.qpos.sum() + d.qvel.sum() + d.act.sum()):
            raise SimulationError(f"non-finite state at {when}")
