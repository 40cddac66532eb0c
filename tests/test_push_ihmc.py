"""``wbc push --protocol ihmc``: the push in velocity change, its phases
and directions against the walk's plan, and a small scanned map."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from benchmarks.standing_pd import StandingPd
from wbc.app import push_ihmc
from wbc.app.campaign.bisection import scan_next
from wbc.app.campaign.spec import load_campaign, relative_direction_deg
from wbc.app.campaign.trial import _plan, push_start
from wbc.app.push import PushSpec
from wbc.exceptions import InvalidConfig
from wbc.model.robot import load_robot
from wbc.simulation.plants import ENGINES, make_plant


def _group(campaign, phase, direction="forward"):
    return next(g for g in campaign.groups
                if push_ihmc.protocol_phase(g) == phase
                and g["push_direction"] == direction)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_protocol_push_changes_the_com_velocity_by_delta_v(talos,
                                                               engine):
    # the protocol's push (0.05 s on the torso frame, impulse = delta_v x
    # model mass) on Talos floating without gravity, 1 m above the floor,
    # its posture held by a joint PD (internal torques): the CoM
    # velocity changes by delta_v along the push, nothing across it
    spec = PushSpec(protocol="ihmc")
    campaign = spec.campaign()
    g = _group(campaign, "swing-50", "outward")
    impulse = campaign.impulses[4]
    assert impulse == pytest.approx(0.5 * talos.mass)
    assert g["push_frame"] == talos.description.torso_frame
    assert g["push_duration"] == 0.05
    a = math.radians(g["push_direction_deg"])
    force = impulse / g["push_duration"] * np.array(
        [math.cos(a), math.sin(a), 0.0])
    plant = make_plant(engine, talos, gravity=[0.0, 0.0, 0.0])
    q, v = talos.reference_state()
    q[2] += 1.0
    plant.reset(q, v)
    ctrl = StandingPd(talos, plant.model, q, kp=1000.0, kd=40.0)
    plant.add_external_wrench(g["push_frame"], np.r_[force, np.zeros(3)],
                              0.01, g["push_duration"])
    data = plant.model.createData()
    h0 = pin.computeCentroidalMomentum(plant.model, data, plant.q,
                                       plant.v).linear.copy()
    applied = np.zeros(3)
    for _ in range(100):
        plant.step(ctrl(plant.q, plant.v))
        applied += plant.external_wrench[:3] * plant.dt
    h1 = pin.computeCentroidalMomentum(plant.model, data, plant.q,
                                       plant.v).linear.copy()
    np.testing.assert_allclose(applied, force * 0.05, rtol=1e-12)
    dv = (h1 - h0) / talos.mass
    # delta_v 0.5 m/s outward = to the right (-y) of the left stance foot;
    # what is left is the integrators' O(dt) error on a moving robot
    # (measured: 3.6e-4 m/s on the Pinocchio plant, 3e-5 on MuJoCo's)
    np.testing.assert_allclose(dv, [0.0, -0.5, 0.0], atol=1e-3)


def test_the_phases_land_at_their_fraction_of_the_swing(talos):
    campaign = PushSpec(protocol="ihmc").campaign()
    for phase, (kind, fraction) in push_ihmc.PHASES.items():
        g = dict(_group(campaign, phase), push_impulse=9.0)
        plan = _plan(talos, g)
        t0 = push_start(plan, g)
        t1 = t0 + g["push_duration"]
        if kind == "standing":
            assert t0 == 1.0
            assert plan.phase_at(t0).kind == plan.phase_at(t1).kind == \
                "double"
            continue
        swings = [p for p in plan.phases if p.kind == "single"]
        third = swings[2]
        assert third.swing_side == "right"
        if kind == "swing":
            # the push starts at the fraction of the swing, ends in it
            assert (t0 - third.t_start) / third.duration == \
                pytest.approx(fraction, abs=1e-12)
            assert plan.phase_at(t0) is third
            assert plan.phase_at(t1 - 1e-9) is third
        else:
            before = plan.phases[plan.phases.index(third) - 1]
            assert before.kind == "double"
            assert 0.5 * (t0 + t1) == pytest.approx(
                0.5 * (before.t_start + before.t_end))
            assert plan.phase_at(t0) is before
            assert plan.phase_at(t1 - 1e-9) is before


def _toml(tmp_path, step, extra=""):
    path = tmp_path / f"c{step}.toml"
    path.write_text(f"""
