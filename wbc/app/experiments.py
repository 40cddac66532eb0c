"""The paper's claim on the whole body: certified Talos experiments.

:func:`run_experiments` (``wbc certify --experiments``) walks Talos with
(1) initial CoM errors, (2) several gains of (18)-(19), (3) slowed CoM
servo gains of the QP and (4) a true first-order lag of the CoM servo
(``[controller.servo_lag]``), standing and walking, certifies every run
(:mod:`wbc.paper.certificate`) and rewrites the section "On the whole
body" of ``docs/paper.md`` with tables and figures (``docs/img/``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..control.settings import ControllerConfig
from ..control.zmp_controller import gamma_min, max_servo_lag
from ..exceptions import WbcError
from ..model.robot import load_robot
from ..paper.certificate import Certificate, certify_run, write_certificate
from ..planning.gaits import Timing, straight_plan
from ..simulation.loop import TRUE_STATE
from .config import WalkConfig
from .outputs import claim_doc, claim_output
from .walk import run_walk

SECTION = "## On the whole body"
#: What the experiments' controller measures: the plant's true state (the
#: certificate bounds the controller's error; on the estimate the sensor
#: noise in the commanded ZMP loosens it, docs/estimation.md).
EXPERIMENT_STATE = TRUE_STATE
#: The figures the section shows, written to ``img/`` beside the doc.
FIGURES = ("wholebody_certificate.png", "wholebody_initial_errors.png")
OFFSETS = (0.01, 0.02, 0.05)  # initial CoM errors, in [m]
GAMMAS = ((5.0, 0.707), (10.0, 0.707), (20.0, 0.707), (3.0, 0.707))
SERVO_KP = (100.0, 10.0, 1.0, 0.1, 0.0)  # QP CoM task kp, in [1/s^2]
STAND = 3.0  # standing time before the steps, in [s]
#: First-order CoM servo lags (``[controller.servo_lag] time_constant``),
#: in [s]: standing, walking
LAGS_STANDING = (0.08, 0.10, 0.12, 0.13, 0.14, 0.16)
LAGS_WALKING = (0.02, 0.05, 0.08, 0.10, 0.12)
LAG_OFFSET = (0.01, 0.01)  # initial CoM error of the standing runs, in [m]
#: The lag runs measure the law (16)-(18) and its clamp alone: the push
#: recovery's extensions that act on clamped ticks (the generator bound,
#: the angular-momentum offset) or on the QP's weights (the orientation
#: recovery) off.
LAW_ONLY = {"generator_bound": False,
            "angular_momentum": {"enabled": False},
            "orientation_recovery": {"weight": 0.0}}
STEPS = 4


def _certified(out: Path, config: Callable[[], WalkConfig],
               reuse: bool) -> tuple[dict, Certificate | None, str]:
    """Run ``config()`` into ``out`` and certify it.

    Returns the run's summary, certificate and status (with the stop
    reason). With ``reuse``, a run already recorded in ``out`` is
    certified again instead of walked.
    """
    from ..simulation.run_file import load_run

    # inside the experiments' own folder (claimed by run_experiments):
    # its earlier runs are replaced
    if not (reuse and (out / "run.json").is_file()):
        try:
            run_walk(config(), out_dir=out, force=True, plots=False,
                     replay=False)
        except WbcError:
            pass  # the run folder says how it stopped
    if not (out / "run.npz").is_file():
        return {}, None, "error (no run written)"
    run = load_run(out)
    status = run.status
    if run.meta.get("stop_reason"):
        status += f" ({run.meta['stop_reason'][:40]})"
    # the tables analyse (25) tick by tick on the runs that fell too
    cert = certify_run(out, allow_fall=True)
    with claim_output(out, "certificate", force=True).open() as folder:
        write_certificate(cert, folder)
    summary = run.meta.get("summary") or {}
    # strict JSON wrote a missing figure as null: NaN here
    return ({k: math.nan if v is None else v for k, v in summary.items()},
            cert, status)


def _walk(out: Path, controller: dict[str, Any], stand: float = 1.0,
          reuse: bool = False) -> tuple[dict, Certificate | None, str]:
    """One walk (a) of STEPS steps after ``stand`` seconds, certified."""
    def config() -> WalkConfig:
        plan = straight_plan(load_robot("talos_reduced"), n_steps=STEPS,
                             step_length=0.25,
                             timing=Timing(initial_double_support=stand))
        return WalkConfig(settle_time=0.5, controller=controller,
                          plan=plan, state=EXPERIMENT_STATE)

    return _certified(out, config, reuse)


def _stand(out: Path, controller: dict[str, Any], duration: float = 8.0,
           reuse: bool = False) -> tuple[dict, Certificate | None, str]:
    """Talos standing ``duration`` seconds in double support, certified."""
    from ..planning.footstep_plan import FootstepPlan
    from ..planning.gaits import initial_footholds

    def config() -> WalkConfig:
        robot = load_robot("talos_reduced")
        feet, d = initial_footholds(robot), robot.description
        plan = FootstepPlan(
            feet["left"], feet["right"], [], single_support=0.8,
            double_support=0.3, initial_double_support=duration / 2,
            final_double_support=duration / 2, sole_x=d.sole_x,
            sole_y=d.sole_y)
        return WalkConfig(plan=plan, settle_time=0.0, controller=controller,
                          state=EXPERIMENT_STATE)

    return _certified(out, config, reuse)


def growth_rate(t: np.ndarray, e: np.ndarray, windows: tuple = (
        (2.0, 4.0), (6.0, 8.0))) -> float:
    r"""Exponential rate of the envelope of ``|e|`` between two windows.

    :math:`\ln(\max_{w_2}|e| / \max_{w_1}|e|) / \Delta t`, in [1/s]:
    negative when the error decays, positive when it grows; NaN when the
    run ended before the second window.
    """
    (a0, a1), (b0, b1) = windows
    first = np.abs(e[(t >= a0) & (t < a1)])
    second = np.abs(e[(t >= b0) & (t < b1)])
    if not len(first) or not len(second) or t[-1] < b1 - 0.01:
        return float("nan")
    return float(np.log(second.max() / first.max()) / (b0 - a0))


def _true_lag(out: Path, reuse: bool) -> list[dict]:
    """Runs with a first-order lag in the CoM servo, standing and walking."""
    rows = []
    # the law alone at every lag, then the longest standing lag with the
    # controller's defaults
    runs = [(tau, "standing", LAW_ONLY) for tau in LAGS_STANDING]
    runs.append((max(LAGS_STANDING), "standing, defaults", {}))
    for tau, case, extra in runs:
        d = out / (f"lag_stand_{tau:g}" + ("_defaults" if not extra else ""))
        res, cert, status = _stand(
            d, {"servo_lag": {"time_constant": tau},
                "initial_com_offset": LAG_OFFSET, **extra}, reuse=reuse)
        row: dict[str, Any] = {"tau": tau, "case": case, "status": status}
        if cert is not None:
            e = np.abs(cert.e_c).max(axis=1)
            row["rate"] = growth_rate(cert.t, e)
            row["max_e_c"] = float(e.max())
            row.update(cert.summary)
        rows.append(row)
    walks = [(tau, "walk (a)", LAW_ONLY) for tau in LAGS_WALKING]
    walks += [(tau, "walk (a), defaults", {}) for tau in LAGS_WALKING
              if tau >= 0.08]
    for tau, case, extra in walks:
        d = out / (f"lag_walk_{tau:g}" + ("_defaults" if not extra else ""))
        res, cert, status = _walk(
            d, {"servo_lag": {"time_constant": tau}, **extra}, reuse=reuse)
        row = {"tau": tau, "case": case, "status": status}
        if res:
            row["zmp_margin"] = res["zmp_margin_min"]
        if cert is not None:
            row["max_e_c"] = float(np.abs(cert.e_c).max())
            row.update(cert.summary)
        rows.append(row)
    return rows


def fit_decay(t: np.ndarray, e: np.ndarray) -> tuple[float, float]:
    r"""Fit the free response from rest to ``e``: (sigma, omega).

    :math:`e_0 e^{-\sigma t}(\cos\omega t + (\sigma/\omega)\sin\omega
    t)`, by grid search; sigma in [1/s], omega in [rad/s].
    """
    e0 = e[0]
    sig = np.linspace(0.2, 30.0, 300)[:, None, None]
    om = np.linspace(0.05, 30.0, 300)[None, :, None]
    tt = t[None, None, :]
    model = e0 * np.exp(-sig * tt) * (np.cos(om * tt)
                                      + sig / om * np.sin(om * tt))
    err = ((model - e[None, None, :]) ** 2).sum(axis=2)
    i, j = np.unravel_index(np.argmin(err), err.shape)
    return float(sig[i, 0, 0]), float(om[0, j, 0])


def _initial_errors(out: Path, reuse: bool) -> tuple[list[dict], dict]:
    rows, curves = [], {}
    for axis, name in ((0, "sagittal"), (1, "lateral")):
        for off in OFFSETS:
            o = [0.0, 0.0]
            o[axis] = off
            d = out / f"initial_{name}_{int(off * 100)}cm"
            _, cert, status = _walk(d, {"initial_com_offset": o}, STAND,
                                    reuse)
            row: dict[str, Any] = {"axis": name, "offset": off,
                                   "status": status}
            if cert is not None:
                t, e = cert.t, cert.e_c[:, axis]
                w = t < 1.0  # the standing phase, before any step
                sig, om = fit_decay(t[w], e[w])
                V = cert.V[:, axis]
                k1 = int(np.searchsorted(t, 1.0))
                s = cert.summary
                row.update(
                    sigma=sig, omega=om, tau=1.0 / sig,
                    clamped_standing=int(cert.clamped[t < STAND].sum()),
                    V0=float(V[1]), V1=float(V[k1]),
                    e_1s=float(abs(e[k1])),
                    t_end=float(t[-1]),
                    holding=s["holding"], ticks=s["ticks"],
                    clamped=s["clamped"],
                    contained=s["iss"]["contained"],
                    bounded=s["iss"]["ticks"],
                    linear_bound=s["iss"]["max_bound"][axis],
                    max_e_c=float(np.abs(e).max()))
                curves[(name, off)] = (t, e, V)
            rows.append(row)
    return rows, curves


def _servo_lag(cert: Certificate, run_dir: Path) -> np.ndarray:
    r"""Equivalent first-order servo lag per axis, in [s].

    Least squares of :math:`c - c^d = -\tau \dot c`. Shape (2,).
    """
    from ..simulation.run_file import load_run

    run = load_run(run_dir)
    dc = np.asarray(run["com_vel"])[:, :2]
    eps = cert.epsilon
    ok = np.all(np.isfinite(eps), axis=1)
    return -np.sum(eps[ok] * dc[ok], axis=0) / np.sum(dc[ok] ** 2, axis=0)


def _figures(img: Path, curves: dict, gains: list[dict],
             lag: list[dict], gamma: float, zeta: float) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7), layout="constrained")
    axs = fig.subplots(2, 2)
    sig, wd = zeta * gamma, gamma * math.sqrt(1 - zeta ** 2)
    for k, name in enumerate(("sagittal", "lateral")):
        for off in OFFSETS:
            if (name, off) not in curves:
                continue
            t, e, V = curves[(name, off)]
            w = t < 1.5
            axs[0, k].plot(t[w], e[w] / off, lw=1, label=f"{off * 100:g} cm")
            axs[1, k].semilogy(t, V, lw=0.8, label=f"{off * 100:g} cm")
        tt = np.linspace(0, 1.5, 300)
        axs[0, k].plot(tt, np.exp(-sig * tt) * (np.cos(wd * tt) + sig / wd
                       * np.sin(wd * tt)), "k--", lw=1,
                       label="ideal (gamma, zeta)")
        axs[0, k].set_title(f"{name}: e_c / e_c(0), standing")
        axs[1, k].set_title(f"{name}: V of (24) (axis of the offset)")
        axs[1, k].axvline(STAND, color="0.5", lw=0.5)
        axs[1, k].set_xlabel("t [s]")
        for ax in axs[:, k]:
            ax.legend(fontsize=8)
    fig.savefig(str(img / "wholebody_initial_errors.png"), dpi=80)


def _table(rows: list[list[str]], head: list[str]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _mm(x: Any) -> str:
    return "inf" if x is None else f"{x * 1e3:.3g}"


def run_experiments(out_dir: str | Path = "out/certify",
                    doc: str | Path = "docs/paper.md", *,
                    reuse: bool = False,
                    force: bool = False) -> dict[str, Any]:
    """Run, certify and document the whole-body experiments.

    ``out_dir`` and ``doc`` are claimed before the first walk
    (:mod:`~wbc.app.outputs`).

    Args:
        out_dir: Folder of the runs (one sub-folder per walk).
        doc: Markdown file whose section "On the whole body" is rewritten
            (appended when absent); its figures go to ``img/`` next to it.
        reuse: Certify the runs already in ``out_dir`` instead of walking
            them again.
        force: Replace an earlier output of the experiments in
            ``out_dir``.

    Returns:
        The tables' rows.

    Raises:
        InvalidConfig: An output that may not be written.
    """
    claimed = claim_output(out_dir, "experiments", force=force or reuse)
    doc = claim_doc(doc, (SECTION,), "wbc certify --experiments",
                    figures=FIGURES)
    with claimed.open() as out:
        rows = _experiments(out, doc, reuse)
    print(f"wrote the runs in {out}/ and the section {SECTION[3:]!r} of "
          f"{doc} (figures in {doc.parent / 'img'}/)", flush=True)
    return rows


def _experiments(out: Path, doc: Path, reuse: bool) -> dict[str, Any]:
    img = doc.parent / "img"
    img.mkdir(parents=True, exist_ok=True)
    # walk (a) on defaults: the certificate figure
    _, cert_a, _ = _walk(out / "walk_a", {}, reuse=reuse)
    defaults = ControllerConfig()
    base_gamma, base_zeta = defaults.gamma, defaults.zeta
    if cert_a is not None:
        from ..paper.certificate import plot_certificate
        plot_certificate(cert_a, img / "wholebody_certificate.png")
    init_rows, curves = _initial_errors(out, reuse)
    gain_rows = []
    for gamma, zeta in GAMMAS:
        d = out / f"gain_{gamma:g}_{zeta:g}"
        ctrl: dict[str, Any] = {"gamma": gamma, "zeta": zeta}
        w2 = cert_a.summary["omega2"] if cert_a is not None else 11.19
        inside = gamma > gamma_min(w2, zeta, 1.0)
        if not inside:
            ctrl["check_gain_condition"] = False
        res, cert, status = _walk(d, ctrl, reuse=reuse)
        row: dict[str, Any] = {"gamma": gamma, "zeta": zeta,
                               "inside_19": inside, "status": status}
        if res:
            s = res
            row.update(zmp_margin=s["zmp_margin_min"],
                       com_rms=max(s["com_rms_error_x"],
                                   s["com_rms_error_y"]))
        if cert is not None:
            row.update(cert.summary)
        gain_rows.append(row)
    lag_rows = []
    for kp in SERVO_KP:
        d = out / f"servo_kp_{kp:g}"
        kd = 2.0 * math.sqrt(kp)
        res, cert, status = _walk(d, {"qp": {"kp_com": kp, "kd_com": kd}},
                                  reuse=reuse)
        row = {"kp": kp, "kd": kd, "status": status}
        if cert is not None:
            row.update(cert.summary)
            row["tau_eq"] = _servo_lag(cert, d).tolist()
            row["sup_eps"] = cert.summary["sup_epsilon"]
        lag_rows.append(row)
    true_lag_rows = _true_lag(out, reuse)
    w2 = cert_a.summary["omega2"] if cert_a is not None else float("nan")
    _figures(img, curves, gain_rows, lag_rows, base_gamma, base_zeta)
    text = _section(cert_a, init_rows, gain_rows, lag_rows, w2,
                    base_gamma, base_zeta) + _true_lag_section(
                        true_lag_rows, w2, base_gamma, base_zeta)
    old = doc.read_text() if doc.is_file() else ""
    i = old.find(SECTION)
    if i < 0:
        new = old.rstrip("\n") + "\n\n" + text
    else:
        j = old.find("\n## ", i + len(SECTION))
        new = old[:i] + text + (old[j + 1:] if j >= 0 else "")
    doc.write_text(new)
    return {"initial": init_rows, "gains": gain_rows, "servo": lag_rows,
            "true_lag": true_lag_rows}


def _pair(values: Any, fmt: str) -> str:
    """``x/y`` of a pair of figures (None: ``-``)."""
    return "/".join("-" if v is None else f"{v:{fmt}}" for v in values)


def _section(cert_a: Certificate | None, init: list[dict],
             gains: list[dict], lag: list[dict], w2: float, gamma: float,
             zeta: float) -> str:
    L = [SECTION, "",
         "*Regenerated by `wbc certify --experiments` "
         "(`wbc/app/experiments.py`); every run is certified by "
         "`wbc/paper/certificate.py` (`wbc certify DIR`).*", "",
         "Every run is certified twice (see \"The certificate of a "
         "whole-body run\" above): by the linear ISS bound, |e_c| <= "
         "|free response| + ||g||_1 W + Gamma_T J on every interval where "
         "the law (18) acted (not clamped, no QP failure), and tick by "
         "tick by the corrected (25) (ERRATA 7), whose bound through "
         "V' <= -lambda V + s(t) is given for comparison.", ""]
    if cert_a is not None:
        s = cert_a.summary
        i = s["iss"]
        L += [f"**Walk (a), 4 steps, gamma {gamma:g}, zeta {zeta:g}, "
              f"omega_n^2 {s['omega2']:.4g} 1/s^2:** ||g||_1 = "
              f"{i['l1_gain']:.5g} s^2; W = sup |w| off the impact "
              f"windows = {_pair(i['sup_w_flow'], '.4g')} m/s^2 (x/y); J "
              f"= the largest running integral of w inside a window = "
              f"{_pair(i['impact_l1'], '.3g')} m/s over "
              f"{_pair(i['impact_windows'], 'g')} windows of "
              f"{_pair(i['window'], '.3g')} s at least T = "
              f"{_pair(i['dwell_time'], '.3g')} s apart, Gamma_T = "
              f"{_pair(i['impact_gain'], '.3g')} s. The ultimate bound "
              f"{_mm(i['ultimate_bound'][0])}/"
              f"{_mm(i['ultimate_bound'][1])} mm against the measured max "
              f"|e_c| {_mm(i['max_abs_e_c'][0])}/"
              f"{_mm(i['max_abs_e_c'][1])} mm (ratio "
              f"{_pair(i['ratio_to_measured'], '.2f')}); |e_c| inside the "
              f"bound at {i['contained']}/{i['ticks']} ticks. (25) holds "
              f"at {s['holding']}/{s['ticks']} ticks ({s['clamped']} "
              f"clamped, {s['qp_failed']} QP failures, failures by reason "
              f"{s['failing_by_reason']}); its bound, from sup |eta| = "
              f"{_mm(s['sup_eta'][0])}/{_mm(s['sup_eta'][1])} mm, sup "
              f"|eta'| = {s['sup_deta'][0]:.3g}/{s['sup_deta'][1]:.3g} "
              f"m/s (the measured ZMP jumps at touchdown, and its "
              f"difference grows as the period shrinks) and sup |delta| = "
              f"{_mm(s['sup_delta'][0])}/{_mm(s['sup_delta'][1])} mm, is "
              f"{_mm(s['ultimate_bound_e_c'][0])}/"
              f"{_mm(s['ultimate_bound_e_c'][1])} mm.", "",
              "![certificate of walk (a)](img/wholebody_certificate.png)",
              ""]
    L += ["### Initial COG errors", "",
          f"The desired-COG generator and the references start displaced "
          f"by the offset from the real COG (`initial_com_offset`); "
          f"{STAND:g} s standing, then {STEPS} steps. Fitted to e_c over "
          f"the first second: e_0 e^(-sigma t)(cos wt + sigma/w sin wt); "
          f"the ideal error dynamics predict sigma = zeta gamma = "
          f"{zeta * gamma:.2f} 1/s (tau = 1/(zeta gamma) = "
          f"{1 / (zeta * gamma) * 1e3:.0f} ms) and w = gamma sqrt(1 - "
          f"zeta^2) = {gamma * math.sqrt(1 - zeta ** 2):.2f} rad/s.", ""]
    rows = []
    for r in init:
        if "sigma" not in r:
            rows.append([r["axis"], f"{r['offset'] * 100:g}", r["status"]]
                        + ["-"] * 8)
            continue
        rows.append([
            r["axis"], f"{r['offset'] * 100:g}", r["status"],
            f"{r['sigma']:.2f}", f"{r['tau'] * 1e3:.0f}",
            f"{r['omega']:.2f}", f"{r['clamped_standing']}",
            f"{r['V0']:.2e} -> {r['V1']:.2e}", f"{r['e_1s'] * 1e3:.2f}",
            f"{r['holding']}/{r['ticks']} ({r['clamped']} clamped)",
            f"{r['contained']}/{r['bounded']}",
            f"{_mm(r['max_e_c'])} / {_mm(r['linear_bound'])}"])
    L += _table(rows, ["axis", "offset [cm]", "walk", "sigma [1/s]",
                       "tau [ms]", "w [rad/s]", "clamped ticks (standing)",
                       "V(0) -> V(1 s)", "|e_c|(1 s) [mm]",
                       "(25) holds", "|e_c| in the linear bound",
                       "max |e_c| / max bound [mm]"])
    L += ["", "![initial errors](img/wholebody_initial_errors.png)", ""]
    defaults = ControllerConfig()
    L += ["### Gains on walk (a)", "",
          f"gamma_min of (19) for zeta {defaults.zeta:g}, alpha "
          f"{defaults.alpha:g}: "
          f"{gamma_min(w2, defaults.zeta, defaults.alpha):.2f} 1/s; the "
          "last row is outside "
          "(19) (`check_gain_condition = false`).", ""]
    rows = []
    for r in gains:
        if "ticks" not in r:
            rows.append([f"{r['gamma']:g}", f"{r['zeta']:g}",
                         "yes" if r["inside_19"] else "no", r["status"]]
                        + ["-"] * 6)
            continue
        co = r["coefficients"]
        rows.append([
            f"{r['gamma']:g}", f"{r['zeta']:g}",
            "yes" if r["inside_19"] else "no", r["status"],
            _mm(r.get("zmp_margin")), _mm(r.get("com_rms")),
            f"{co['c_ep']:.3g}", f"{r['holding']}/{r['ticks']} "
            f"({r['clamped']} clamped)",
            f"{_mm(max(r['max_abs_e_c']))}",
            f"{_mm(max(r['iss']['ultimate_bound']))} ("
            f"{r['iss']['contained']}/{r['iss']['ticks']})",
            f"{_mm(max(r['ultimate_bound_e_c'], key=lambda v: v or 1e9))}"])
    L += _table(rows, ["gamma", "zeta", "inside (19)", "walk",
                       "min ZMP margin [mm]", "COM RMS [mm]",
                       "e_p^2 coeff. c_p", "(25) holds", "max |e_c| [mm]",
                       "linear bound [mm] (ticks inside)",
                       "(25)'s bound [mm]"])
    L += ["", "Outside (19) the e_p^2 coefficient of (25) is negative: V' "
          "<= (25) still holds tick by tick (it is an identity plus "
          "squares), but it no longer proves decay (lambda = 0, the bound "
          "is infinite), although the walk itself may succeed: (19) is "
          "sufficient, not necessary (ERRATA 8).", ""]
    tau_max = max_servo_lag(w2, gamma, zeta)
    L += ["### Servo lag (ERRATA 8)", "",
          f"The QP's COG servo (`kp_com`, `kd_com = 2 sqrt(kp_com)`) slowed "
          f"on walk (a). The equivalent first-order lag tau_eq is the least "
          f"squares fit of c - c_d = -tau c'; the prediction for a "
          f"first-order lag is tau < 2 zeta gamma/(gamma^2 + wn^2) = "
          f"{tau_max * 1e3:.0f} ms (`max_servo_lag`).", ""]
    rows = []
    for r in lag:
        if "ticks" not in r:
            rows.append([f"{r['kp']:g}", f"{r['kd']:.3g}", r["status"]]
                        + ["-"] * 5)
            continue
        te = r["tau_eq"]
        rows.append([
            f"{r['kp']:g}", f"{r['kd']:.3g}", r["status"],
            f"{te[0] * 1e3:.1f} / {te[1] * 1e3:.1f}",
            f"{_mm(r['sup_eps'][0])} / {_mm(r['sup_eps'][1])}",
            f"{_mm(r['sup_eta'][0])} / {_mm(r['sup_eta'][1])}",
            f"{r['holding']}/{r['ticks']} ({r['clamped']} clamped)",
            f"{_mm(max(r['max_abs_e_c']))}"])
    L += _table(rows, ["kp_com", "kd_com", "walk", "tau_eq x/y [ms]",
                       "sup |eps| x/y [mm]", "sup |eta| x/y [mm]",
                       "(25) holds", "max |e_c| [mm]"])
    failed = [r for r in lag if not str(r["status"]).startswith(
        "completed")]
    worst = max((max(abs(v) for v in r["tau_eq"]) for r in lag
                 if "tau_eq" in r), default=float("nan"))
    L += ["", f"Largest measured tau_eq: {worst * 1e3:.1f} ms, "
          f"{worst / tau_max:.0%} of the limit; walks that failed: "
          f"{len(failed)}. The QP's CoM task feeds the desired CoM "
          "acceleration forward, so slowing its PD gains does not make a "
          "first-order lag: the tracking error eps grows (see sup |eps|), "
          "but the real-COG feedback of (18) absorbs it and eta is "
          "dominated by the whole-body ZMP (measured minus commanded), "
          "not by the servo. Where (25) fails here it is by the "
          "'residual' reason: the inequality holds again once the "
          "whole-body ZMP residual r = p - (c - c''/wn^2) is counted with "
          "delta, i.e. the paper's model (17) of the ZMP, not the proof, "
          "is what the slowed servo breaks.", ""]
    return "\n".join(L) + "\n"


def _true_lag_section(rows: list[dict], w2: float, gamma: float,
                      zeta: float) -> str:
    tau_max = max_servo_lag(w2, gamma, zeta)
    L = ["### A true first-order servo lag (ERRATA 8)", "",
         f"`[controller.servo_lag] time_constant = tau` makes the robot's "
         f"own CoM servo a "
         f"first-order lag: the QP's CoM task tracks c_l with tau c_l' = "
         f"c_d - c_l instead of the desired CoM c_d, the servo model of "
         f"ERRATA 8, whose linear loop is stable for tau < 2 zeta gamma / "
         f"(gamma^2 + wn^2) = {tau_max * 1e3:.1f} ms (gamma = {gamma:g}, "
         f"zeta = {zeta:g}, wn^2 = {w2:.3f} 1/s^2). Standing: 8 s in "
         f"double support from an initial CoM error of "
         f"{LAG_OFFSET[0] * 1e3:g} mm per axis; the growth rate is that of "
         f"the envelope of |e_c| between 2-4 s and 6-8 s (negative: it "
         f"decays). Walking: walk (a), {STEPS} steps. These runs switch "
         f"off the push recovery's extensions of the clamp and the "
         f"orientation recovery (`generator_bound = false`, "
         f"`[controller.angular_momentum] enabled = false`, "
         f"`[controller.orientation_recovery] weight = 0`, see \"Three "
         f"extensions of "
         f"the clamp\" above): they measure the law (16)-(18) and its clamp "
         f"alone; the rows marked \"defaults\" run with the controller's "
         f"defaults.", ""]
    table = []
    for r in rows:
        rate = r.get("rate", float("nan"))
        table.append([
            r["case"], f"{r['tau'] * 1e3:g}", f"{r['tau'] / tau_max:.2f}",
            str(r["status"]),
            "-" if not math.isfinite(rate) else f"{rate:+.3f}",
            "-" if "max_e_c" not in r else _mm(r["max_e_c"]),
            "-" if "zmp_margin" not in r else _mm(r["zmp_margin"]),
            "-" if "ticks" not in r else
            f"{r['holding']}/{r['ticks']} ({r['clamped']} clamped)"])
    L += _table(table, ["case", "tau [ms]", "tau / limit", "run",
                        "growth rate [1/s]", "max |e_c| [mm]",
                        "min ZMP margin [mm]", "(25) holds"])
    stand = [r for r in rows if r["case"] == "standing"
             and math.isfinite(r.get("rate", float("nan")))]
    cross = ""
    for a, b in zip(stand, stand[1:]):
        if a["rate"] < 0.0 <= b["rate"]:
            t0 = a["tau"] + (b["tau"] - a["tau"]) * (
                -a["rate"] / (b["rate"] - a["rate"]))
            cross = (f"Standing, the measured error changes from decay to "
                     f"growth at tau = {t0 * 1e3:.1f} ms (linear "
                     f"interpolation of the growth rate between "
                     f"{a['tau'] * 1e3:g} and {b['tau'] * 1e3:g} ms) "
                     f"against the predicted {tau_max * 1e3:.1f} ms "
                     f"({t0 / tau_max - 1:+.1%}).")
    walk_fail = [r["tau"] for r in rows if r["case"] == "walk (a)"
                 and not str(r["status"]).startswith("completed")]
    first = (f"the first failing lag is {min(walk_fail) * 1e3:g} ms"
             if walk_fail else "no walk failed")
    L += ["", cross or "Standing, no change from decay to growth was "
          "bracketed by the lags run.",
          "Walking fails earlier than the linear limit: " + first
          + "; the growing oscillation of the lagged servo drives the "
          "commanded ZMP to the edge of the single-support polygon (min ZMP "
          "margin 0 mm: clamped ticks), outside the proof's assumptions, "
          "where the saturated loop no longer follows the linear "
          "prediction.", ""]
    return "\n".join(L) + "\n"
