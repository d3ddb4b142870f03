"""The paper's figures drawn from this bench's own data (matplotlib, Agg, PNG files).

Pure plotting: every function takes plain data (sweep summaries from
:mod:`bench.sweeps.rollover`, :class:`bench.sim.trace.Trace` objects, arrays) and a path,
and writes one PNG. :mod:`bench.reporting.report` gathers the data and calls these.
Figure numbers are the paper's (Yim & Park 2011).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from bench.sim.trace import CORNERS, Trace
from models.validate import finite_in_range

LABELS = {
    "none": "No control",
    "h2": "Nominal H2",
    "proposed": "Proposed",
    "scsw-exact": "SCSW exact",
    "rsc": "ESC + RSC",
    "mpc": "LTR-MPC",
}
"""Legend names, as the paper's figures (extra controllers keep their own name)."""
STYLES = {
    "none": {"color": "0.35", "ls": ":"},
    "h2": {"color": "tab:blue", "ls": "--"},
    "proposed": {"color": "tab:red", "ls": "-"},
    "scsw-exact": {"color": "tab:green", "ls": "-."},
    "rsc": {"color": "tab:orange", "ls": (0, (5, 1, 1, 1))},
    "mpc": {"color": "tab:purple", "ls": (0, (3, 1))},
}
PAPER_SPEEDS_KMH = {"none": 57.0, "h2": 57.0 * 1.53, "proposed": 57.0 * 2.19}
"""Paper Fig. 10 / §4 text: 57 km/h uncontrolled, +53 % nominal H2, +119 % proposed."""
G = 9.81


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def label(ctrl: str) -> str:
    """Legend name; a user's ``path/file.py:NAME`` shows as ``NAME (file.py)``."""
    if ctrl not in LABELS and ":" in ctrl:
        where, _, name = ctrl.rpartition(":")
        return f"{name} ({Path(where).name})"
    return LABELS.get(ctrl, ctrl)


def style(ctrl: str) -> dict:
    return STYLES.get(ctrl, {})


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def fig_speeds(summary: Mapping[str, dict], path: Path) -> Path:
    """Fig. 10: rollover speed per controller (bar, bracket as error bar) beside the paper's."""
    plt = _plt()
    ctrls = list(summary)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(ctrls) + 1.0), 4))
    x = np.arange(len(ctrls))
    for i, c in enumerate(ctrls):
        d = summary[c]
        v = d.get("rollover_speed_kmh")
        col = style(c).get("color", "tab:gray")
        if v is None:
            hi = max(p[0] for p in d.get("points", [[0]])) if d.get("points") else 0
            ax.bar(i + 0.2, hi, 0.4, color="none", edgecolor=col, hatch="//")
            ax.annotate(f"> {hi:g}", (i + 0.2, hi), ha="center", va="bottom")
        else:
            ax.bar(i + 0.2, v, 0.4, color=col, label="this bench" if i == 0 else None)
            ax.annotate(f"{v:g}", (i + 0.2, v), ha="center", va="bottom")
            if d.get("status") != "found":
                ax.annotate(  # e.g. non-monotonic, written up the bar from its foot
                    d.get("status", "").replace("_", "-"), (i + 0.2, 0.03 * v), ha="center",
                    va="bottom", rotation=90, color="w", fontsize=7,
                )  # fmt: skip
        if c in PAPER_SPEEDS_KMH:
            pv = PAPER_SPEEDS_KMH[c]
            ax.bar(i - 0.2, pv, 0.4, color="none", edgecolor=col, label="paper" if i == 0 else None)
            ax.annotate(f"{pv:.0f}", (i - 0.2, pv), ha="center", va="bottom", color=col)
    ax.set_xticks(x, [label(c) for c in ctrls])
    ax.set_ylabel("rollover speed (km/h)")
    ax.set_title("Fig. 10  Rollover speeds (left: paper, right: this bench)")
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 1.22)  # the legend and the bars' values above the tallest bar
    ax.legend(loc="upper left", ncol=2, fontsize=8)
    return _save(fig, path)


