"""Push-recovery settings of the controller, in the contact plant (slow).

Each setting of issue 20 kept on by default against a push that the robot
does not survive without it: the same 0.05 s torso push (``torso_2_link``,
IHMC's protocol) with the setting off falls, with the defaults it is
survived (no fall until 3 s after the push, base tilt under 15 deg there);
the angular-momentum and orientation recoveries against the base tilt they
remove. The settings that came before the generator bound
(``generator_bound``) are tested with it off, and the angular-momentum
recovery also with the orientation recovery off
(``[controller.orientation_recovery] weight = 0``), each on its own: with
the later ones on, they alone hold the pushes below.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.config import Push, WalkConfig
from wbc.app.walk import build_walk
from wbc.geometry import tilt_of_quaternion
from wbc.planning import gaits
from wbc.planning.footstep_plan import OTHER_SIDE

pytestmark = pytest.mark.slow

FRAME = "torso_2_link"
#: The orientation recovery off: the torso and base tasks at their
#: ``[controller.qp]`` weights on every tick.
NO_ORIENTATION = {"orientation_recovery": {"weight": 0.0}}
#: The generator bound off: (16) runs from its own state on clamped ticks.
NO_BOUND = {"generator_bound": False}
#: The step adapter's measured growth off (the controller before it).
NO_GROWTH = {"step_adaptation": {"measured_growth": False}}


def _tilt_deg(q: np.ndarray) -> np.ndarray:
    return np.degrees(tilt_of_quaternion(q[:, 3:7]))


def _push(config: WalkConfig, t0: float):
    """Run until 3 s after the push at ``t0``: (fell, tilt at the end,
    the walk).

    On the true state: each strategy's twin (off: falls, on: holds) is
    measured on the controller apart from the estimator, as the maps of
    docs/robustness.md (the estimate's maps are beside them there).
    """
    walk = build_walk(dataclasses.replace(config, state="true"))
    rec = walk.recorder()
    _, reason = walk.simulate(recorder=rec, until=t0 + 3.05)
    tilt = _tilt_deg(rec.trimmed()["q"])
    return bool(reason) or tilt[-1] >= 15.0, tilt, walk


def test_angular_momentum_recovery_keeps_an_inward_push_upright(talos):
    """0.3 m/s (27 N s) toward the stance foot at 80 % of the swing of
    step 3: the push on the torso also spins the body. Without the
    recovery the ZMP is spent on the COG alone and the body keeps rolling:
    since the adapter's timing lag the steps still catch it, but the base
    tilts past 15 deg; with it, the ZMP input is clamped so that the
    moment damping the spin fits in the support, and the tilt stays under
    10 deg (7.9 against 19.3 deg when measured)."""
    # centred at 80 % of the swing (3.2-4.0 s), like the campaigns' pushes
    push = Push(t=3.815, impulse=0.3 * pin.computeTotalMass(talos.model),
                direction_deg=90.0, duration=0.05, frame=FRAME)
    off = WalkConfig(steps=6, pushes=(push,),
                     controller={"angular_momentum": {"enabled": False},
                                 **NO_ORIENTATION, **NO_BOUND})
    fell, tilt_off, _ = _push(off, push.t)
    assert not fell
    assert tilt_off.max() > 15.0
    on = WalkConfig(steps=6, pushes=(push,),
                    controller={**NO_ORIENTATION, **NO_BOUND})
    fell, tilt, walk = _push(on, push.t)
    assert not fell
    assert tilt.max() < 10.0
    # the extension acted: the clamp moved u at some ticks
    assert walk.controller.statistics().angular_recovery_ticks > 0


def test_angular_momentum_recovery_holds_a_forward_push_early_in_the_swing(
        talos):
    """0.6 m/s (54 N s) forward at 20 % of the swing of step 3: the push
    pitches the body forward; without the recovery the robot falls despite
    its adapted steps, with it the steps hold (the later settings off: the
    measured growth alone now holds this push)."""
    push = Push(t=3.335, impulse=0.6 * pin.computeTotalMass(talos.model),
                direction_deg=0.0, duration=0.05, frame=FRAME)
    off = WalkConfig(steps=6, pushes=(push,),
                     controller={"angular_momentum": {"enabled": False},
                                 **NO_ORIENTATION, **NO_BOUND, **NO_GROWTH})
    fell, _, _ = _push(off, push.t)
    assert fell
    on = WalkConfig(steps=6, pushes=(push,),
                    controller={**NO_ORIENTATION, **NO_BOUND, **NO_GROWTH})
    fell, _, walk = _push(on, push.t)
    assert not fell
    assert walk.controller.statistics().step_adaptations >= 1
    assert walk.controller.statistics().angular_recovery_ticks > 0


def _standing_plan(talos):
    """The campaigns' standing plan: 6 s of double support, then steps."""
    return gaits.in_place_plan(talos, duration=9.2,
                               timing=gaits.Timing(0.8, 0.3, 6.0))


def _ihmc_push(talos, t: float, delta_v: float, direction_deg: float):
    """IHMC's push: 0.05 s on the torso, ``delta_v`` [m/s] times the mass."""
    return Push(t=t, impulse=delta_v * pin.computeTotalMass(talos.model),
                direction_deg=direction_deg, duration=0.05, frame=FRAME)


def _standing_ihmc_push(talos, delta_v: float, direction_deg: float,
                        controller: dict | None = None):
    """IHMC's push at 1 s of the standing plan: ``_push``'s (fell, tilt,
    walk), with ``controller`` settings (None: the defaults)."""
    push = _ihmc_push(talos, 1.0, delta_v, direction_deg)
    return _push(WalkConfig(plan=_standing_plan(talos), pushes=(push,),
                            controller=controller or {}), push.t)


def _standing_torso_push(talos):
    """The issue's standing case: 30 N s backward at the torso over 0.1 s
    at 1 s; ``config(controller)`` and the push."""
    plan = _standing_plan(talos)
    push = Push(t=1.0, impulse=30.0, direction_deg=180.0, duration=0.1,
                frame=FRAME)

    def config(controller):
        return WalkConfig(plan=plan, pushes=(push,), controller=controller)

    return config, push


def test_orientation_recovery_holds_the_standing_torso_push_of_issue_20(
        talos):
    """The issue's case, 30 N s backward at the torso, standing. Without
    the orientation recovery the capture point stays inside the soles (no
    step is triggered) while u is clamped at the heels; the generator (16)
    winds up forward (its COG about 10 cm ahead of the real one 0.4 s
    later), the COG task, weighted 200 times the torso's, pulls the body
    that way and the base pitches over 30 deg. With it (the default) the
    torso and base tasks weigh 10 times more while the capture point is
    in the support: the body is held upright, the COG goes back with the
    push, a recovery step comes and the tilt stays under 10 deg (6.8 deg
    when measured)."""
    config, push = _standing_torso_push(talos)
    fell, _, walk = _push(config({**NO_ORIENTATION, **NO_BOUND}), push.t)
    assert fell
    assert walk.controller.statistics().step_adaptations == 0
    fell, tilt, walk = _push(config(NO_BOUND), push.t)
    assert not fell
    assert tilt.max() < 10.0
    assert walk.controller.statistics().step_adaptations >= 1


def test_orientation_recovery_keeps_an_inward_push_in_transfer_upright(
        talos):
    """0.3 m/s (27 N s) toward the stance foot in the double support after
    step 3: both survive, but without the orientation recovery the QP
    spends the torso and base tasks on the COG and the base rolls past
    10 deg (14.7 deg when measured); with it, under 10 deg (3.8)."""
    # centred on the double support after the swing of step 3 (4.0-4.3 s)
    push = Push(t=4.125, impulse=0.3 * pin.computeTotalMass(talos.model),
                direction_deg=90.0, duration=0.05, frame=FRAME)
    off = WalkConfig(steps=6, pushes=(push,),
                     controller={**NO_ORIENTATION, **NO_BOUND})
    fell, tilt_off, _ = _push(off, push.t)
    assert not fell
    assert tilt_off.max() > 10.0
    fell, tilt, walk = _push(WalkConfig(steps=6, pushes=(push,),
                                        controller=NO_BOUND), push.t)
    assert not fell
    assert tilt.max() < 10.0
    assert walk.controller.statistics().step_adaptations >= 1


def test_anti_windup_holds_the_standing_torso_push_of_issue_20(talos):
    """The same standing case with the orientation recovery off: with
    ``generator_anti_windup`` (an option, off by default) the generator
    stays at the real COG instead, a recovery step comes and the tilt
    stays under 10 deg."""
    config, push = _standing_torso_push(talos)
    fell, _, _ = _push(config({**NO_ORIENTATION, **NO_BOUND}), push.t)
    assert fell
    fell, tilt, walk = _push(
        config({"generator_anti_windup": True, **NO_ORIENTATION,
                **NO_BOUND}), push.t)
    assert not fell
    assert tilt.max() < 10.0
    assert walk.controller.statistics().step_adaptations >= 1


def test_timing_lag_catches_an_inward_push_early_in_the_swing(talos):
    """0.3 m/s (27 N s) toward the stance foot at 20 % of the swing of
    step 3: the capture point leaves the stance sole's outer edge, the
    swing foot may not come closer, so the adapter lands it sooner. A
    sooner touchdown at the planned foothold is a step too long for the
    time taken: without the timing lag the body, left behind the next
    footholds, falls backward 1.2 s after the push; with it the footholds
    come back by the reference capture point's travel skipped, the left
    foot steps outward next and the robot walks on with the base tilted
    under 10 deg."""
    # centred at 20 % of the swing (3.2-4.0 s), like the campaigns' pushes
    push = Push(t=3.335, impulse=0.3 * pin.computeTotalMass(talos.model),
                direction_deg=90.0, duration=0.05, frame=FRAME)
    off = WalkConfig(steps=6, pushes=(push,),
                     controller={"step_adaptation": {"timing_lag": False}})
    fell, _, _ = _push(off, push.t)
    assert fell
    fell, tilt, walk = _push(WalkConfig(steps=6, pushes=(push,)), push.t)
    assert not fell
    assert tilt.max() < 10.0
    ctl = walk.controller
    assert ctl.statistics().step_adaptations >= 1
    # the left (stance) foot stepped outward: the walk goes on more than
    # 5 cm to the left of its planned line (feet at y = +-0.085 m)
    assert ctl.state.anchor["left"].translation[1] > 0.085 + 0.05


def test_generator_bound_absorbs_a_small_backward_push_at_mid_swing(talos):
    """0.2 m/s (18 N s) backward at mid swing of step 3: u is clamped at
    the stance heel for 0.25 s while the reference walks on. Without the
    bound the generator (16) runs ahead (its COG 9 cm ahead of the real
    one, past the reference, when the clamp lets go), the COG task pulls
    the body after it through the heel, the base pitches forward past
    15 deg and the robot falls over its next steps. With it (the default)
    the generator stays between the real and the reference COG: the ankle
    alone absorbs the push, no step is adapted and the tilt stays under
    10 deg (4.3 deg when measured)."""
    # centred at mid swing (3.2-4.0 s), like the campaigns' pushes
    push = Push(t=3.575, impulse=0.2 * pin.computeTotalMass(talos.model),
                direction_deg=180.0, duration=0.05, frame=FRAME)
    off = WalkConfig(steps=6, pushes=(push,),
                     controller={"generator_bound": False})
    fell, tilt_off, _ = _push(off, push.t)
    assert fell or tilt_off.max() > 15.0
    fell, tilt, walk = _push(WalkConfig(steps=6, pushes=(push,)), push.t)
    assert not fell
    assert tilt.max() < 10.0
    assert walk.controller.statistics().step_adaptations == 0
    assert walk.controller.centroidal.zmp_controller.bound_generator


def _longest_step(plan) -> float:
    """Largest distance between stance and target sole centres of a
    plan's steps, in [m]."""
    out = 0.0
    for ph in plan.phases:
        if ph.kind == "single":
            stance = ph.footholds[OTHER_SIDE[ph.swing_side]]
            d = plan.sole_center(ph.swing_to) - plan.sole_center(stance)
            out = max(out, float(np.hypot(d[0], d[1])))
    return out


def test_recovery_reach_catches_an_outward_standing_push(talos):
    """0.6 m/s (54 N s) to the right (outward of the plan's first stance
    foot) at the torso, standing: the right foot must step about half a
    metre. Held to the plan's reach (``max_step_length`` 0.4 m,
    ``recovery_reach`` off) the step lands short and the robot falls;
    with the whole leg (``max_recovery_step_length`` 0.55 m of Talos,
    the default) the step reaches beyond 0.4 m and the robot stands with
    the base tilted under 10 deg (6.5 deg when measured)."""
    limits = talos.description.walking_limits
    assert limits.max_recovery_step_length > limits.max_step_length
    fell, _, walk = _standing_ihmc_push(
        talos, 0.6, 270.0, {"step_adaptation": {"recovery_reach": False}})
    assert fell
    assert _longest_step(walk.controller.state.plan) <= limits.max_step_length
    # the adapter's record says what bounded it: the recovery step asked
    # for more than the plan's reach, and the reach rule cut it there
    short = walk.controller.statistics().adaptations[0]
    assert short.kind == "recovery step" and short.adapted
    assert short.refused_by == "reach"
    assert short.taken <= limits.max_step_length < short.asked
    fell, tilt, walk = _standing_ihmc_push(talos, 0.6, 270.0)
    assert not fell
    assert tilt.max() < 10.0
    ctl = walk.controller
    assert ctl.statistics().step_adaptations >= 1
    assert (limits.max_step_length < _longest_step(ctl.state.plan)
            <= limits.max_recovery_step_length + 1e-9)
    # the same trigger (same state until then) asks the same step; the
    # whole leg takes more of it
    first = ctl.statistics().adaptations[0]
    assert (first.t, first.kind) == (short.t, short.kind)
    assert first.asked == pytest.approx(short.asked, abs=1e-6)
    assert (limits.max_step_length < first.taken
            <= limits.max_recovery_step_length + 1e-9)


def test_generator_bound_alone_holds_the_standing_torso_push_of_issue_20(
        talos):
    """The issue's standing case with the orientation recovery off: the
    wound-up generator is what tips the body over (see the orientation
    recovery's test); with the bound it stays between the real and the
    reference COG, and the ankles hold the push without a step (base tilt
    12.7 deg at most when measured, against a fall at 30 deg)."""
    config, push = _standing_torso_push(talos)
    fell, _, _ = _push(config({**NO_ORIENTATION, **NO_BOUND}), push.t)
    assert fell
    fell, tilt, walk = _push(config(NO_ORIENTATION), push.t)
    assert not fell
    assert tilt.max() < 15.0
    assert walk.controller.statistics().step_adaptations == 0


def test_measured_growth_catches_the_standing_forward_push_it_underrated(
        talos):
    """0.5 m/s (45 N s) forward at the torso over 0.05 s, standing (the
    IHMC map's standing forward cell, which fell at 0.5 and survived 0.6).
    With the model's ankle share alone the recovery swing is moved five
    times while it flies (the error outgrows each prediction), its last
    retarget whips the leg, the stance hip and the arms reach their torque
    limits, the measured ZMP leaves the toe and the robot falls. Counting
    on what the error's growth shows the ankle holds
    (``measured_growth``, the default) the first retarget in
    flight already asks for the whole step and takes a shorter swing: the
    foot lands 0.48 m ahead at 1.48 s (without it: chased from 0.34 to
    0.48 m, landing at 1.62 s), 3 adaptations instead of 10, survived
    with 11.9 deg of tilt (when measured)."""
    fell, _, _ = _standing_ihmc_push(
        talos, 0.5, 0.0, {"step_adaptation": {"measured_growth": False}})
    assert fell
    fell, tilt, walk = _standing_ihmc_push(talos, 0.5, 0.0)
    assert not fell
    assert walk.controller.statistics().step_adaptations > 0
    assert walk.controller.config.step_adaptation.measured_growth
