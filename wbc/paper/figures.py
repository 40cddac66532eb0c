r"""Reproduce the paper's Figures 4, 5, 7 and 8 on its simplified model.

``wbc paper --out DIR`` calls :func:`reproduce_paper`. Parameters are the
paper's (with ERRATA 1): :math:`\omega_n^2 = 10` (:math:`c_z = 0.9806`
m, g = 9.806 m/s^2), T0 = 1 s, A = B = 0.3 m, n = 12, alpha = 1,
zeta = 0.707, gamma = 10 (and 5, 20 for comparison). Figures 7-8 start the
robot at rest with its CoM at 0.9 m on each axis (the paper's
"p(0) = 0.9 m", ERRATA 9), the desired-CoM generator at the same state,
with an ideal tracking (c = c_d).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TypedDict

import numpy as np

from ..control.zmp_controller import gamma_min, max_servo_lag
from ..planning.com_reference import FourierComReference
from ..planning.lipm import omega2 as lipm_omega2
from .model import ControllerParams, settling_time, simulate_paper_loop


class PaperParams(TypedDict):
    """Value types of :data:`PAPER` (a plain dict at run time)."""

    com_height: float
    g: float
    T0: float
    A: float
    B: float
    n: int
    alpha: float
    zeta: float
    gamma: float
    gammas: tuple[float, ...]
    c0: float
    t_end: float
    dt: float


#: The paper's parameters (ERRATA 1: c_z = 0.9806 m).
PAPER: PaperParams = {
    "com_height": 0.9806,
    "g": 9.806,
    "T0": 1.0,
    "A": 0.3,
    "B": 0.3,
    "n": 12,
    "alpha": 1.0,
    "zeta": 0.707,
    "gamma": 10.0,
    "gammas": (5.0, 10.0, 20.0),
    "c0": 0.9,
    "t_end": 10.0,
    "dt": 1e-3,
}


def paper_reference(n: int = PAPER["n"]) -> FourierComReference:
    """The paper's Fourier CoM reference (12)-(13) with ``n`` harmonics."""
    w2 = lipm_omega2(PAPER["com_height"], PAPER["g"])
    return FourierComReference(PAPER["A"], PAPER["B"], PAPER["T0"], w2, n,
                               PAPER["dt"])


