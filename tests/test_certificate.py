"""The ISS certificate of a run (wbc/paper/certificate.py) and its CLI."""

import json

import numpy as np
import pytest

from wbc.app.cli import main
from wbc.exceptions import InvalidConfig
from wbc.paper.certificate import (
    REASONS,
    certify_arrays,
    certify_run,
    coefficients,
    verdict,
)
from wbc.paper.model import (
    ControllerParams,
    dissipation_bound,
    lyapunov_weight,
    simulate_paper_loop,
)
from wbc.planning.com_reference import FourierComReference

W2, GAMMA, ZETA, ALPHA = 10.0, 10.0, 0.707, 1.0


def _arrays(log):
    """A paper-loop log as the arrays of a run file."""
    z = np.zeros((len(log.t), 1))
    return {
        "t": log.t, "com": np.hstack([log.c, z]),
        "com_vel": np.hstack([log.dc, z]),
        "com_ref": np.hstack([log.c_ref, z]), "com_ref_vel": log.dc_ref,
        "com_ref_acc": log.ddc_ref, "com_des": np.hstack([log.c_des, z]),
        "zmp_ref": log.p_ref, "zmp": log.p, "zmp_cmd": log.u,
        "zmp_raw": log.u_raw,
    }


@pytest.fixture(scope="module")
def ref():
    return FourierComReference(0.3, 0.3, 1.0, W2, 12, 1e-3)


@pytest.mark.parametrize("tracking,kw", [
    ("ideal", {}), ("sine", {"eps_amp": 0.005}), ("lag", {"tau": 0.015})])
def test_simplified_model_holds_at_every_tick(ref, tracking, kw):
    log = simulate_paper_loop(ref, ControllerParams(GAMMA, ZETA, ALPHA),
                              tracking, t_end=4.0, dt=1e-3, **kw)
    cert = certify_arrays(_arrays(log), omega2=W2, gamma=GAMMA,
                          zeta=ZETA, alpha=ALPHA)
    # the same quantities as the model's own log
    np.testing.assert_allclose(cert.e_c, log.e_c, atol=1e-12)
    np.testing.assert_allclose(cert.e_p, log.e_p, atol=1e-12)
    np.testing.assert_allclose(cert.eta, log.eta, atol=1e-12)
    np.testing.assert_allclose(cert.delta, log.delta, atol=1e-12)
    np.testing.assert_allclose(cert.V, log.V, atol=1e-15)
    np.testing.assert_allclose(cert.V_dot, log.V_dot_numeric, atol=1e-12)
    assert not cert.clamped.any()
    assert cert.holds.all(), cert.t[~cert.holds.all(axis=1)][:5]
    s = cert.summary
    assert s["holding"] == s["ticks"] == len(log.t)
    assert s["failing"] == 0
    # |e_c| inside both bounds at every tick of the model
    assert s["contained_conv"] == s["contained_sup"] == s["bounded_ticks"]


def test_the_printed_25_fails_where_the_corrected_holds(ref):
    log = simulate_paper_loop(ref, ControllerParams(GAMMA, ZETA, ALPHA),
                              "sine", t_end=4.0, eps_amp=0.005,
                              dt=1e-3)
    cert = certify_arrays(_arrays(log), omega2=W2, gamma=GAMMA,
                          zeta=ZETA, alpha=ALPHA)
    printed = dissipation_bound(cert.e_c, cert.e_p, cert.eta, cert.deta,
                                cert.delta, W2, GAMMA, ZETA, ALPHA, False)
    assert cert.holds.all()
    assert (cert.V_dot > printed).any()


def test_coefficients_and_rate():
    co = coefficients(W2, GAMMA, ZETA, ALPHA)
    assert co["c_ec"] == pytest.approx(GAMMA ** 2)
    assert co["K"] == pytest.approx(lyapunov_weight(W2, GAMMA, ZETA))
    assert co["rate"] == pytest.approx(
        min(GAMMA / ZETA, co["c_ep"] / co["K"]))
    # outside (19) the e_p^2 coefficient is negative: no decay rate
    out = coefficients(W2, 3.0, ZETA, ALPHA)
    assert out["c_ep"] < 0 and out["rate"] == 0.0