def fig_thresholds(summary: Mapping[str, dict], path: Path, cg_range: tuple[float, float]) -> Path:
    """Fig. 9: lowest rolling CG height (mm) against entry speed, per controller.

    A speed at which the controller never rolled over in the searched range is
    drawn as an open triangle at the top of the range.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    # controllers that never rolled somewhere: their triangles side by side, not on top
    nevers = [c for c, d in summary.items()
              if any(p["threshold_cg_height_m"] is None for p in d["points"])]  # fmt: skip
    for c, d in summary.items():
        pts = d["points"]
        v = np.array([p["speed_kmh"] for p in pts], float)
        h = np.array([np.nan if p["threshold_cg_height_m"] is None else p["threshold_cg_height_m"]
                      for p in pts])  # fmt: skip
        st = style(c)
        ax.plot(v, h * 1000, marker="o", label=label(c), **st)
        never = np.isnan(h)
        if never.any():
            dx = 0.6 * (nevers.index(c) - (len(nevers) - 1) / 2)  # km/h
            ax.plot(v[never] + dx, np.full(never.sum(), cg_range[1] * 1000), "^", mfc="none",
                    color=st.get("color"))  # fmt: skip
    ax.set_ylim(cg_range[0] * 1000 - 20, cg_range[1] * 1000 + 20)
    ax.set_xlabel("vehicle speed (km/h)")
    ax.set_ylabel("CG height (mm)")
    ax.set_title("Fig. 9  Rollover thresholds (open triangle: no rollover in range)")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def _yaw_error(tr: Trace) -> np.ndarray:
    r_d = tr["yaw_rate_ref"]
    if np.all(np.isnan(r_d)):
        return np.full(len(tr), np.nan)
    return r_d - tr["yaw_rate"]


def _until_rollover(tr: Trace) -> tuple[int, float | None]:
    """Samples to plot (up to and including the rollover sample) and the rollover time.

    After the onset of rollover the numbers belong to a tumbling body (roll
    wrapping through 180 deg, impacts of 20 g): the paper's figures, and these,
    stop the curve there and mark it with a cross.
    """
    t_roll = tr.meta.get("rollover_time_s")
    if t_roll is None:
        return len(tr), None
    return min(int(np.searchsorted(tr.t, t_roll)) + 1, len(tr)), float(t_roll)


def fig_responses(traces: Mapping[str, Trace], path: Path) -> Path:
    """Fig. 11: a_y (g), roll (deg), yaw-rate error (deg/s), a_x (g), v_x (m/s) against time."""
    plt = _plt()
    panels = [
        ("(a) lateral acceleration (g)", lambda tr: tr["ay"] / G),
        ("(b) roll angle (deg)", lambda tr: np.degrees(tr["roll"])),
        ("(c) yaw rate error (deg/s)", lambda tr: np.degrees(_yaw_error(tr))),
        ("(d) longitudinal acceleration (g)", lambda tr: tr["ax"] / G),
        ("(e) longitudinal velocity (m/s)", lambda tr: tr["vx"]),
    ]
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 11), sharex=True)
    for ax, (title, f) in zip(axes, panels, strict=True):
        for c, tr in traces.items():
            n, t_roll = _until_rollover(tr)
            name = label(c) if t_roll is None else f"{label(c)} (rolls over at {t_roll:.2f} s)"
            y = f(tr)
            ax.plot(tr.t[:n], y[:n], label=name, **style(c))
            if t_roll is not None:
                ax.plot(tr.t[n - 1], y[n - 1], "x", ms=8, color=style(c).get("color", "k"))
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 11  Responses, fixed fishhook 221 deg at 80 km/h")
    return _save(fig, path)


def fig_moments(traces: Mapping[str, Trace], path: Path) -> Path:
    """Fig. 12: upper-level yaw moment and roll moment inputs (N m)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax, (col, title) in zip(
        axes, [("yaw_moment_cmd", "(a) yaw moment input (N m)"),
               ("roll_moment_cmd", "(b) roll moment input (N m)")], strict=True
    ):  # fmt: skip
        for c, tr in traces.items():
            if c != "none":
                ax.plot(tr.t, tr[col], label=label(c), **style(c))
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
    if any(c != "none" for c in traces):
        axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 12  Control inputs")
    return _save(fig, path)


