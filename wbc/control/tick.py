r"""The tick's one Pinocchio pass, in the compiled core.

:func:`make_tick` rebuilds a Pinocchio model, joint by joint and frame by
frame (so that frame ids agree with the Python model's), inside the
compiled core ``wbc.control._assembly`` (C++ in ``src/core/tick.hpp``,
built by ``pip install``) and returns its :class:`Tick`: the model, its
one data and the measured state. Every task and constraint of the QP,
built-in or written in Python, reads that one data:

* ``tick.update(q, v)``: ``computeAllTerms`` and the CoM bias acceleration
  (the tick's only Pinocchio pass; ``tick.passes`` counts them);
* ``tick.M`` (nv, nv), ``tick.nle`` (nv,), ``tick.com``, ``tick.vcom``,
  ``tick.acom`` (3,), ``tick.Jcom`` (3, nv), ``tick.Ag`` (6, nv),
  ``tick.hg``, ``tick.dhg`` (6,) [linear; angular], ``tick.q``,
  ``tick.v``: read-only views of the core's memory, valid until the next
  update;
* ``tick.frame_rotation(fid)`` (3, 3), ``tick.frame_translation(fid)``
  (3,), ``tick.frame_jacobian(fid)`` (6, nv),
  ``tick.frame_velocity(fid)``, ``tick.frame_acceleration(fid)`` (6,)
  [linear; angular] (classical acceleration at zero joint acceleration),
  all ``pin.LOCAL_WORLD_ALIGNED``, computed on first use in a tick.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidConfig
from ._assembly import PINOCCHIO_VERSION, Tick

__all__ = ["JOINT_KINDS", "PINOCCHIO_VERSION", "Tick", "copy_model",
           "make_tick", "frame_placement"]

#: Joint kinds the core rebuilds (Pinocchio shortname -> kind).
JOINT_KINDS = {"JointModelFreeFlyer": 0, "JointModelRX": 1,
               "JointModelRY": 2, "JointModelRZ": 3,
               "JointModelRevoluteUnaligned": 4}


def make_tick(model: pin.Model) -> Tick:
    """The core's copy of a model (a free flyer, then revolute joints).

    Args:
        model: Pinocchio model with its armature (not kept).

    Returns:
        The tick, at the neutral configuration until its first update.

    Raises:
        InvalidConfig: The first joint is not a free flyer, or a joint is
            of a kind the core does not rebuild.
    """
    tick = Tick(np.array(model.gravity.linear))
    copy_model(tick, model)
    tick.finalize(np.array(model.armature))
    return tick


def copy_model(target: Any, model: pin.Model) -> None:
    """A model's joints, inertias and frames into a core object.

    ``target`` is a core object with ``add_joint`` and ``add_frame``
    (:class:`Tick`, the estimator's ``EstimatorCore``); frames are added
    in the model's order, so that frame ids agree.

    Raises:
        InvalidConfig: The first joint is not a free flyer, or a joint is
            of a kind the core does not rebuild.
    """
    if model.njoints < 2 or \
            model.joints[1].shortname() != "JointModelFreeFlyer":
        raise InvalidConfig(
            "Expected a model whose first joint is a free flyer")
    for j in range(1, model.njoints):
        jm = model.joints[j]
        name = jm.shortname()
        kind = JOINT_KINDS.get(name)
        if kind is None or (j > 1 and kind == 0):
            raise InvalidConfig(
                f"Joint '{model.names[j]}' is a {name}, expected one of "
                f"{sorted(JOINT_KINDS)[1:]}")
        axis = np.array(jm.extract().axis) if kind == 4 else np.zeros(3)
        Y = model.inertias[j]
        target.add_joint(kind, int(model.parents[j]),
                         model.jointPlacements[j].homogeneous, axis,
                         float(Y.mass), np.array(Y.lever),
                         np.array(Y.inertia), str(model.names[j]))
    for f in range(1, model.nframes):
        fr = model.frames[f]
        target.add_frame(str(fr.name), int(fr.parentJoint),
                         int(fr.parentFrame), fr.placement.homogeneous,
                         int(fr.type))


def frame_placement(tick: Tick, frame_id: int) -> pin.SE3:
    """A frame's pose at the tick, frame to world (a new ``pin.SE3``)."""
    return pin.SE3(np.array(tick.frame_rotation(frame_id)),
                   np.array(tick.frame_translation(frame_id)))