[campaign]
name = "ihmc"
[walk]
steps = 4
[push]
phases = ["swing", "transfer"]
directions = ["forward", "backward", "outward", "inward"]
swing_fractions = [0.5]
duration = 0.05
frame = "torso_2_link"
step = {step}
delta_v = [0.1, 0.2]
{extra}
""")
    return load_campaign(path)


@pytest.mark.parametrize("step, stance", [(3, "left"), (2, "right")])
def test_inward_points_to_the_stance_foot(talos, tmp_path, step, stance):
    campaign = _toml(tmp_path, step)
    for g in campaign.groups:
        assert g["push_stance_foot"] == stance
        plan = _plan(talos, g)
        swing = [p for p in plan.phases if p.kind == "single"][step - 1]
        assert swing.support == (stance,)
        foot = swing.footholds[stance]
        other = swing.swing_from.xy
        # the stance sole's left axis, and the side the stance foot is
        # on, seen from the swing foot
        left = np.array([-math.sin(foot.yaw), math.cos(foot.yaw)])
        ahead = np.array([math.cos(foot.yaw), math.sin(foot.yaw)])
        toward = math.copysign(1.0, float(left @ (foot.xy - other))) * left
        a = math.radians(g["push_direction_deg"])
        u = np.array([math.cos(a), math.sin(a)])
        expected = {"inward": toward, "outward": -toward,
                    "forward": ahead, "backward": -ahead}
        np.testing.assert_allclose(u, expected[g["push_direction"]],
                                   atol=1e-9)
        # a left stance foot is at +y of the right one
        assert toward[1] == (1.0 if stance == "left" else -1.0)
    # the closed form, with a turned stance foot
    assert relative_direction_deg("inward", "left", 30.0) == 120.0
    assert relative_direction_deg("inward", "right", 30.0) == 300.0
    assert relative_direction_deg("outward", "right", 0.0) == 90.0
    assert relative_direction_deg("backward", "right", 30.0) == 210.0
    # the impulses are delta_v x the model's mass
    assert campaign.impulses == pytest.approx(
        (0.1 * talos.mass, 0.2 * talos.mass))


def test_bad_protocol_inputs(tmp_path):
    _toml(tmp_path, 3)  # valid
    text = (tmp_path / "c3.toml").read_text()
    (tmp_path / "bad.toml").write_text(text.replace('"inward"]',
                                                    '"sideways"]'))
    with pytest.raises(InvalidConfig, match=r"\[push\] directions: "):
        load_campaign(tmp_path / "bad.toml")
    (tmp_path / "two.toml").write_text(text + "impulses = [1.0]\n")
    with pytest.raises(InvalidConfig, match="expected one of impulses, "
                       "delta_v or a \\[push.bisection\\] table, got "
                       "impulses and delta_v"):
        load_campaign(tmp_path / "two.toml")
    with pytest.raises(InvalidConfig, match="ihmc_phases"):
        PushSpec(protocol="ihmc", ihmc_phases=("swing-30",))
    with pytest.raises(InvalidConfig, match="--max-delta-v"):
        PushSpec(protocol="ihmc", max_delta_v=0.05)


def test_the_scan_tries_every_point_below_the_first_fall():
    # survived at 0-1, fell at 2, then 3 and 4 with beyond = 2
    assert scan_next(6, {}, 2) == [0]
    assert scan_next(6, {0: True, 1: True}, 2) == [2]
    assert scan_next(6, {0: True, 1: True, 2: False}, 2) == [3]
    assert scan_next(6, {0: True, 1: True, 2: False, 3: True}, 2) == [4]
    assert scan_next(6, {0: True, 1: True, 2: False, 3: True, 4: False},
                     2) == []
    assert scan_next(3, {0: True, 1: True, 2: True}, 0) == []


@pytest.mark.slow  # three trials of a 3-step walk, about 40 s
def test_a_small_map_on_a_short_walk(tmp_path):
    from wbc.app.campaign.runner import dask_client, run_campaign

    path = tmp_path / "map.toml"
    path.write_text("""
