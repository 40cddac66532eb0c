"""Whether the plant can simulate a loaded robot."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .description import description_error
from .robot_model import RobotModel


def check_simulable(robot: RobotModel, armature: float | None = None
                    ) -> None:
    """Check that the plant can simulate the model (a regular mass matrix).

    A massless body at the end of a chain (fingers without inertia) gives
    its joint a zero row in the joint-space mass matrix: forward dynamics
    then divides by zero and the plant state becomes non-finite.

    Args:
        robot: Loaded robot.
        armature: Armature added to every joint, in [kg m^2] (None: the
            description's ``[actuators] armature``).

    Raises:
        InvalidRobotDescription: Joints without inertia; the message names
            them and what to set.
    """
    desc = robot.description
    arm = desc.actuators.armature if armature is None else armature
    model = pin.Model(robot.model)
    model.armature = np.concatenate(
        [model.armature[:6], model.armature[6:] + arm])
    data = model.createData()
    M = pin.crba(model, data, robot.q_ref)
    diag = np.diag(M)[6:]
    scale = max(float(np.max(diag)), 1e-12)
    bad = [model.names[j] for j in range(2, model.njoints)
           if np.any(diag[model.idx_vs[j] - 6:
                          model.idx_vs[j] - 6 + model.nvs[j]]
                     < 1e-9 * scale)]
    if bad:
        description_error(
            desc.path, "actuators", "armature",
            f"the plant cannot simulate robot '{desc.name}': "
            f"{len(bad)} joints move bodies without mass or inertia "
            f"({', '.join(bad[:6])}{', ...' if len(bad) > 6 else ''}), "
            f"so the mass matrix is singular; expected armature > 0 "
            f"(e.g. armature = 0.01 kg m^2 in [actuators]), got {arm}")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        description_error(
            desc.path, "actuators", "armature",
            f"the plant cannot simulate robot '{desc.name}': its mass "
            f"matrix at the reference posture is not positive definite "
            f"(bodies without inertia); expected armature > 0 (e.g. "
            f"0.01 kg m^2 in [actuators]), got {arm}")
