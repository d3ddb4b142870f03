"""Build and load the native tyre/step fast path (``bench/plant/native.c``) with ctypes.

The C file is compiled on first use with the system C compiler (:data:`FLAGS`) against the
headers and ``libmujoco`` shipped in the installed ``mujoco`` wheel, into a
cache folder keyed by the source, the MuJoCo version and the flags
(``$ROLLOVER_BENCH_CACHE`` or ``~/.cache/rollover-bench``). Next to each build,
``native-<key>.json`` records its size and SHA-256: a cached library is checked
against it before it is loaded (a truncated file would be mapped and kill the
process with SIGBUS) and rebuilt when it does not match. A cache folder that
cannot be written gets a build in a temporary folder, for this process only.
Without a compiler (or with ``ROLLOVER_BENCH_NATIVE=0``) :func:`load` returns
None and the plant uses its NumPy implementation, which gives the same trace,
only slower; unless asked for by that variable, the fallback is said once on
stderr.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import NamedTuple

import mujoco

SOURCE = Path(__file__).with_name("native.c")

TYRE_COEFFICIENTS = (
    "c_kappa", "kx2", "kx3", "cy", "ey", "ey2", "cx", "ex", "ex2", "ky4", "dmu", "dmu_x",
    "rbx1", "rbx2", "cxa", "rex1", "rex2", "rby1", "rby2", "cyk", "rey1", "rey2",
)  # fmt: skip
"""The TyreParams scalars copied into ``SuvTyre`` under the same name (plus ``muyx``)."""

FLAGS = ("-O2", "-ffp-contract=off", "-shared", "-fPIC")
"""Compiler flags (part of the build's cache key). ``-ffp-contract=off``: no fused
multiply-adds, so the compiled observer matches its Python reference bit for bit."""

_D4 = ctypes.c_double * 4
_I4 = ctypes.c_int * 4


class SuvTyre(ctypes.Structure):
    """Mirror of ``SuvTyre`` in native.c (indices, constants, last-step tyre outputs)."""

    _fields_ = [
        ("wheel_b", _I4),
        ("carrier_b", _I4),
        ("spin_dof", _I4),
        ("touch_adr", _I4),
        ("brake_actadr", _I4),
        ("susp_qpos", _I4),
        ("susp_dof", _I4),
        ("chassis", ctypes.c_int),
        ("r", ctypes.c_double),
        ("kb", ctypes.c_double),
        ("mu", ctypes.c_double),
        ("vmin", ctypes.c_double),
        ("half_width", ctypes.c_double),
        ("arm", ctypes.c_double),
        ("bump", _D4),
        ("rebound", _D4),
        ("ca_scale", _D4),
        ("inv_a4fz0", _D4),
        ("inv_fz0", _D4),
        *[
            (n, ctypes.c_double)
            for n in (
                "c_kappa",
                "kx2",
                "kx3",
                "cy",
                "ey",
                "ey2",
                "cx",
                "ex",
                "ex2",
                "ky4",
                "dmu",
                "dmu_x",
                "muyx",
                "rbx1",
                "rbx2",
                "cxa",
                "rex1",
                "rex2",
                "rby1",
                "rby2",
                "cyk",
                "rey1",
                "rey2",
            )
        ],
        ("fz", _D4),
        ("fx", _D4),
        ("fy", _D4),
        ("kappa", _D4),
        ("alpha", _D4),
        ("lift", _D4),
        ("stop", _D4),
        ("contact", ctypes.c_double * 12),
        ("margin", ctypes.c_double * 2),
        ("arm_geo", ctypes.c_double * 20),
        ("susp_roll", ctypes.c_double * 2),
        ("p_off", ctypes.c_double),
    ]


OBS_NCH, OBS_HMAX, OBS_NIN, OBS_NOUT = 9, 64, 19, 38
"""Sizes of ``ObsState`` in native.c: channels, delay-line rows, inputs and outputs a step."""


class ObsState(ctypes.Structure):
    """Mirror of ``ObsState`` in native.c: the compiled observer's constants and state.

    Filled and read by ``controllers.observer`` (its compiled path); the field
    meanings are in native.c.
    """

    _fields_ = [
        ("M", ctypes.c_int),
        ("age_a", ctypes.c_int * OBS_NCH),
        ("age_b", ctypes.c_int * OBS_NCH),
        ("tone", ctypes.c_int),
        ("filter", ctypes.c_int),
        ("block", ctypes.c_int),
        ("n_models", ctypes.c_int),
        ("frac", ctypes.c_double * OBS_NCH),
        ("res", ctypes.c_double * OBS_NCH),
        ("fs", ctypes.c_double * OBS_NCH),
        *[
            (n, ctypes.c_double)
            for n in "g ratio pitch timeout radius lf dt k_speed a_brake a_susp yaw_gain roll_gain".split()
        ],
        ("xs", _D4),
        ("ys", _D4),
        *[(n, ctypes.c_double) for n in "r0 r1 pseudo0 pseudo1 vx_min vx_bin".split()],
        *[(n, ctypes.c_void_p) for n in "noise bias x P Q models".split()],
        *[(n, ctypes.c_int) for n in "k primed started n head".split()],
        ("hist", ctypes.c_double * (OBS_HMAX * OBS_NCH)),
        *[
            (n, _D4)
            for n in "tw_theta tw_t tw_w tw_edge tw_t_edge tw_ref_edge tw_ref_t tw_value".split()
        ],
        *[(n, ctypes.c_double) for n in "speed m_yaw m_roll am_prev".split()],
        ("sensed", ctypes.c_double * OBS_NCH),
        ("in", ctypes.c_double * OBS_NIN),
        ("out", ctypes.c_double * OBS_NOUT),
    ]


class ObserverKernel(NamedTuple):
    """The compiled sensing step the bench hands to ``controllers.observer.Observer``.

    Attributes
    ----------
    kalman : ctypes function
        ``est_kalman_step`` (the filter's step alone, for the Python observer).
    step, resume : ctypes functions
        ``obs_step(ObsState*)`` and ``obs_resume(ObsState*)``, returning 0 (done),
        1 (the filter's model for this speed bin is missing: add it, then resume),
        2 (the noise block is used up: draw the next, then step again) or 3 (a wheel
        speed is not finite: the tone wheel cannot count it; nothing done).
    state : type
        :class:`ObsState`.
    """

    kalman: object
    step: object
    resume: object
    state: type


class RscState(ctypes.Structure):
    """Mirror of ``RscState`` in native.c: the compiled rsc step's constants and state.

    Filled and read by ``controllers.compiled_rsc``; the field meanings are in native.c.
    """

    _fields_ = [
        ("has_limit", ctypes.c_int),
        ("has_abs", ctypes.c_int),
        *[
            (n, ctypes.c_double)
            for n in (
                "ry_a ry_c0 ry_c1 kr_num kr_den0 kr_m kr_us limit c_ay c_phi t_p on full off "
                "e_db k_esc kp drop p_max kb abs_a step_up lo hi rel tp inv_dt v_min"
            ).split()
        ],
        ("activations", ctypes.c_longlong),
        ("active_steps", ctypes.c_longlong),
        *[(n, ctypes.c_int) for n in ("stage", "outer", "idle")],
        *[(n, _I4) for n in ("phase", "active", "dumped")],
        *[(n, ctypes.c_double) for n in ("index", "value", "v_prev", "pf", "pr")],
        *[(n, _D4) for n in ("p_est", "last_cmd", "b_prev")],
        ("in", ctypes.c_double * 10),
        ("out", ctypes.c_double * 6),
    ]


class RscKernel(NamedTuple):
    """The compiled rsc control step the bench hands to ``controllers.compiled_rsc``.

    Attributes
    ----------
    step : ctypes function
        ``rsc_step(RscState*)``, without argtypes: called with ``ctypes.byref(state)``;
        returns 0 (done) or 1 (nothing done: the reference yaw gain's
        denominator is not > 0; the caller runs the Python step, which raises or gives it).
    state : type
        :class:`RscState`.
    """

    step: object
    state: type


PROGRESS: list = []
"""Callables ``f(text)`` told when the library is compiled (the first run, ~1 s)."""

_lib: ctypes.CDLL | None = None
_tried = False


def _digest(path: Path) -> dict:
    data = path.read_bytes()
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def manifest_path(lib: Path) -> Path:
    """The record of a build: ``native-<key>.json`` next to ``native-<key>.so``."""
    return lib.with_suffix(".json")


def verified(lib: Path) -> bool:
    """True if ``lib`` exists and has the size and SHA-256 recorded when it was built."""
    try:
        rec = json.loads(manifest_path(lib).read_text())
        return isinstance(rec, dict) and _digest(lib) == {
            "size": rec.get("size"),
            "sha256": rec.get("sha256"),
        }
    except (OSError, ValueError):
        return False


def _build(out: Path) -> None:
    """Compile ``native.c`` to ``out`` and record its size and hash (both renamed atomically)."""
    pkg = Path(mujoco.__file__).parent
    libs = sorted(pkg.glob("libmujoco.so*")) or sorted(pkg.glob("libmujoco*.dylib"))
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not libs or cc is None:
        raise OSError("no C compiler or no libmujoco in the mujoco wheel")
    out.parent.mkdir(parents=True, exist_ok=True)
    for tell in PROGRESS:
        tell("compiling the tyre step (C, once per MuJoCo version)")
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        tmp_out = Path(tmp) / out.name
        cmd = [
            cc,
            *FLAGS,
            str(SOURCE),
            f"-I{pkg / 'include'}",
            str(libs[0]),
            f"-Wl,-rpath,{pkg}",
            "-lm",
            "-o",
            str(tmp_out),
        ]
        subprocess.run(cmd, check=True, capture_output=True)
        tmp_rec = Path(tmp) / "manifest.json"
        tmp_rec.write_text(json.dumps({**_digest(tmp_out), "source": SOURCE.name}))
        os.replace(tmp_out, out)  # atomic: parallel workers may build at once
        os.replace(tmp_rec, manifest_path(out))


def _say(text: str) -> None:
    print(f"bench: {text}", file=sys.stderr, flush=True)


def load() -> ctypes.CDLL | None:
    """The compiled library (building it if needed), or None if that is not possible.

    Thread-safe: the first caller builds and loads under a lock, and every
    caller (threads of one Dask worker included) then gets the same answer,
    so two simulations in one process never run different tyre code paths.
    """
    global _lib, _tried
    if _tried:
        return _lib
    with _lock:
        if not _tried:
            _lib = _load()
            _tried = True
    return _lib


_lock = threading.Lock()


def _load() -> ctypes.CDLL | None:
    if os.environ.get("ROLLOVER_BENCH_NATIVE", "1") == "0":
        return None
    key = hashlib.sha256(
        SOURCE.read_bytes() + mujoco.__version__.encode() + " ".join(FLAGS).encode()
    ).hexdigest()[:16]
    from controllers.cache import cache_dir

    cache = cache_dir()
    path = cache / f"native-{key}.so"
    try:
        try:
            if not verified(path):  # missing, truncated, or from an interrupted build
                _build(path)
        except PermissionError:
            private = Path(tempfile.mkdtemp(prefix="rollover-bench-native-"))
            _say(f"cache folder {cache} is not writable: compiling the tyre step into "
                 f"{private} for this process (about a second each time)")  # fmt: skip
            path = private / path.name
            _build(path)
        lib = ctypes.CDLL(str(path))
        if path.parent.name.startswith("rollover-bench-native-"):
            shutil.rmtree(path.parent, ignore_errors=True)  # loaded: the mapping stays
    except (OSError, subprocess.CalledProcessError) as e:
        why = e.strerror or str(e) if isinstance(e, OSError) else "the C compiler failed"
        _say(f"cannot build the compiled tyre step ({' '.join(str(why).split())[:120]}): "
             "using the NumPy tyre path instead (same results, about 10x slower)")  # fmt: skip
        return None
    ptr = ctypes.c_void_p
    lib.suv_step.argtypes = [ptr, ptr, ctypes.POINTER(SuvTyre), ctypes.c_int]
    lib.suv_step.restype = None
    lib.suv_tyre_step.argtypes = [ptr, ptr, ctypes.POINTER(SuvTyre)]
    lib.suv_tyre_step.restype = None
    lib.suv_suspension_roll.argtypes = [ptr, ctypes.POINTER(SuvTyre)]
    lib.suv_suspension_roll.restype = None
    d, i = ctypes.c_double, ctypes.c_int
    lib.est_kalman_step.argtypes = [ptr] * 6 + [d] * 10 + [i] * 3
    lib.est_kalman_step.restype = None
    for f in (lib.obs_step, lib.obs_resume):  # (rsc_step: rsc_kernel, without argtypes)
        f.argtypes = [ptr]
        f.restype = ctypes.c_int
    lib.rsc_state_size.argtypes, lib.rsc_state_size.restype = [], ctypes.c_int
    if lib.rsc_state_size() != ctypes.sizeof(RscState):  # the mirror must match the C
        raise RuntimeError("bench/plant/native.py: RscState does not match native.c")
    return lib


def kalman_kernel():
    """The compiled Kalman step of the state estimator (``est_kalman_step`` in native.c),
    or None without the compiled library: what ``controllers.estimator.StateEstimator``
    takes as ``kernel`` (the bench hands it down; controllers do not import the bench)."""
    lib = load()
    return None if lib is None else lib.est_kalman_step


def observer_kernel() -> ObserverKernel | None:
    """The compiled sensing step (sensor model, speed, Kalman filter, slip; ``obs_step`` in
    native.c) with the Kalman step alone, or None without the compiled library: what
    ``controllers.observer.Observer`` takes as ``kernel``."""
    lib = load()
    if lib is None:
        return None
    return ObserverKernel(lib.est_kalman_step, lib.obs_step, lib.obs_resume, ObsState)


def rsc_kernel() -> RscKernel | None:
    """The compiled rsc control step (reference yaw, roll stability, ESC, ABS; ``rsc_step`` in
    native.c), or None without the compiled library: what
    ``controllers.compiled_rsc.compiled_loop`` takes as ``kernel``."""
    lib = load()
    if lib is None:
        return None
    step = lib["rsc_step"]  # a function object of its own: no argtypes (a call ~40 ns cheaper)
    step.restype = ctypes.c_int
    return RscKernel(step, RscState)