[campaign]
name = "ihmc_small"
[walk]
steps = 3
[push]
phases = ["swing"]
directions = ["outward"]
swing_fractions = [0.5]
duration = 0.05
frame = "torso_2_link"
step = 2
delta_v = [0.1, 0.2, 2.0]
scan_beyond = 0
""")
    campaign = load_campaign(path)
    (g,) = campaign.groups
    # step 2 swings the left foot: outward from the right stance foot is
    # to the left
    assert (g["push_stance_foot"], g["push_direction_deg"]) == ("right",
                                                               90.0)
    with dask_client(None, 0, lambda _: None) as client:
        run = run_campaign(campaign, tmp_path / "out", client=client,
                           log=lambda _: None)
    frame = run.frame.sort_values("push_impulse")
    assert len(frame) == 3
    np.testing.assert_allclose(frame["push_delta_v"], [0.1, 0.2, 2.0],
                               rtol=1e-12)
    np.testing.assert_allclose(frame["push_impulse"] / frame["robot_mass"],
                               [0.1, 0.2, 2.0], rtol=1e-12)
    # a 0.1 and 0.2 m/s push is walked through, upright; 2 m/s (180 N s
    # in 0.05 s) is not
    assert list(frame["survived"]) == [True, True, False]
    tilt = frame["max_tilt_after_push_deg"].to_numpy()
    assert (tilt[:2] < push_ihmc.MAX_TILT_DEG).all()
    assert (tilt[:2] >= frame["final_tilt_deg"].to_numpy()[:2] - 1e-9).all()
    assert frame["reason"].iloc[2] and tilt[2] > tilt[:2].max()
    (d,) = push_ihmc.limits(campaign, run.frame)
    assert (d["survived_up_to"], d["failed_at"]) == (0.2, 2.0)
    assert d["done"] and not d["survived_above"]
    assert d["tilted"] == [] and d["upright_up_to"] == 0.2
    assert d["max_tilt_deg"] == pytest.approx(tilt[:2].max())
    assert d["target"] == push_ihmc.TARGETS["outward"]
    assert "(target 0.6)" in push_ihmc.cell(d)
    # what bounded the fall: the step 2 m/s asks for is beyond the
    # robot's recovery reach, and the reach rule refused the rest
    reach = load_robot("talos_reduced").description.walking_limits\
        .max_recovery_step_length
    fall = d["first_fall"]
    assert fall["step_cut_rule"] == "reach"
    assert fall["step_cut_asked"] > reach > fall["step_cut_asked"] \
        - fall["step_cut"]
    assert fall["torque_limited_legs"]
    # 0.1 m/s: the ankle holds it (no step); 0.2 m/s: a step, whole
    assert math.isnan(frame["first_step_swing"].iloc[0])
    assert frame["first_step_swing"].iloc[1] > 0.0
    assert np.isnan(frame["step_cut"].iloc[:2]).all()


@pytest.mark.slow  # builds 80 walk plans, about 15 s
def test_the_campaign_file_holds_the_trials_of_the_command():
    # `wbc campaign campaigns/push_ihmc.toml` and `wbc push --protocol
    # ihmc --plant ENGINE` run the same trials (same ids, same results)
    from wbc.app.campaign.spec import trial_id

    campaign = load_campaign(
        Path(__file__).parent.parent / "campaigns" / "push_ihmc.toml")
    ids = {trial_id(dict(g, push_impulse=i)) for g in campaign.groups
           for i in campaign.impulses}
    command = set()
    for engine in ENGINES:
        # the file's trials are on the true state, as its doc's map
        c = PushSpec(protocol="ihmc", engine=engine,
                     state="true").campaign()
        assert c.impulses == campaign.impulses
        command |= {trial_id(dict(g, push_impulse=i)) for g in c.groups
                    for i in c.impulses}
    assert ids == command and len(ids) == 2 * 20 * 9


def test_the_map_reports_the_first_fall_and_what_was_survived_above():
    import pandas as pd

    from wbc.app.campaign.spec import group_id

    spec = PushSpec(protocol="ihmc", ihmc_phases=("swing-50",),
                    max_delta_v=0.5)
    campaign = spec.campaign()
    g = _group(campaign, "swing-50", "inward")
    # survived 0.1 (tilt 4 deg) and 0.2 (tilt 12 deg), fell at 0.3,
    # survived 0.4: one point past the first fall, as scanned
    rows = [dict(g, group_id=group_id(g), push_impulse=i, survived=ok,
                 outcome="survived" if ok else "fell",
                 reason="" if ok else "fell at t = 4 s", trial_id=str(i),
                 max_tilt_after_push_deg=tilt)
            for i, ok, tilt in zip(campaign.impulses[:4],
                                   (True, True, False, True),
                                   (4.0, 12.0, 30.0, 8.0))]
    lims = push_ihmc.limits(campaign, pd.DataFrame(rows))
    (d,) = [x for x in lims if x["direction"] == "inward"]
    assert (d["survived_up_to"], d["failed_at"]) == (0.2, 0.3)
    assert d["survived_up_to_impulse"] == pytest.approx(0.2 * campaign.mass)
    assert d["survived_above"] == [0.4] and d["done"]
    assert d["max_tilt_deg"] == 12.0 and d["tilted"] == [0.2]
    assert d["upright_up_to"] == 0.1
    assert (d["stance_foot"], d["direction_deg"]) == ("left", 90.0)
    text = push_ihmc.cell(d)
    assert text.startswith("0.2 m/s (18 N s), tilt 12 deg; tilt < 10 deg "
                           "up to 0.1 (target 0.3)")
    assert "[non-monotonic: survived 0.4]" in text
    # the directions not run are unfinished, with no limit
    others = [x for x in lims if x["direction"] != "inward"]
    assert all(not x["done"] and x["survived_up_to"] is None
               for x in others)


def test_the_push_response_is_read_from_the_adapter_and_the_window(talos):
    """``push_response``: steps from the adapter's records after the push;
    torques from the push's start to PUSH_RESPONSE_TIME after its end,
    leg joints apart from the rest (a fall's own collapse, later, is not
    counted)."""
    from wbc.control.outputs import ControllerStatistics
    from wbc.control.step_adaptation import Adaptation
    from wbc.planning.gaits import standing_plan
    from wbc.simulation.metrics import PUSH_RESPONSE_TIME, push_response

    def statistics(records):
        """A controller's run record with these adapter records."""
        return ControllerStatistics(
            qp_failures=0, qp_fallbacks=0, qp_holds=0, qp_cold_restarts=0,
            touchdown_delays=(), early_touchdowns=0, replans=(),
            replan_times=(), angular_recovery_ticks=0,
            step_adaptations=sum(r.adapted for r in records),
            adaptations_refused=sum(not r.adapted for r in records),
            adaptations=tuple(records), plan=standing_plan(talos, 1.0),
            com_reference=None)

    names = talos.joint_names
    knee = names.index("leg_left_4_joint")
    elbow = names.index("arm_right_4_joint")
    hip = names.index("leg_right_1_joint")
    t = np.round(np.arange(0.0, 3.0, 0.001), 6)
    tau = np.zeros((len(t), talos.n_actuated))
    t0, duration = 1.0, 0.05
    end = t0 + duration + PUSH_RESPONSE_TIME
    tau[(t >= 1.1) & (t < 1.2), knee] = talos.tau_max[knee]   # in
    tau[(t >= 1.1) & (t < 1.3), elbow] = -talos.tau_max[elbow]  # in
    tau[t > end + 0.01, hip] = talos.tau_max[hip]  # after: the collapse
    tau[t < t0 - 0.01, hip] = talos.tau_max[hip]   # before the push
    records = [
        Adaptation(0.5, "swing", 0.3, False, True, 0.3, 0.3, ""),  # before
        Adaptation(1.02, "swing", 0.4, False, True, 0.45, 0.45, ""),
        Adaptation(1.07, "swing", 0.25, True, True, 0.7, 0.55, "reach"),
        Adaptation(1.12, "swing", 0.2, True, False, 0.9, 0.55, "reach"),
    ]
    out = push_response({"t": t, "tau": tau}, talos, statistics(records),
                        t0, duration)
    assert out["torque_limited_legs"] == "leg_left_4_joint"
    assert out["torque_limited_upper"] == "arm_right_4_joint"
    window = (t >= t0) & (t <= end)
    assert out["torque_limited_legs_share"] == pytest.approx(
        np.count_nonzero((t >= 1.1) & (t < 1.2)) / np.count_nonzero(window))
    assert out["adaptations_refused"] == 1
    assert (out["first_step_swing"], out["first_step_shortest"]) == (0.4,
                                                                      False)
    # the first step whose whole shift was refused, not the largest cut
    assert out["step_cut_time"] == pytest.approx(0.07)
    assert (out["step_cut_asked"], out["step_cut_rule"]) == (0.7, "reach")
    assert out["step_cut"] == pytest.approx(0.15)
    text = push_ihmc.response(out)
    assert text == ("first step in 0.40 s; a 0.70 m step asked 0.07 s after "
                    "the push start, 0.15 m of it refused by the recovery "
                    "reach; leg torque at the limit "
                    f"{out['torque_limited_legs_share']:.0%} of the "
                    "response (leg_left_4); 1 upper-body joints at theirs")
    # no adapted step, nothing at a limit
    none = push_response({"t": t, "tau": np.zeros_like(tau)}, talos,
                         statistics([]), t0, duration)
    assert math.isnan(none["first_step_swing"]) and none["step_cut_rule"] == ""
    assert push_ihmc.response(none) == ("no step adapted; no leg joint at "
                                        "its torque limit")