def fig_actuators(traces: Mapping[str, Trace], path: Path) -> Path:
    """Fig. 13: applied brake pressure per wheel (MPa) per controller; active-suspension force (N)."""
    plt = _plt()
    ctrls = [c for c in traces if c != "none"]
    fig, axes = plt.subplots(len(ctrls) + 1, 1, figsize=(7, 2.6 * (len(ctrls) + 1)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, c in zip(axes, ctrls, strict=False):
        tr = traces[c]
        for corner, p in zip(CORNERS, tr.corners("brake_pressure").T, strict=True):
            ax.plot(tr.t, p * 1e-6, label=corner.upper())
        ax.set_ylabel(f"brake pressure, {label(c)} (MPa)", fontsize=8)
        ax.legend(fontsize=7, ncol=4)
        ax.grid(alpha=0.3)
    ax = axes[-1]
    for c in ctrls:
        tr = traces[c]
        f = tr.corners("suspension_force")
        ax.plot(tr.t, f[:, 0], label=f"{label(c)} FL (= RL)", **style(c))
        ax.plot(
            tr.t, f[:, 1], label=f"{label(c)} FR (= RR)", color=style(c).get("color"), alpha=0.5
        )
    ax.set_ylabel("active suspension force (N)", fontsize=8)
    if ctrls:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 13  Actuator inputs")
    return _save(fig, path)


def fig_paths(traces: Mapping[str, Trace], path: Path) -> Path:
    """Fig. 14: CG paths in the ground plane (m); a cross marks a rollover."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for c, tr in traces.items():
        ax.plot(tr["x"], tr["y"], label=label(c), **style(c))
        t_roll = tr.meta.get("rollover_time_s")
        if t_roll is not None:
            i = min(int(np.searchsorted(tr.t, t_roll)), len(tr) - 1)
            ax.plot(tr["x"][i], tr["y"][i], "x", ms=10, color=style(c).get("color"))
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Fig. 14  Vehicle trajectories")
    return _save(fig, path)


SENSITIVITY_SIGNALS = [
    ("roll", "roll angle (rad/m)", lambda tr: tr["roll"]),
    ("ay", "lateral acceleration (m/s² per m)", lambda tr: tr["ay"]),
    ("yaw_rate_error", "yaw rate error (rad/s per m)", _yaw_error),
]


def cg_sensitivity(lo: Trace, hi: Trace, dh_m: float) -> dict[str, np.ndarray]:
    """Central difference ``(x(h + dh) - x(h - dh)) / (2 dh)`` of the Fig. 15 signals.

    Parameters
    ----------
    lo, hi : Trace
        Runs at CG height h - dh and h + dh (same scenario, same sample times).
    dh_m : float
        Half the CG-height step, m.

    Returns
    -------
    dict
        ``t`` (s) and one array per name of :data:`SENSITIVITY_SIGNALS` (unit per m of CG height),
        over the common length of the two runs.
    """
    finite_in_range("dh_m (m)", dh_m, 0.0, lo_open=True, error=ValueError)
    n = min(len(lo), len(hi))
    if not np.allclose(lo.t[:n], hi.t[:n]):
        raise ValueError("the two runs are not sampled at the same times")
    out = {"t": lo.t[:n]}
    for name, _, f in SENSITIVITY_SIGNALS:
        out[name] = (f(hi)[:n] - f(lo)[:n]) / (2 * dh_m)
    return out


def fig_sensitivity(
    sens: Mapping[str, dict[str, np.ndarray]], path: Path, dh_m: float, about_m: float | None = None
) -> Path:
    """Fig. 15: trajectory sensitivity to CG height of the nonlinear runs, per controller."""
    plt = _plt()
    fig, axes = plt.subplots(len(SENSITIVITY_SIGNALS), 1, figsize=(7, 7), sharex=True)
    for ax, (name, title, _) in zip(axes, SENSITIVITY_SIGNALS, strict=True):
        for c, s in sens.items():
            ax.plot(s["t"], s[name], label=label(c), **style(c))
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    at = "" if about_m is None else f" about {about_m * 1000:g} mm"
    fig.suptitle(f"Fig. 15  Sensitivity to CG height (central difference ±{dh_m * 1000:g} mm{at})")
    return _save(fig, path)


def fig_linear(sens: Mapping[str, object], steer: Mapping[str, object], path6: Path, path7: Path):
    """Fig. 6 (input sensitivity per input, dB) and Fig. 7 (Bode |a_y/delta_f|, |e_r/delta_f|, dB).

    Parameters
    ----------
    sens : mapping
        Controller -> :class:`controllers.analysis.SensitivityResponse`.
    steer : mapping
        Controller (``"none"``: open loop) -> :class:`controllers.analysis.SteerResponse`.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), sharey=True)
    for j, (ax, what) in enumerate(zip(axes, ("(a) yaw moment input M_yaw", "(b) roll moment input M_roll"),
                                        strict=True)):  # fmt: skip
        for c, s in sens.items():
            ax.semilogx(s.freq_hz, s.per_input_db[j], label=label(c), **style(c))
        ax.set_title(what, fontsize=9)
        ax.set_xlabel("frequency (Hz)")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("|S_jj| (dB)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 6  Sensitivity function at the plant input, per input")
    _save(fig, path6)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, attr, what in ((axes[0], "ay_db", "(a) delta_f -> a_y, dB (m/s² per rad)"),
                           (axes[1], "er_db", "(b) delta_f -> e_r, dB (rad/s per rad)")):  # fmt: skip
        for c, s in steer.items():
            ax.semilogx(s.freq_hz, getattr(s, attr), label=label(c), **style(c))
        ax.axvline(0.5, color="0.7", lw=0.8)
        ax.set_title(what, fontsize=9)
        ax.set_xlabel("frequency (Hz)")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 7  Bode magnitudes from the steering input (grey: 0.5 Hz, the fishhook)")
    _save(fig, path7)
    return path6, path7


