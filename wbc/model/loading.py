"""A robot description turned into Pinocchio models: :func:`load_robot`.

The URDF is read from its installed package with a free-flyer root, the
reference posture comes from the SRDF or the ``[posture]`` table, the
sole frames the description defines are added (and moved by the feet's
rectangle offsets), the ``[actuators]`` limits replace the URDF's, and
the result is checked for the plant
(:func:`~wbc.model.checks.check_simulable`).
"""

from __future__ import annotations

import fnmatch
import importlib.metadata
import re
from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidRobotDescription, RobotDataMissing
from .checks import check_simulable
from .description import SIDES, RobotDescription, description_error
from .reach import RECOVERY_SHARE, recovery_reach, straight_leg_reach
from .registry import find_description
from .robot_model import RobotModel


def package_share_dir(desc: RobotDescription) -> Path:
    """Folder that ``package://`` URIs of the robot's URDF refer to.

    Raises:
        RobotDataMissing: The distribution is not installed.
    """
    try:
        dist = importlib.metadata.distribution(desc.package)
    except importlib.metadata.PackageNotFoundError:
        raise RobotDataMissing(
            f"Robot '{desc.name}' needs the Python package "
            f"'{desc.package}': install it with `pip install "
            f"{desc.package}`") from None
    return Path(str(dist.locate_file(desc.share)))


def package_root(urdf: Path) -> Path:
    """Folder that the ``package://`` URIs of a URDF file resolve against.

    The URDF's first ``package://NAME/`` names its package: the folder
    above the nearest ancestor of the file called ``NAME``. A URDF that
    names no package (or lies outside it) resolves against its own
    folder.

    Args:
        urdf: The URDF file.
    """
    urdf = Path(urdf).resolve()
    found = re.search(r"package://([^/\"'\s]+)/", urdf.read_text())
    if found:
        for folder in urdf.parents:
            if folder.name == found.group(1):
                return folder.parent
    return urdf.parent


def urdf_location(desc: RobotDescription) -> tuple[Path, Path]:
    """The description's URDF file and its ``package://`` root.

    Raises:
        RobotDataMissing: The package or the URDF is missing.
    """
    if desc.urdf_path is not None:
        urdf = desc.urdf_path
        if not urdf.is_file():
            raise RobotDataMissing(
                f"Robot '{desc.name}': URDF {urdf} not found (urdf_file "
                f"is relative to {desc.path.parent})")
        return urdf, package_root(urdf)
    share = package_share_dir(desc)
    urdf = share / desc.urdf
    if not urdf.is_file():
        raise RobotDataMissing(
            f"Robot '{desc.name}': file {urdf} not found in package "
            f"'{desc.package}' (expected {desc.package} to ship it; "
            f"check its version)")
    return urdf, share


def _joint_names(model: pin.Model) -> list[str]:
    return list(model.names)[2:]


def _posture_from_table(desc: RobotDescription,
                        model: pin.Model) -> np.ndarray:
    """Neutral configuration with the ``[posture]`` angles set."""
    q = pin.neutral(model)
    for jn, angle in desc.posture.items():
        if not model.existJointName(jn):
            description_error(
                desc.path, "posture", jn,
                f"expected a joint of the URDF, got '{jn}'; joints are "
                f"{_joint_names(model)}")
        j = model.getJointId(jn)
        if model.nqs[j] != 1:
            description_error(
                desc.path, "posture", jn,
                f"expected a one-degree-of-freedom joint, got "
                f"{model.joints[j].shortname()}")
        q[model.idx_qs[j]] = angle
    return q


def _reference_posture(desc: RobotDescription, model: pin.Model,
                       share: Path) -> np.ndarray:
    if not desc.reference_posture:
        return _posture_from_table(desc, model)
    srdf = desc.srdf_path or share / desc.srdf
    if not srdf.is_file():
        raise RobotDataMissing(
            f"Robot '{desc.name}': SRDF {srdf} not found ("
            + (f"srdf_file is relative to {desc.path.parent})"
               if desc.srdf_file else
               f"expected {desc.package} to ship it; check its version)"))
    pin.loadReferenceConfigurations(model, str(srdf), False)
    try:
        return np.array(model.referenceConfigurations[
            desc.reference_posture])
    except (KeyError, IndexError):
        raise InvalidRobotDescription(
            f"Robot '{desc.name}': SRDF {srdf} has no reference "
            f"configuration '{desc.reference_posture}'") from None