def test_each_missed_cell_says_what_bounded_its_first_fall():
    import pandas as pd

    from wbc.app.campaign.spec import group_id

    spec = PushSpec(protocol="ihmc", ihmc_phases=("swing-50",),
                    max_delta_v=0.5)
    campaign = spec.campaign()
    g = _group(campaign, "swing-50", "inward")
    response = dict(adaptations_refused=0, first_step_swing=0.25,
                    first_step_shortest=True, step_cut_time=0.06,
                    step_cut_asked=0.33, step_cut=0.2,
                    step_cut_rule="crossing", torque_limited_legs="",
                    torque_limited_legs_share=0.0, torque_limited_upper="")
    rows = [dict(g, group_id=group_id(g), push_impulse=i, survived=ok,
                 outcome="survived" if ok else "fell", push_start=3.5,
                 fall_time=math.nan if ok else 4.3, trial_id=str(i),
                 reason="" if ok else "fell", max_tilt_after_push_deg=4.0)
            for i, ok in zip(campaign.impulses[:3], (True, True, False))]
    frame = pd.DataFrame(rows)
    # a store from before the response was recorded: no causes, no guess
    assert push_ihmc.limit_causes(push_ihmc.limits(campaign, frame)) == []
    frame = pd.DataFrame([dict(r, **response) for r in rows])
    causes = push_ihmc.limit_causes(push_ihmc.limits(campaign, frame))
    assert causes == [
        "- 50 % of swing, inward: fell at 0.3 m/s (0.80 s after the push "
        "start): first step in 0.25 s (the shortest swing); a 0.33 m step "
        "asked 0.06 s after the push start, 0.20 m of it refused by no "
        "crossing; no leg joint at its torque limit.", "",
        "First falls of the missed cells: 1; a step cut by no crossing in 1; "
        "the first "
        "step at the shortest swing in 1; no step adapted in 0; a leg joint "
        "at its torque limit in 0."]


def test_one_rule_for_a_joint_at_its_limit():
    """``at_limit`` per tick and ``joints_at_limit`` (the walk's warnings)
    agree: |value| >= 99 % of the limit, either sign."""
    from wbc.simulation.metrics import (
        AT_LIMIT_RATIO,
        at_limit,
        joints_at_limit,
    )

    limits = np.array([10.0, 20.0, 5.0])
    values = np.array([[9.9, 0.0, -4.9], [-9.0, -19.8, 0.0]])
    at = at_limit(values, limits)
    assert at.tolist() == [[True, False, False], [False, True, False]]
    names, peak = joints_at_limit(values, limits, ["a", "b", "c"])
    assert names == ["a", "b"] and peak == pytest.approx(0.99)
    assert AT_LIMIT_RATIO == 0.99
    assert joints_at_limit(np.zeros((0, 3)), limits, ["a", "b", "c"]) == (
        [], 0.0)