def plot_analysis(designs, vehicle, weights, path) -> None:
    """Input sensitivity per input (Fig. 6) and steer Bode magnitudes (Fig. 7) to a PNG."""
    import matplotlib

    from models.linear import INPUTS

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from controllers.analysis import input_sensitivity, steer_response
    from models.linear import design_model

    model = design_model(vehicle, designs[0].speed_kmh / 3.6, weights=weights)
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    open_loop = steer_response(model, None)
    ax[1].semilogx(open_loop.freq_hz, open_loop.ay_db, "k--", label="no control")
    ax[2].semilogx(open_loop.freq_hz, open_loop.er_db, "k--", label="no control")
    for i, d in enumerate(designs):
        c = f"C{i}"
        s = input_sensitivity(model, d.K)
        for j, style in enumerate(("-", ":")):
            ax[0].semilogx(
                s.freq_hz, s.per_input_db[j], style, color=c, label=f"{d.controller} {INPUTS[j]}"
            )
        r = steer_response(model, d.K)
        ax[1].semilogx(r.freq_hz, r.ay_db, color=c, label=d.controller)
        ax[2].semilogx(r.freq_hz, r.er_db, color=c, label=d.controller)
    titles = (
        "input sensitivity |S_jj| (Fig. 6)",
        "delta_f -> a_y (Fig. 7a)",
        "delta_f -> e_r (Fig. 7b)",
    )
    for a, title in zip(ax, titles, strict=True):
        a.set_title(title)
        a.set_xlabel("frequency, Hz")
        a.set_ylabel("magnitude, dB")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"vehicle '{vehicle.name}', {designs[0].speed_kmh:g} km/h")
    fig.savefig(path, dpi=110)
    plt.close(fig)


COMPARISON = (
    ("rolled over", "rolled_over", 1.0),
    ("peak a_y (m/s²)", "peak_ay_mps2", 1.0),
    ("peak roll (deg)", "peak_roll_deg", 1.0),
    ("peak |LTR|", "peak_ltr", 1.0),
    ("RMS yaw-rate error (deg/s)", "rms_yaw_rate_error_dps", 1.0),
    ("speed lost (km/h)", "speed_loss_kmh", 1.0),
    ("∫ Σ brake pressure dt (MPa s)", "brake_pressure_integral_mpas", 1.0),
)
"""The Fig. 11 quantities of the comparison figure and table: (title, metric key, scale)."""


def fig_comparison(metrics: Mapping[str, Mapping], path: Path, title: str) -> Path:
    """Bars of the Fig. 11 quantities per controller (one panel each; rollover marked)."""
    plt = _plt()
    ctrls = list(metrics)
    panels = COMPARISON[1:]
    fig, axes = plt.subplots(2, 3, figsize=(11, 6))
    for ax, (what, key, scale) in zip(axes.flat, panels, strict=True):
        for i, c in enumerate(ctrls):
            v = metrics[c].get(key)
            v = float("nan") if v is None else float(v) * scale
            col = style(c).get("color", "tab:gray")
            rolled = bool(metrics[c].get("rolled_over"))
            ax.bar(i, 0.0 if not np.isfinite(v) else v, 0.7, color=col,
                   hatch="xx" if rolled else None, edgecolor="k" if rolled else col)  # fmt: skip
            ax.annotate("—" if not np.isfinite(v) else f"{v:.3g}", (i, 0 if not np.isfinite(v)
                        else v), ha="center", va="bottom", fontsize=7)  # fmt: skip
        ax.set_xticks(range(len(ctrls)), [label(c) for c in ctrls], rotation=30, ha="right",
                      fontsize=7)  # fmt: skip
        ax.set_title(what, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.08 * (hi - lo))  # room for the tallest bar's value
    fig.suptitle(f"{title} (hatched: rolled over; values up to the rollover)", fontsize=10)
    return _save(fig, path)


def fig_tyres(curves: Mapping[str, dict], path: Path) -> Path:
    """Tyre sets side by side: Fy/Fz against slip angle, Fx/Fz against slip ratio (braking).

    ``curves`` maps a tyre-set name to :func:`bench.sim.identify.tyre_curves` output
    (front and rear tyre at their static loads).
    """
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for (name, c), ls in zip(curves.items(), ("-", "--", ":", "-."), strict=False):
        for axle in ("front", "rear"):
            ax1.plot(c["alpha_deg"], c[f"fy_{axle}"], ls, label=f"{name}, {axle}")
            ax2.plot(c["kappa"], c[f"fx_{axle}"], ls, label=f"{name}, {axle}")
    ax1.set(xlabel="slip angle, deg", ylabel="lateral force / static load",
            title=f"pure cornering, mu {next(iter(curves.values()))['mu']:g}")  # fmt: skip
    ax2.set(xlabel="slip ratio (braking, magnitude)", ylabel="braking force / static load",
            title="pure braking")  # fmt: skip
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)