def _set_sole_frames(desc: RobotDescription, model: pin.Model) -> None:
    """Add the sole frames the description defines; apply the offsets."""
    for side in SIDES:
        sole = desc.soles[side]
        table = f"soles.{side}"
        if sole.parent:
            if not model.existFrame(sole.parent):
                description_error(
                    desc.path, table, "parent",
                    f"expected a frame of the URDF, got "
                    f"'{sole.parent}'; body frames are "
                    f"{[f.name for f in model.frames if f.type == pin.FrameType.BODY]}")  # noqa: E501
            if model.existFrame(sole.frame):
                description_error(
                    desc.path, table, "frame",
                    f"expected a new frame name with parent = "
                    f"'{sole.parent}', got '{sole.frame}', which the "
                    "URDF already has (drop parent to use it)")
            pid = model.getFrameId(sole.parent)
            parent = model.frames[pid]
            local = pin.SE3(pin.rpy.rpyToMatrix(*sole.rpy),
                            np.array(sole.translation))
            model.addFrame(pin.Frame(
                sole.frame, parent.parentJoint, pid,
                parent.placement * local, pin.FrameType.OP_FRAME))
        elif sole.translation != (0.0, 0.0, 0.0) or \
                sole.rpy != (0.0, 0.0, 0.0):
            description_error(
                desc.path, table, "parent",
                "expected parent (the frame translation and rpy are "
                "given in) with translation or rpy, got none")
        elif not model.existFrame(sole.frame):
            description_error(
                desc.path, table, "frame",
                f"expected a frame of the URDF, got '{sole.frame}' (a "
                "URDF without sole frames needs parent, translation "
                "and rpy to define one)")
        offset = desc.sole_offsets.get(side)
        if offset is not None and np.any(offset != 0.0):
            fr = model.frames[model.getFrameId(sole.frame)]
            shift = pin.SE3(np.eye(3), np.array([*offset, 0.0]))
            fr.placement = fr.placement * shift
            model.frames[model.getFrameId(sole.frame)] = fr


def _set_limits(desc: RobotDescription, model: pin.Model) -> None:
    """Apply ``[actuators.torque_limits]`` and ``velocity_limits``."""
    names = _joint_names(model)
    for table, array in (("torque_limits", "effortLimit"),
                         ("velocity_limits", "velocityLimit")):
        values = np.array(getattr(model, array))
        for pattern, limit in getattr(desc.actuators, table).items():
            hits = fnmatch.filter(names, pattern)
            if not hits:
                description_error(
                    desc.path, f"actuators.{table}", pattern,
                    f"expected a joint name or pattern matching joints "
                    f"of the model, got '{pattern}'; joints are {names}")
            for jn in hits:
                j = model.getJointId(jn)
                iv, nv = model.idx_vs[j], model.nvs[j]
                values[iv:iv + nv] = float(limit)
        setattr(model, array, values)
        missing = [jn for jn in names
                   if np.any(values[model.idx_vs[model.getJointId(jn)]:
                                    model.idx_vs[model.getJointId(jn)]
                                    + model.nvs[model.getJointId(jn)]]
                             <= 0)]
        if missing:
            key = "torque_limits" if array == "effortLimit" else table
            description_error(
                desc.path, f"actuators.{key}", missing[0],
                f"expected a {'torque' if key == 'torque_limits' else 'velocity'} "  # noqa: E501
                f"limit > 0 for every joint, got none (0 in the URDF) "
                f"for {len(missing)} joints {missing}: set them in "
                f"[actuators.{key}] (names or patterns, e.g. "
                f"'{missing[0]}' = 1.0)")


