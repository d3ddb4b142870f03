"""The rsc controller's compiled path: its whole control step as one C call.

:class:`CompiledRscLoop` is a :class:`controllers.runtime.ClosedLoop` for the
``rsc`` controller (:class:`controllers.rsc.RollStabilityControl`) whose call runs
what the Python callback does for it (the reference yaw rate of
:class:`controllers.runtime.ReferenceYaw`, the risk index, its stages, hysteresis
and release, the ESC's single-wheel yaw braking, the yaw moment of the demands and
:meth:`controllers.abs.ABS.modulate`) through ``rsc_step`` of
``bench/plant/native.c``, which the bench hands down
(``bench.plant.native.rsc_kernel``; controllers do not import the bench). It is a
port with the same operations in the same order, so a run's trace is bit-identical
either way (``tests/rsc_native_test.py``); the Python path stays the reference and
the fallback. A step is one ``struct.pack_into`` of the inputs, one C call and one
``unpack_from`` of the outputs; the sensing (an observer) runs before it and is told
the commands after it, as in the Python callback.

The controller's and the ABS's state live in the C state while this path runs:
reading them (``RollStabilityControl.index``, ``stage``, ``outer``, ``activations``,
``metrics()``; ``ABS.phase``, ``pressure_estimate``, ``active``) first copies it
back (:meth:`CompiledRscLoop.pull`); their ``reset()`` resets it there too
(:meth:`CompiledRscLoop.push`); the reference's ``value`` is written back every
step. A speed past the reference model's critical speed (or a NaN speed) makes the
C step refuse before it changes anything: that step runs in Python (which raises as
it does, or gives its value) and the state goes back to C.
"""

from __future__ import annotations

import ctypes
import struct

import numpy as np

from controllers.interface import Commands, commands
from controllers.runtime import ClosedLoop

__all__ = ["NATIVE_OFF", "CompiledRscLoop", "compiled_loop"]

NATIVE_OFF = False
"""True: :func:`compiled_loop` keeps the Python callback even when the kernel is given (the
reference the compiled path is tested against)."""


def compiled_loop(loop: ClosedLoop, kernel) -> ClosedLoop:
    """``loop`` run compiled (a :class:`CompiledRscLoop` on its parts) when ``kernel``
    (``bench.plant.native.rsc_kernel()``) is given and covers it (:meth:`CompiledRscLoop.fits`),
    else ``loop`` itself."""
    if kernel is None or NATIVE_OFF or not CompiledRscLoop.fits(loop):
        return loop
    return CompiledRscLoop(loop.controller, loop.distributor, loop.abs, loop.observer, kernel)