def _plot_reference(path: Path, t, p_ref, c_ref, p_fourier, axis: int,
                    n: int) -> None:
    from matplotlib.figure import Figure

    name = "xy"[axis]
    fig = Figure(figsize=(7, 3.6))
    ax = fig.subplots()
    ax.plot(t, p_ref[:, axis], "k--", lw=1, label=f"$p_{name}^{{ref}}$")
    ax.plot(t, p_fourier[:, axis], "C1", lw=1,
            label=f"ZMP of $c_{name}^{{ref}}$ (n = {n})")
    ax.plot(t, c_ref[:, axis], "C0", lw=2, label=f"$c_{name}^{{ref}}$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{name} [m]")
    ax.set_title(f"Reference COG $c_{name}^{{ref}}$ and its ZMP, n = {n}")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _plot_loop(path: Path, t, ref_c, ref_p, logs: dict, axis: int) -> None:
    from matplotlib.figure import Figure

    name = "xy"[axis]
    fig = Figure(figsize=(7, 5.6))
    a0, a1 = fig.subplots(2, 1, sharex=True)
    a0.plot(t, ref_c[:, axis], "k--", lw=1, label=f"$c_{name}^{{ref}}$")
    a1.plot(t, ref_p[:, axis], "k--", lw=1, label=f"$p_{name}^{{ref}}$")
    lo = min(ref_p[:, axis].min(), ref_c[:, axis].min()) - 0.3
    hi = max(ref_p[:, axis].max(), ref_c[:, axis].max(), PAPER["c0"]) + 0.3
    for i, (g, log) in enumerate(sorted(logs.items())):
        a0.plot(t, log.c[:, axis], f"C{i}", lw=1.2,
                label=f"$c_{name}$, $\\gamma$ = {g:g}")
        peak = log.p[0, axis]
        a1.plot(t, log.p[:, axis], f"C{i}", lw=1.0,
                label=f"$p_{name}$, $\\gamma$ = {g:g} "
                f"($p(0^+)$ = {peak:.1f} m)")
    a1.set_ylim(lo, hi)
    a0.set_ylabel(f"COG {name} [m]")
    a1.set_ylabel(f"ZMP {name} [m]")
    a1.set_xlabel("time [s]")
    a0.set_title(f"Ideal closed loop from rest at {name} = "
                 f"{PAPER['c0']} m: real COG and ZMP")
    for a in (a0, a1):
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def reproduce_paper(out_dir: str | Path) -> dict:
    """Write fig4.png, fig5.png, fig7.png, fig8.png and paper.npz.

    paper.npz holds, on t = 0..10 s at 1 ms, ``t`` (N,), ``p_ref``,
    ``c_ref``, ``dc_ref``, ``ddc_ref`` (n = 12) and for each gamma in
    5, 10, 20 ``c_gamma{g}``, ``dc_gamma{g}``, ``p_gamma{g}`` (real COG,
    velocity and ZMP of the ideal closed loop), all (N, 2).

    Args:
        out_dir: Output folder (created if needed).

    Returns:
        Paths of the files written and measured figures: gamma_min of
        (19), settling time of |e_c| below 1 mm per gamma, RMS and
        supremum of delta per n, the servo-lag stability limit.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ref = paper_reference()
    w2 = ref.omega2
    dt, t_end = PAPER["dt"], PAPER["t_end"]
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    c_ref, dc_ref, ddc_ref = ref.evaluate(t)
    p_ref = ref.zmp(t)
    p_fourier = c_ref - ddc_ref / w2
    files = {}
    files["fig4"] = out / "fig4.png"
    files["fig5"] = out / "fig5.png"
    _plot_reference(files["fig4"], t, p_ref, c_ref, p_fourier, 0, ref.n)
    _plot_reference(files["fig5"], t, p_ref, c_ref, p_fourier, 1, ref.n)

    logs = {}
    arrays = {"t": t, "p_ref": p_ref, "c_ref": c_ref, "dc_ref": dc_ref,
              "ddc_ref": ddc_ref}
    settle = {}
    for g in PAPER["gammas"]:
        log = simulate_paper_loop(
            ref, ControllerParams(g, PAPER["zeta"], PAPER["alpha"]),
            "ideal", c0=(PAPER["c0"], PAPER["c0"]), dc0=(0.0, 0.0),
            t_end=t_end, dt=dt)
        logs[g] = log
        key = f"{g:g}"
        arrays[f"c_gamma{key}"] = log.c
        arrays[f"dc_gamma{key}"] = log.dc
        arrays[f"p_gamma{key}"] = log.p
        settle[g] = settling_time(log.t, log.e_c, 1e-3)
    files["fig7"] = out / "fig7.png"
    files["fig8"] = out / "fig8.png"
    _plot_loop(files["fig7"], t, c_ref, p_ref, logs, 0)
    _plot_loop(files["fig8"], t, c_ref, p_ref, logs, 1)
    files["npz"] = out / "paper.npz"
    # numpy's stub has allow_pickle: bool next to **kwds: ArrayLike, so
    # mypy checks a **dict of arrays against allow_pickle too
    np.savez_compressed(files["npz"], **arrays)  # type: ignore[arg-type]

    period = (t >= 1.0) & (t < 3.0)  # one period of both axes
    delta_stats = {}
    for n in (2, 4, 6, 12, 24, 48):
        d = paper_reference(n).residual(t[period])
        delta_stats[n] = {"rms": np.sqrt((d ** 2).mean(axis=0)).tolist(),
                          "sup": np.abs(d).max(axis=0).tolist()}
    return {
        "files": {k: str(v) for k, v in files.items()},
        "omega2": w2,
        "gamma_min": gamma_min(w2, PAPER["zeta"], PAPER["alpha"]),
        "sqrt20": math.sqrt(20.0),
        "settling_time_1mm": settle,
        "max_abs_e_c_after_settling": {
            g: float(np.abs(logs[g].e_c[t >= settle[g]]).max())
            for g in logs},
        "initial_commanded_zmp": {g: logs[g].u[0].tolist() for g in logs},
        "delta": delta_stats,
        "max_servo_lag": max_servo_lag(w2, PAPER["gamma"], PAPER["zeta"]),
    }