def test_clamped_ticks_are_detected_and_counted(ref):
    log = simulate_paper_loop(ref, ControllerParams(GAMMA, ZETA, ALPHA),
                              "ideal", t_end=1.0, dt=1e-3)
    a = _arrays(log)
    a["zmp_raw"] = a["zmp_raw"].copy()
    a["zmp_raw"][100:110, 0] += 0.1
    cert = certify_arrays(a, omega2=W2, gamma=GAMMA, zeta=ZETA,
                          alpha=ALPHA)
    assert cert.clamped.sum() == 10
    assert cert.summary["in_assumptions"] == len(log.t) - 10
    assert cert.summary["angular_momentum_offset"] == 0
    # the run's record of the clamp's extensions is counted as it is
    ext = np.zeros(len(log.t), int)
    ext[100:104] = 1  # the angular-momentum offset moved u
    ext[104:110] = 3  # ... and the generator (16) was restarted
    ext[107:110] |= 4  # ... and its state bounded
    a["zmp_extension"] = ext
    cert = certify_arrays(a, omega2=W2, gamma=GAMMA, zeta=ZETA,
                          alpha=ALPHA)
    assert cert.summary["angular_momentum_offset"] == 10
    assert cert.summary["generator_restarts"] == 6
    assert cert.summary["generator_bounded"] == 3
    assert "10 with the angular-momentum offset" in verdict(cert)
    assert "3 with the generator bounded" in verdict(cert)


def test_missing_arrays_are_refused():
    with pytest.raises(InvalidConfig, match="missing \\['zmp_cmd'\\]"):
        certify_arrays({"t": np.arange(5.0), "com": np.zeros((5, 3)),
                        "com_ref": np.zeros((5, 3)),
                        "zmp_ref": np.zeros((5, 2)),
                        "zmp": np.zeros((5, 2))},
                       omega2=W2, gamma=GAMMA, zeta=ZETA, alpha=ALPHA)


def test_talos_walk_counts_add_up_and_bound_contains(recorded_walk,
                                                      talos):
    cert = certify_run(recorded_walk.run_dir)
    s = cert.summary
    n = len(cert.t)
    assert s["ticks"] == n == len(recorded_walk.log["t"])
    assert s["holding"] + s["failing"] == n
    assert sum(s["failing_by_reason"].values()) == s["failing"]
    assert set(s["failing_by_reason"]) == set(REASONS)
    # every failing tick outside the assumptions is counted as such
    out = cert.clamped | cert.qp_failed | cert.no_zmp
    assert s["in_assumptions"] + int(out.sum()) == n
    assert s["clamped"] == int(cert.clamped.sum())
    assert s["failing_by_reason"]["clamped"] <= s["clamped"]
    # clamped ticks are those where u differs from the law (18)
    raw = recorded_walk.log["zmp_raw"]
    cmd = recorded_walk.log["zmp_cmd"]
    assert s["clamped"] == int(
        (np.linalg.norm(cmd - raw, axis=1) > 1e-9).sum())
    # the predicted bound contains |e_c| wherever the assumptions hold
    ok = cert.assumptions & np.all(np.isfinite(cert.bound_conv), axis=1)
    assert ok.sum() == s["bounded_ticks"] > 0.9 * n
    assert np.all(np.abs(cert.e_c[ok]) <= cert.bound_conv[ok])
    assert np.all(np.abs(cert.e_c[ok]) <= cert.bound_sup[ok])
    assert s["contained_conv"] == s["bounded_ticks"]
    assert verdict(cert).startswith("ISS certificate: |e_c| max x/y ")
    # the linear bound: inside at every tick where (18) acted, within
    # 10x of the measured error, below the sole's half-width
    i = s["iss"]
    law = cert.law
    assert i["ticks"] == int(law.sum()) and i["contained"] == i["ticks"]
    assert np.all(np.abs(cert.e_c[law]) <= cert.bound[law])
    assert all(1.0 <= r <= 10.0 for r in i["ratio_to_measured"])
    desc = talos.description
    half_width = 0.5 * min(np.ptp(desc.sole_y), np.ptp(desc.sole_x))
    assert max(i["ultimate_bound"]) < half_width


def test_cli_certify_writes_files(recorded_walk, tmp_path, capsys):
    assert main(["certify", str(recorded_walk.run_dir), "--out",
                 str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "V' <= corrected (25):" in text
    assert "linear ISS bound (docs/paper.md)" in text
    assert "bound / measured" in text
    data = json.loads((tmp_path / "certificate.json").read_text())
    assert data["ticks"] == len(recorded_walk.log["t"])
    assert (tmp_path / "certificate.png").stat().st_size > 10_000


def test_cli_certify_bad_folder(tmp_path, capsys):
    assert main(["certify", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wbc: error: ")