class CompiledRscLoop(ClosedLoop):
    """The control callback of an rsc run, its step in C (module docstring).

    Parameters
    ----------
    controller : controllers.rsc.RollStabilityControl
        The controller (its constants and state; not shared with another loop).
    distributor, abs_, observer
        As :class:`controllers.runtime.ClosedLoop` (``abs_`` an ABS of 4 wheels or None).
    kernel : bench.plant.native.RscKernel
        ``step`` and the ``state`` type.
    """

    def __init__(self, controller, distributor, abs_, observer, kernel) -> None:
        super().__init__(controller, distributor, abs_, observer)
        st = self.state = kernel.state()
        c, ref = controller, controller.reference
        st.has_limit = ref.limit is not None
        st.limit = 0.0 if ref.limit is None else ref.limit
        st.ry_a, st.ry_c0, st.ry_c1 = ref._a, ref._c0, ref._c1
        st.kr_num, st.kr_den0, st.kr_m, st.kr_us = ref._kr_num, ref._kr_den0, ref._kr_m, ref._kr_us
        st.c_ay, st.c_phi, st.t_p = c._c_ay, c._c_phi, c._t_p
        st.on, st.full, st.off = c._on, c._full, c._off
        st.e_db, st.k_esc, st.kp, st.drop, st.p_max = c._e_db, c._k_esc, c._kp, c._drop, c.p_max
        st.kb = self._kb
        st.has_abs = abs_ is not None
        if abs_ is not None:
            (st.abs_a, st.step_up, st.lo, st.hi, st.rel, st.tp, st.inv_dt, st.v_min) = abs_._consts
        # the step's inputs and outputs: a view of "in" and "out" (adjacent in the C struct)
        io = type(st).__dict__["in"].offset  # ("in" is a keyword: no attribute syntax)
        if type(st).out.offset != io + 80:
            raise ValueError("RscState: the outputs must follow the ten inputs")
        buf = memoryview(st).cast("B")[io : io + 16 * 8]
        pressure = np.frombuffer(st.out, dtype=np.float64)[:4]  # live: copied every step
        # what a step uses, in one tuple (one attribute lookup)
        self._hot = (
            struct.Struct("10d").pack_into,
            buf,
            kernel.step,
            ctypes.byref(st),  # (the kernel's step has no argtypes: this is its pointer)
            struct.Struct("2d").unpack_from,  # M_yaw, r_d
            pressure,
            self._no_force,
            controller.reference,
        )
        self.push(controller)
        if abs_ is not None:
            self.push(abs_)
        controller._native = self
        if abs_ is not None:
            abs_._native = self

    @staticmethod
    def fits(loop: ClosedLoop) -> bool:
        """Whether the C step covers ``loop``: the built-in rsc itself (not a subclass, which
        may change the step), with no ABS or the ABS of four wheels."""
        from controllers.abs import ABS
        from controllers.rsc import RollStabilityControl

        a = loop.abs
        return type(loop.controller) is RollStabilityControl and (
            a is None or (type(a) is ABS and a.n == 4)
        )

    def push(self, part) -> None:
        """Copy ``part``'s state (the controller with its reference, or the ABS) into C."""
        st = self.state
        if part is self.controller:
            c, ref = part, part.reference
            st.stage, st.outer, st.index = c._stage, c._outer, c._index
            st.activations, st.active_steps = c._activations, c._active_steps
            st.pf, st.pr = c._p_rsc
            st.value, st.v_prev = ref.value, ref._v_prev
            return
        a = part
        if a._pending:
            a._catch_up()
        st.idle = a._idle
        st.phase[:], st.active[:], st.dumped[:] = a._phase, a._active, a._dumped
        st.p_est[:], st.last_cmd[:], st.b_prev[:] = a._p_est, a._last_cmd, a._b_prev

    def pull(self) -> None:
        """Copy the state kept in C back into the controller, its reference and the ABS."""
        st, c, a = self.state, self.controller, self.abs
        c._stage, c._outer, c._index = st.stage, st.outer, st.index
        c._activations, c._active_steps = st.activations, st.active_steps
        c._p_rsc = (st.pf, st.pr)
        c.reference.value, c.reference._v_prev = st.value, st.v_prev
        if a is not None:
            a._idle, a._pending = bool(st.idle), 0
            a._phase, a._p_est, a._last_cmd = list(st.phase), list(st.p_est), list(st.last_cmd)
            a._active, a._dumped = [bool(x) for x in st.active], [bool(x) for x in st.dumped]
            a._b_prev = list(st.b_prev)

    def __call__(self, meas) -> Commands:
        obs = self.observer
        if obs is not None:
            meas = obs(meas)
        pack, buf, step, ptr, unpack, pressure, force, ref = self._hot
        sr = meas.slip_ratio
        s0, s1, s2, s3 = sr.tolist() if type(sr) is np.ndarray else np.asarray(sr, float).tolist()
        pack(
            buf, 0, meas.vx, meas.steer, meas.yaw_rate, meas.roll, meas.roll_rate, meas.ay,
            s0, s1, s2, s3,
        )  # fmt: skip
        if step(ptr):
            return self._python_step(meas)
        m_yaw, rd = unpack(buf, 112)  # (out[4], out[5]: after the 10 inputs, the 4 pressures)
        ref.value = rd
        pressure = pressure.copy()
        if obs is not None:
            obs.commanded(pressure, force)
        return commands(pressure, force, m_yaw, 0.0, rd)

    def _python_step(self, meas) -> Commands:
        """The step the C refused (K_r's denominator not > 0): the Python callback's rsc
        path (:meth:`ClosedLoop.brake_step`) on the state copied back, which then goes back
        to C."""
        self.pull()
        out = self.brake_step(meas)  # reference_yaw_gain raises past the critical speed
        self.push(self.controller)
        if self.abs is not None:
            self.push(self.abs)
        return out
