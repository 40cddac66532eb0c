"""The survival rule: one judgement of a walk's end."""

import math

import numpy as np
import pinocchio as pin

from wbc.app.campaign.spec import SPEC_KEYS, WalkTable
from wbc.simulation.survival import SurvivalRule


def _log(tilt_deg: float, height: float) -> dict[str, np.ndarray]:
    """A two-tick log: upright at 1 m, then tilted about x at ``height``."""
    q0 = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    quat = pin.Quaternion(pin.AngleAxis(math.radians(tilt_deg),
                                        np.array([1.0, 0.0, 0.0])))
    q1 = np.r_[0.0, 0.0, height, quat.coeffs()]
    return {"t": np.array([0.0, 1.0]), "q": np.array([q0, q1])}


def test_judge_tilt_height_and_fall():
    rule = SurvivalRule()
    ok = rule.judge(_log(14.0, 0.81))
    assert ok.survived and ok.reason == ""
    assert math.isclose(ok.final_tilt_deg, 14.0, rel_tol=1e-9)
    assert math.isclose(ok.final_height_ratio, 0.81)
    tilted = rule.judge(_log(16.0, 0.95))
    assert tilted.outcome == "fell"
    assert tilted.reason == "base tilt 16.0 deg at the end (>= 15)"
    sunk = rule.judge(_log(1.0, 0.79))
    assert sunk.reason == "base height 79% of its start at the end (< 80%)"
    fell = rule.judge(_log(1.0, 0.95), "base tilt 31.0 deg over 30 deg")
    assert (fell.outcome, fell.reason) == (
        "fell", "base tilt 31.0 deg over 30 deg")
    assert SurvivalRule(max_tilt_deg=20.0).judge(_log(16.0, 0.95)).survived


def test_campaigns_take_the_rules_defaults():
    rule = SurvivalRule()
    table = WalkTable()
    assert (table.max_tilt_deg, table.min_height_ratio) == (
        rule.max_tilt_deg, rule.min_height_ratio)
    assert (SPEC_KEYS["max_tilt_deg"], SPEC_KEYS["min_height_ratio"]) == (
        rule.max_tilt_deg, rule.min_height_ratio)
