"""Push-recovery settings of the controller, in the contact plant (slow).

Each setting of issue 20 kept on by default against a push that the robot
does not survive without it: the same 0.05 s torso push (``torso_2_link``,
IHMC's protocol) with the setting off falls, with the defaults it is
survived (no fall until 3 s after the push, base tilt under 15 deg there).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.app.config import Push, WalkConfig
from wbc.app.walk import build_walk

pytestmark = pytest.mark.slow

FRAME = "torso_2_link"


def _tilt_deg(q: np.ndarray) -> np.ndarray:
    x, y = q[:, 3], q[:, 4]
    return np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))


def _push(config: WalkConfig, t0: float):
    """Run until 3 s after the push at ``t0``: (fell, tilt at the end,
    the walk)."""
    walk = build_walk(config)
    walk.duration = t0 + 3.05
    rec = walk.recorder()
    _, reason = walk.simulate(recorder=rec)
    tilt = _tilt_deg(rec.trimmed()["q"])
    return bool(reason) or tilt[-1] >= 15.0, tilt, walk


def test_angular_momentum_recovery_holds_an_inward_push(talos):
    """0.3 m/s (27 N s) toward the stance foot at 80 % of the swing of
    step 3: the push on the torso also spins the body; without the
    recovery the ZMP is spent on the COG alone, the body keeps rolling and
    the robot falls; with it, the ZMP input is clamped so that the moment
    damping the spin fits in the support, the tilt stays small."""
    # centred at 80 % of the swing (3.2-4.0 s), like the campaigns' pushes
    push = Push(t=3.815, impulse=0.3 * pin.computeTotalMass(talos.model),
                direction_deg=90.0, duration=0.05, frame=FRAME)
    off = WalkConfig(steps=6, pushes=(push,),
                     controller={"angular_momentum_recovery": False})
    fell, _, _ = _push(off, push.t)
    assert fell
    fell, tilt, walk = _push(WalkConfig(steps=6, pushes=(push,)), push.t)
    assert not fell
    assert tilt.max() < 10.0
    # the extension acted: the clamp moved u at some ticks
    assert walk.controller.angular_recovery_ticks > 0