def load_robot(name: str,
               locked_joints: Sequence[str] = ()) -> RobotModel:
    """Load a robot by name with a free-flyer root.

    Args:
        name: Description name, e.g. ``"talos_reduced"``.
        locked_joints: Joints to lock at the reference posture (e.g. the
            arms), removed from the model.

    Returns:
        The robot's models.

    Raises:
        UnknownRobot: No description of that name.
        RobotDataMissing: The package or one of its files is missing.
        InvalidRobotDescription: Description inconsistent with the URDF,
            or a model the plant cannot simulate.
    """
    desc = find_description(name)
    urdf, share = urdf_location(desc)
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    collision = pin.buildGeomFromUrdf(model, str(urdf),
                                      pin.GeometryType.COLLISION,
                                      package_dirs=[str(share)])
    q_ref = _reference_posture(desc, model, share)
    full, full_q_ref = model, q_ref
    ids: list[int] = []
    if locked_joints:
        for jn in locked_joints:
            if not model.existJointName(jn):
                raise InvalidRobotDescription(
                    f"Robot '{name}': cannot lock unknown joint '{jn}'; "
                    f"joints are {_joint_names(model)}")
            ids.append(model.getJointId(jn))
        model, collision = pin.buildReducedModel(model, collision, ids,
                                                 q_ref)
        ref = pin.neutral(model)
        # carry over the reference posture of the remaining joints
        for j in range(1, model.njoints):
            jf = full.getJointId(model.names[j])
            ref[model.idx_qs[j]:model.idx_qs[j] + model.nqs[j]] = q_ref[
                full.idx_qs[jf]:full.idx_qs[jf] + full.nqs[jf]]
        q_ref = ref
    _set_sole_frames(desc, model)
    _set_limits(desc, model)

    def visual_loader() -> pin.GeometryModel:
        """The meshes, read when a view first needs them."""
        visual = pin.buildGeomFromUrdf(full, str(urdf),
                                       pin.GeometryType.VISUAL,
                                       package_dirs=[str(share)])
        if ids:
            visual = pin.buildReducedModel(full, visual, ids,
                                           full_q_ref)[1]
        return visual

    robot = RobotModel(
        description=desc, model=model, collision_model=collision,
        visual_loader=visual_loader, q_ref=q_ref, sole_frame_ids={})
    for side in SIDES:
        robot.sole_frame_ids[side] = robot.frame_id(desc.soles[side].frame)
    robot.frame_id(desc.base_frame)
    robot.frame_id(desc.torso_frame)
    _check_sensor_frames(robot)
    _check_recovery_reach(robot)
    check_simulable(robot)
    return robot


def _check_sensor_frames(robot: RobotModel) -> None:
    """Every frame ``[sensors]`` names exists in the model.

    Raises:
        InvalidRobotDescription: A sensor frame the model lacks.
    """
    desc = robot.description
    if desc.sensors is None:
        return
    for where, frame in desc.sensors.frames().items():
        if not robot.model.existFrame(frame):
            table, key = where.split(" ")
            description_error(
                desc.path, table, key,
                f"expected a frame of the model, got {frame!r}")


def _check_recovery_reach(robot: RobotModel) -> None:
    """A declared recovery reach within the legs' straight-leg reach.

    Raises:
        InvalidRobotDescription: ``[walking] max_recovery_step_length``
            beyond :func:`~wbc.model.reach.straight_leg_reach`.
    """
    desc = robot.description
    declared = desc.walking_limits.max_recovery_step_length
    if declared is None:
        return
    reach = straight_leg_reach(robot.model, robot.q_ref,
                               robot.sole_frame_ids)
    if declared > reach:
        description_error(
            desc.path, "walking", "max_recovery_step_length",
            f"expected at most the legs' straight-leg reach {reach:.3f} m "
            f"(recovery reach {RECOVERY_SHARE:.0%} of it: "
            f"{recovery_reach(reach)} m; wbc.model.reach), got {declared} m")
