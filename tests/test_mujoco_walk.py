"""The same controller walking on the MuJoCo plant (issue 18).

A short walk of Talos on MuJoCo meets the walk criteria of
docs/walking.md plus a ZMP margin of 10 mm computed from MuJoCo's contact
forces, and follows the same path as on the Pinocchio plant; its run
folder is the one format every reader takes. In its standing, double and
single support states the plant's one-pass contact extraction is MuJoCo's
own force per contact.
"""

import json

import numpy as np
import pytest
from mujoco_contacts import slots_per_contact

from wbc.app.config import WalkConfig
from wbc.app.walk import run_walk
from wbc.paper.certificate import certify_run
from wbc.simulation.mujoco_plant import MujocoPlant
from wbc.simulation.run_file import load_run

MU = 0.8


@pytest.fixture(scope="module")
def mujoco_walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("mujoco_walk")
    return run_walk(WalkConfig(gait="straight", steps=2, settle_time=0.5,
                               plant="mujoco"),
                    out_dir=out, plots=False, replay=False)


def test_short_walk_on_mujoco_meets_the_criteria(talos, mujoco_walk):
    result = mujoco_walk
    s, log = result.summary, result.log
    assert not result.fell, result.fall_reason
    assert s["com_rms_error_x"] < 0.02 and s["com_rms_error_y"] < 0.02
    assert s["max_sole_slip"] < 5e-3
    assert s["max_sole_tilt_deg"] < 2.0
    f = log["contact_forces"]
    assert np.all(f[..., 2] >= 0.0)
    assert np.all(np.linalg.norm(f[..., :2], axis=-1)
                  <= MU * f[..., 2] + 1e-9)
    assert s["zmp_margin_min"] >= 0.01
    assert np.all(np.abs(log["tau"]) <= talos.tau_max * (1 + 1e-9))
    assert s["qp_failures"] == 0
    assert s["com_final_error"] < 0.05
    # the swing feet left MuJoCo's floor: exactly no contact force
    npf = f.shape[1] // 2
    assert np.any(f[:, :npf, 2].sum(axis=1) == 0.0)
    assert np.any(f[:, npf:, 2].sum(axis=1) == 0.0)
    assert log["com"][-1, 0] - log["com"][0, 0] > 0.2


def test_both_engines_walk_the_same_path(mujoco_walk, recorded_walk):
    # the same walk (2 steps, 0.5 s settling) on the Pinocchio plant:
    # the COM paths agree to a few millimetres (measured 0.3 mm)
    a, b = recorded_walk.log, mujoco_walk.log
    assert len(a["t"]) == len(b["t"])
    gap = np.linalg.norm(a["com"] - b["com"], axis=1).max()
    assert gap < 2e-3


def test_a_mujoco_run_is_the_one_run_format(mujoco_walk):
    run_dir = mujoco_walk.run_dir
    meta = json.loads((run_dir / "run.json").read_text())
    assert meta["plant"]["engine"] == "mujoco"
    assert meta["plant"]["cone"] == "elliptic"
    assert meta["plant"]["timestep"] == 1e-3
    run = load_run(run_dir)
    assert run.arrays["contact_forces"].shape[1:] == (8, 3)
    cert = certify_run(run_dir)
    assert cert.summary["ticks"] == len(mujoco_walk.log["t"])


def test_contact_extraction_is_mujocos_per_contact_force(talos, mujoco_walk):
    # the plant's one-pass extraction of the slot forces equals MuJoCo's
    # mj_contactForce contact by contact, in a standing state (the walk's
    # settling) and in double and single support of the walk
    log = mujoco_walk.log
    plant = MujocoPlant(talos, mu=MU)
    stance = log["stance"]
    both = np.flatnonzero(stance.all(axis=1))
    one = np.flatnonzero(stance.sum(axis=1) == 1)
    standing = both[log["t"][both] < 0.4][-1]
    ticks = [standing, both[len(both) // 2], one[len(one) // 3],
             one[2 * len(one) // 3]]
    loads = []
    for i in ticks:
        q, v = log["q"][i], log["v"][i]
        plant.reset(q, v)
        out = plant.step(log["tau"][i])
        forces, points = slots_per_contact(plant, q)
        np.testing.assert_allclose(out.contact_forces, forces, rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(out.contact_points, points, rtol=0,
                                   atol=1e-9)
        assert np.array_equal(out.in_contact, forces[:, 2] > 1e-3)
        loads.append(forces[:, 2].reshape(2, -1).sum(axis=1) > 0.0)
    # standing and double support load both soles, single support one
    assert np.all(loads[0]) and np.all(loads[1])
    assert loads[2].sum() == 1 and loads[3].sum() == 1
