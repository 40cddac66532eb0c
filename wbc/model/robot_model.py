"""A loaded robot: its Pinocchio models and the description they came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidRobotDescription
from .description import RobotDescription


@dataclass
class RobotModel:
    """A robot's Pinocchio models and the description they came from.

    Attributes:
        description: The parsed ``robots/<name>.toml``.
        model: Pinocchio model with a free-flyer root; its
            ``effortLimit`` and ``velocityLimit`` include the
            description's ``[actuators]`` limits.
        collision_model: Collision geometries.
        visual_loader: Builds the visual geometries (the meshes, read on
            first use of :attr:`visual_model`: only the views need them).
        q_ref: Reference posture (e.g. half-sitting), shape (nq,).
        sole_frame_ids: Frame id per side.
    """

    description: RobotDescription
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_loader: Callable[[], pin.GeometryModel] = field(repr=False)
    q_ref: np.ndarray
    sole_frame_ids: dict[str, int]
    _visual: pin.GeometryModel | None = field(default=None, init=False,
                                              repr=False)

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometries (meshes), built on first use and kept."""
        if self._visual is None:
            self._visual = self.visual_loader()
        return self._visual

    @property
    def name(self) -> str:
        """Robot name."""
        return self.description.name

    @property
    def mass(self) -> float:
        """Total mass, in [kg]."""
        return float(sum(i.mass for i in self.model.inertias))

    @property
    def nq(self) -> int:
        """Configuration size."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Velocity size (6 for the free flyer plus the joints)."""
        return self.model.nv

    @property
    def n_actuated(self) -> int:
        """Number of actuated joint velocities (``nv - 6``)."""
        return self.model.nv - 6

    @property
    def tau_max(self) -> np.ndarray:
        """Joint torque limits, in [N.m]. Shape (nv - 6,).

        The URDF's, replaced where ``[actuators.torque_limits]`` says.
        """
        return np.asarray(self.model.effortLimit[6:], dtype=float).copy()

    @property
    def joint_names(self) -> list[str]:
        """Actuated joint names, in the order of :attr:`tau_max`."""
        return list(self.model.names)[2:]

    @property
    def leg_joints(self) -> np.ndarray:
        """Which actuated joints carry a sole. Shape (nv - 6,), bool.

        A joint carries a sole when it lies on the chain from the base to
        a sole frame.
        """
        out = np.zeros(self.n_actuated, dtype=bool)
        for fid in self.sole_frame_ids.values():
            for j in self.model.supports[self.model.frames[fid].parentJoint]:
                idx = self.model.joints[j].idx_v - 6
                nv = self.model.joints[j].nv
                if idx >= 0:
                    out[idx:idx + nv] = True
        return out

    @property
    def velocity_max(self) -> np.ndarray:
        """Joint velocity limits, in [rad/s]. Shape (nv - 6,)."""
        return np.asarray(self.model.velocityLimit[6:], dtype=float).copy()

    def frame_id(self, name: str) -> int:
        """Id of a frame by name.

        Raises:
            InvalidRobotDescription: Unknown frame (the message lists the
                body frames).
        """
        if not self.model.existFrame(name):
            names = [f.name for f in self.model.frames
                     if f.type == pin.FrameType.BODY]
            raise InvalidRobotDescription(
                f"Robot '{self.name}' has no frame '{name}'; body frames "
                f"are {names}")
        return self.model.getFrameId(name)

    def reference_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Reference posture standing on flat ground at rest.

        The base height is shifted so that the lower sole touches z = 0.

        Returns:
            ``(q, v)`` of shapes (nq,) and (nv,).
        """
        q = self.q_ref.copy()
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        zmin = min(data.oMf[i].translation[2]
                   for i in self.sole_frame_ids.values())
        q[2] -= zmin
        return q, np.zeros(self.model.nv)

    def nominal_com_height(self) -> float:
        """The nominal CoM height above the soles, in [m].

        The description's ``[walking] com_height``, else the CoM height
        of :meth:`reference_state`.
        """
        height = self.description.walking_limits.com_height
        if height is not None:
            return float(height)
        q, _ = self.reference_state()
        return float(pin.centerOfMass(self.model, self.model.createData(),
                                      q)[2])
