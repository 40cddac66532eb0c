"""A URDF analysed as a walking biped: legs, feet, soles, checks, posture.

:func:`analyze_urdf` is the model half of ``wbc robots new``: from a URDF
alone (an SRDF's reference configuration used for the arms when given) it
finds

- the floating base (the URDF's root link, or the first link with mass
  fixed to it) and the torso (the last link of the single chain of joints
  from the base that leads to the arms and head);
- the two feet: at the neutral configuration, the joints whose own
  collision geometry reaches the lowest :data:`FOOT_BAND` of the whole
  robot, at least :data:`MIN_LEG_JOINTS` joints below the base, keeping the
  uppermost of a chain (an ankle, not its toe), the hips below the base;
  anything else is not a biped (:class:`~wbc.exceptions.NotABiped`);
  left is the foot with the larger y;
- each sole: an existing frame of the foot named ``*sole*``, level and on
  the foot's lowest point, or a new frame under the ankle joint at the
  foot's lowest point, level, x forward; its rectangle measured by
  :func:`~wbc.model.soles.measure_rectangle`;
- what the plant and the controller need set (:class:`Finding`): bodies
  without mass or inertia, torque and velocity limits missing or zero,
  mimic and continuous joints;
- a standing posture (:func:`standing_posture`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import (
    InvalidRobotDescription,
    NotABiped,
    RobotDataMissing,
)
from .description import SIDES
from .soles import geometry_points, measure_rectangle

#: Height of the slab above the robot's lowest point that a foot's
#: geometry must reach, in [m].
FOOT_BAND = 0.01
#: Fewest joints from the base to a foot (hip, knee, ankle).
MIN_LEG_JOINTS = 3
#: COM height of the standing posture as a fraction of the COM height
#: with straight legs (knees bent until the COM is this much lower).
COM_HEIGHT_FRACTION = 0.945
#: Margin kept from the joint limits by the standing posture, in [rad].
LIMIT_MARGIN = 0.02
#: Smallest sole area accepted as a flat foot bottom, in [m^2].
MIN_SOLE_AREA = 2e-3


@dataclass(frozen=True)
class Finding:
    """Something in the model the plant or the controller cannot use.

    Attributes:
        kind: ``massless``, ``torque_limit``, ``velocity_limit``,
            ``mimic`` or ``continuous``.
        joints: Joint names concerned.
        message: What was found and what is set (or to set) about it.
    """

    kind: str
    joints: tuple[str, ...]
    message: str


@dataclass
class Foot:
    """One foot of the biped.

    Attributes:
        side: ``left`` or ``right``.
        joint: Name of the foot's joint (the ankle).
        body: Body frame of that joint (the foot link).
        leg: Joint names from the hip to the ankle.
        geometries: Collision geometry names of the foot.
        sole_frame: Name of the sole frame.
        sole_existing: Whether the URDF has that frame.
        translation: New sole frame's origin in ``body``, in [m].
        rpy: New sole frame's orientation in ``body``, in [rad].
        rectangle: ``[x_min, x_max, y_min, y_max]`` in the sole frame, in
            [m].
    """

    side: str
    joint: str
    body: str
    leg: list[str]
    geometries: list[str]
    sole_frame: str = ""
    sole_existing: bool = False
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rectangle: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


@dataclass
class BipedAnalysis:
    """What :func:`analyze_urdf` found.

    Attributes:
        urdf: The URDF file.
        share: Folder its ``package://`` URIs resolve against.
        model: Pinocchio model (free flyer), with the new sole frames.
        collision_model: Its collision geometries.
        base_frame: Floating-base frame.
        torso_frame: Torso frame.
        feet: Per side.
        findings: What the model lacks.
        armature: Armature proposed, in [kg m^2].
        torque_limits: Joint -> torque limit to set, in [N.m].
        velocity_limits: Joint -> velocity limit to set, in [rad/s].
        leg_length: Hip-joint height above the soles with straight legs
            (the lower of the two), in [m].
        straight_com_height: COM height above the soles at the neutral
            configuration, in [m].
        mass: Total mass, in [kg].
        rest: Configuration of the joints off the legs ("at rest"),
            shape (nq,).
        rest_rule: How ``rest`` was chosen.
        posture: Standing posture, when computed, shape (nq,).
        com_height: COM height of ``posture`` above the soles, in [m].
        knees: Knee joint per side.
    """

    urdf: Path
    share: Path
    model: pin.Model
    collision_model: pin.GeometryModel
    base_frame: str
    torso_frame: str
    feet: dict[str, Foot]
    findings: list[Finding] = field(default_factory=list)
    armature: float = 0.0
    torque_limits: dict[str, float] = field(default_factory=dict)
    velocity_limits: dict[str, float] = field(default_factory=dict)
    leg_length: float = 0.0
    straight_com_height: float = 0.0
    mass: float = 0.0
    rest: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rest_rule: str = ""
    posture: np.ndarray | None = None
    com_height: float = 0.0
    knees: dict[str, str] = field(default_factory=dict)

    @property
    def leg_joints(self) -> set[str]:
        """Names of every leg joint."""
        return {j for f in self.feet.values() for j in f.leg}


def _link_masses(urdf: Path) -> dict[str, float]:
    """Mass of each URDF link, in [kg] (0 without an inertial)."""
    root = ET.parse(urdf).getroot()
    out = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        out[link.get("name", "")] = float(mass.get("value", 0.0)) \
            if mass is not None else 0.0
    return out


def _mimic_joints(urdf: Path) -> dict[str, str]:
    """URDF joints with a ``<mimic>`` tag -> the joint they follow."""
    root = ET.parse(urdf).getroot()
    return {j.get("name", ""): j.find("mimic").get("joint", "")  # type: ignore[union-attr]  # noqa: E501
            for j in root.iter("joint") if j.find("mimic") is not None}


def _body_frame(model: pin.Model, joint: int) -> str:
    """The body frame of a joint (its child link)."""
    for f in model.frames:
        if f.parentJoint == joint and f.type == pin.FrameType.BODY:
            return f.name
    raise InvalidRobotDescription(
        f"joint '{model.names[joint]}' has no body frame")


def _ancestors(model: pin.Model, joint: int) -> list[int]:
    """Joints from ``joint`` up to the free flyer (1), ``joint`` first."""
    out = []
    while joint > 0:
        out.append(joint)
        joint = model.parents[joint]
    return out


def _lowest_points(model: pin.Model, collision: pin.GeometryModel,
                   data: pin.Data) -> dict[int, float]:
    """Per joint, the lowest world z of its collision geometry, in [m]."""
    low: dict[int, float] = {}
    for geom in collision.geometryObjects:
        pts, lowest_only = geometry_points(geom)
        world = data.oMi[geom.parentJoint] * geom.placement
        z = pts @ world.rotation[2] + world.translation[2]
        zmin = float(z.min())
        if lowest_only:
            zmin -= float(geom.geometry.radius)
        j = geom.parentJoint
        low[j] = min(low.get(j, math.inf), zmin)
    return low


def find_feet(model: pin.Model, collision: pin.GeometryModel,
              q: np.ndarray) -> dict[str, Foot]:
    """The two feet of a biped at configuration ``q``.

    Rule: the joints whose own collision geometry reaches within
    :data:`FOOT_BAND` of the robot's lowest point and lie at least
    :data:`MIN_LEG_JOINTS` joints below the free flyer, keeping only the
    uppermost joint of each chain; left is the one with the larger y;
    each leg's first joint (the hip) below the base's origin (arms hang
    from above it).

    Raises:
        NotABiped: No collision geometry, or other than two feet.
    """
    if not len(collision.geometryObjects):
        raise NotABiped("not a biped: the URDF has no collision geometry "
                        "(the feet are found from it)")
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    low = _lowest_points(model, collision, data)
    zmin = min(low.values())
    touching = {j for j, z in low.items() if z < zmin + FOOT_BAND}
    feet = [j for j in sorted(touching)
            if not any(a in touching for a in _ancestors(model, j)[1:])]
    legs = [j for j in feet if len(_ancestors(model, j)) - 1
            >= MIN_LEG_JOINTS]
    if len(legs) != 2 or len(feet) != 2:
        names = [model.names[j] for j in feet]
        raise NotABiped(
            f"not a biped: expected 2 feet (joints whose collision "
            f"geometry reaches the lowest {FOOT_BAND * 100:g} cm of the "
            f"robot at its neutral configuration, at least "
            f"{MIN_LEG_JOINTS} joints below the base), found {len(feet)}"
            + (f" ({', '.join(names)})" if names else "")
            + (f", {len(legs)} of them on legs" if len(legs) != len(feet)
               else ""))
    ys = [float(data.oMi[j].translation[1]) for j in legs]
    if abs(ys[0] - ys[1]) < 0.02:
        raise NotABiped(
            f"not a biped: the two lowest bodies ({model.names[legs[0]]}, "
            f"{model.names[legs[1]]}) are not side by side (y = "
            f"{ys[0]:.3f} and {ys[1]:.3f} m)")
    left, right = (legs[0], legs[1]) if ys[0] > ys[1] else \
        (legs[1], legs[0])
    common = set(_ancestors(model, left)) & set(_ancestors(model, right))
    base_z = float(data.oMi[1].translation[2])
    out = {}
    for side, j in (("left", left), ("right", right)):
        chain = [a for a in _ancestors(model, j) if a not in common]
        hip_z = float(data.oMi[chain[-1]].translation[2])
        if hip_z > base_z:
            raise NotABiped(
                f"not a biped: the lowest chains ({model.names[chain[-1]]} "
                f"to {model.names[j]}, ...) hang from a joint above the "
                f"base ({hip_z - zmin:.3f} m over {base_z - zmin:.3f} m "
                "above the lowest point): expected legs, whose hips are "
                "below the base")
        out[side] = Foot(
            side=side, joint=model.names[j], body=_body_frame(model, j),
            leg=[model.names[a] for a in reversed(chain)],
            geometries=[g.name for g in collision.geometryObjects
                        if g.parentJoint == j])
    return out


def find_base(model: pin.Model, masses: dict[str, float]) -> str:
    """The floating-base frame.

    Rule: the URDF's root link, or the first link fixed to it that has
    mass (a massless root such as Romeo's ``base_link``).
    """
    bodies = [f.name for f in model.frames
              if f.parentJoint == 1 and f.type == pin.FrameType.BODY]
    for name in bodies:
        if masses.get(name, 0.0) > 0.0:
            return name
    return bodies[0]


def find_torso(model: pin.Model, feet: dict[str, Foot]) -> str:
    """The torso frame.

    Rule: from the base, follow the one joint that is not a leg while
    the chain does not branch; the torso is the body of the joint where
    the arms and head branch (the base itself when it has no such single
    chain).
    """
    legs = {model.getJointId(n) for f in feet.values() for n in f.leg}
    joint = 1
    while True:
        children = [c for c in range(2, model.njoints)
                    if model.parents[c] == joint and c not in legs]
        if len(children) != 1:
            break
        joint = children[0]
    return _body_frame(model, joint)


def _sole(model: pin.Model, collision: pin.GeometryModel, q: np.ndarray,
          foot: Foot) -> None:
    """Find or add the foot's sole frame and measure its rectangle."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    jid = model.getJointId(foot.joint)
    low = _lowest_points(model, collision, data)[jid]
    found = [f for f in model.frames
             if f.parentJoint == jid and "sole" in f.name.lower()]
    found.sort(key=lambda f: f.type != pin.FrameType.BODY)
    for f in found:
        oMf = data.oMf[model.getFrameId(f.name)]
        if (oMf.rotation[2, 2] > math.cos(math.radians(5.0))
                and abs(oMf.translation[2] - low) < 0.003):
            foot.sole_frame, foot.sole_existing = f.name, True
            break
    else:
        pid = model.getFrameId(foot.body)
        parent = data.oMf[pid]
        ankle = data.oMi[jid].translation
        target = pin.SE3(np.eye(3), np.array([ankle[0], ankle[1], low]))
        local = parent.actInv(target)
        foot.sole_frame = f"{foot.side}_sole"
        if model.existFrame(foot.sole_frame):
            foot.sole_frame = f"{foot.side}_sole_wbc"
        t = [float(round(v, 5)) for v in local.translation]
        r = [float(round(v, 5))
             for v in pin.rpy.matrixToRpy(local.rotation)]
        foot.translation, foot.rpy = (t[0], t[1], t[2]), (r[0], r[1], r[2])
        placed = pin.SE3(pin.rpy.rpyToMatrix(*foot.rpy),
                         np.array(foot.translation))
        frame = model.frames[pid]
        model.addFrame(pin.Frame(foot.sole_frame, frame.parentJoint, pid,
                                 frame.placement * placed,
                                 pin.FrameType.OP_FRAME))
    rect = measure_rectangle(model, collision,
                             model.getFrameId(foot.sole_frame),
                             foot.geometries, label="URDF",
                             side=foot.side)
    area = (rect[1] - rect[0]) * (rect[3] - rect[2])
    if area < MIN_SOLE_AREA:
        raise NotABiped(
            f"not a biped: the {foot.side} foot ({foot.body}) has no flat "
            f"bottom: expected a sole of at least {MIN_SOLE_AREA * 1e4:g} "
            f"cm^2 in its lowest {FOOT_BAND * 100:g} cm, got "
            f"{area * 1e4:.2f} cm^2")
    foot.rectangle = tuple(float(v) for v in rect)  # type: ignore


def check_model(analysis: BipedAnalysis, q: np.ndarray) -> None:
    """Fill ``findings``, ``armature`` and the limits to set.

    Rules: armature :math:`10^{-3}` kg m^2 per kg of robot (at least 0.01;
    reflected rotor inertia grows with the motors, and light wrists need
    it under a stiff joint PD at 1 ms), and it is what makes joints moving
    massless bodies simulable; a joint without a torque (velocity) limit
    gets the smallest positive torque (velocity) limit of the model, the
    robot's weakest actuator.
    """
    model = analysis.model
    names = list(model.names)[2:]
    arm = max(0.01, float(f"{1e-3 * analysis.mass:.1g}"))
    analysis.armature = arm
    M = pin.crba(model, model.createData(), q)
    diag = np.diag(M)[6:]
    scale = max(float(diag.max()), 1e-12)
    light = [names[j - 2] for j in range(2, model.njoints)
             if model.nvs[j] and diag[model.idx_vs[j] - 6] < 1e-9 * scale]
    if light:
        analysis.findings.append(Finding(
            "massless", tuple(light),
            f"{len(light)} joints move bodies without mass or inertia "
            f"({', '.join(light[:6])}{', ...' if len(light) > 6 else ''}):"
            f" the mass matrix is singular without armature; armature = "
            f"{arm:g} kg m^2 is set (or merge those links into their "
            f"parent, or give them an inertial)"))
    for kind, array, unit, table in (
            ("torque_limit", "effortLimit", "N m", analysis.torque_limits),
            ("velocity_limit", "velocityLimit", "rad/s",
             analysis.velocity_limits)):
        values = np.asarray(getattr(model, array))[6:]
        ok = values[np.isfinite(values) & (values > 0)]
        bad = [names[j - 2] for j in range(2, model.njoints)
               if model.nvs[j] and not (
                   np.isfinite(values[model.idx_vs[j] - 6])
                   and values[model.idx_vs[j] - 6] > 0)]
        if bad:
            fill = float(ok.min()) if len(ok) else 1.0
            table.update(dict.fromkeys(bad, fill))
            analysis.findings.append(Finding(
                kind, tuple(bad),
                f"{len(bad)} joints have no {kind.replace('_', ' ')} in "
                f"the URDF ({', '.join(bad[:6])}"
                f"{', ...' if len(bad) > 6 else ''}): set to {fill:g} "
                f"{unit}, the smallest of the model's (check the "
                f"actuators' data sheet)"))
    mimic = {a: b for a, b in _mimic_joints(analysis.urdf).items()
             if model.existJointName(a)}  # a fixed joint's tag is moot
    if mimic:
        analysis.findings.append(Finding(
            "mimic", tuple(mimic),
            f"{len(mimic)} mimic joints ({', '.join(f'{a} follows {b}' for a, b in list(mimic.items())[:4])}): "  # noqa: E501
            "wbc actuates them as independent joints; lock them "
            "(load_robot(..., locked_joints=...)) if they must follow"))
    cont = [names[j - 2] for j in range(2, model.njoints)
            if model.nqs[j] == 2]
    if cont:
        analysis.findings.append(Finding(
            "continuous", tuple(cont),
            f"{len(cont)} continuous joints ({', '.join(cont[:6])}): no "
            "position limit, left at 0 in the posture"))


def _rest(model: pin.Model, srdf: Path | None, reference: str
          ) -> tuple[np.ndarray, str]:
    """The configuration of the joints off the legs, and its rule."""
    q = pin.neutral(model)
    rule = "neutral (0 rad), clamped into the joint limits"
    if srdf is not None and reference:
        pin.loadReferenceConfigurations(model, str(srdf), False)
        try:
            q = np.array(model.referenceConfigurations[reference])
        except (KeyError, IndexError):
            raise InvalidRobotDescription(
                f"SRDF {srdf} has no reference configuration "
                f"'{reference}'") from None
        rule = f"the SRDF's '{reference}' configuration"
    for j in range(2, model.njoints):
        if model.nqs[j] == 1:
            i = model.idx_qs[j]
            q[i] = min(max(q[i], model.lowerPositionLimit[i]),
                       model.upperPositionLimit[i])
    return q, rule


def _knee(model: pin.Model, data: pin.Data, foot: Foot) -> tuple[int, float]:
    """The knee of a leg and the sign that bends it forward.

    Rule: among the leg's joints between the hip and the ankle, the one
    whose axis is most lateral (world y) and, of those within 0.3 of it,
    the nearest to mid-leg height; forward is the sign that moves the
    ankle backward (-x), and must be the larger side of the knee's range
    (else the robot faces -x).

    Raises:
        NotABiped: No knee.
        InvalidRobotDescription: A robot facing -x.
    """
    leg = [model.getJointId(n) for n in foot.leg]
    ankle = data.oMi[leg[-1]].translation
    hip = data.oMi[leg[0]].translation
    mid = 0.5 * (ankle[2] + hip[2])
    best: tuple[float, float, int] | None = None
    for j in leg[1:-1]:
        axis = _axis_world(model, data, j)
        if axis is None:
            continue
        lateral = abs(axis[1])
        if lateral < 0.9:
            continue
        key = (abs(data.oMi[j].translation[2] - mid), -lateral, j)
        best = key if best is None or key < best else best
    if best is None:
        raise NotABiped(
            f"not a biped: the {foot.side} leg ({', '.join(foot.leg)}) has "
            "no knee (a joint between hip and ankle turning about the "
            "lateral axis)")
    j = best[2]
    axis = _axis_world(model, data, j)
    assert axis is not None
    dx = np.cross(axis, ankle - data.oMi[j].translation)[0]
    sign = -1.0 if dx > 0 else 1.0
    i = model.idx_qs[j]
    lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
    if (hi >= -lo) != (sign > 0):
        raise InvalidRobotDescription(
            f"the {foot.side} knee {model.names[j]} bends the other way "
            f"(limits [{lo:.3g}, {hi:.3g}] rad): the robot faces -x at its "
            "neutral configuration; expected a URDF whose x axis points "
            "forward (REP 103)")
    return j, sign


def _axis_world(model: pin.Model, data: pin.Data, j: int
                ) -> np.ndarray | None:
    """World axis of a revolute joint (None for another kind)."""
    joint = model.joints[j]
    if model.nvs[j] != 1 or model.nqs[j] != 1:
        return None
    name = joint.shortname()
    axes = {"JointModelRX": [1.0, 0.0, 0.0], "JointModelRY": [0.0, 1.0, 0.0],
            "JointModelRZ": [0.0, 0.0, 1.0]}
    if name in axes:
        local = np.array(axes[name])
    elif "Unaligned" in name:
        local = np.asarray(joint.extract().axis, dtype=float)
    else:
        return None
    return data.oMi[j].rotation @ local


def standing_posture(analysis: BipedAnalysis,
                     fraction: float = COM_HEIGHT_FRACTION,
                     iterations: int = 300) -> None:
    """The standing posture, by damped least squares on Pinocchio.

    Rule: the base level, the joints off the legs at rest, both soles
    flat and level where they are with straight legs (under the hips), the
    COM over the centre of the two sole rectangles at ``fraction`` of its
    straight-leg height, the knees bent forward from 0.3 rad to start, the
    joints kept :data:`LIMIT_MARGIN` inside their limits (projected at
    each iteration). Fills ``posture``, ``com_height`` and ``knees``.

    Raises:
        InvalidRobotDescription: No posture within the joint limits
            (the residual is given).
    """
    model = analysis.model
    data = model.createData()
    q = analysis.rest.copy()
    legs = [model.getJointId(n) for n in analysis.leg_joints]
    for j in legs:
        q[model.idx_qs[j]] = 0.0
    q[:7] = [0, 0, 0, 0, 0, 0, 1]
    pin.framesForwardKinematics(model, data, q)
    pin.centerOfMass(model, data, q)
    soles = {s: model.getFrameId(f.sole_frame)
             for s, f in analysis.feet.items()}
    z_sole = min(float(data.oMf[i].translation[2]) for i in soles.values())
    analysis.straight_com_height = float(data.com[0][2]) - z_sole
    analysis.leg_length = min(
        float(data.oMi[model.getJointId(f.leg[0])].translation[2]) - z_sole
        for f in analysis.feet.values())
    targets = {}
    centres = []
    for s, fid in soles.items():
        p = data.oMf[fid].translation.copy()
        p[2] = z_sole
        targets[s] = pin.SE3(np.eye(3), p)
        x0, x1, y0, y1 = analysis.feet[s].rectangle
        centres.append(p + [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0])
    com_target = np.mean(centres, axis=0)
    com_target[2] = z_sole + fraction * analysis.straight_com_height
    for s, foot in analysis.feet.items():
        knee, sign = _knee(model, data, foot)
        analysis.knees[s] = model.names[knee]
        q[model.idx_qs[knee]] = 0.3 * sign
    cols = list(range(6)) + [model.idx_vs[j] for j in legs]
    lo = model.lowerPositionLimit + LIMIT_MARGIN
    hi = model.upperPositionLimit - LIMIT_MARGIN
    idx = [model.idx_qs[j] for j in legs]
    base = model.getFrameId(analysis.base_frame)
    err = np.inf
    for _ in range(iterations):
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        rows, jac = [], []
        for s, fid in soles.items():
            dM = targets[s].actInv(data.oMf[fid])
            rows.append(pin.log6(dM).vector)
            jac.append(pin.Jlog6(dM) @ pin.getFrameJacobian(
                model, data, fid, pin.ReferenceFrame.LOCAL))
        c = pin.centerOfMass(model, data, q)
        rows.append(c - com_target)
        jac.append(pin.jacobianCenterOfMass(model, data, q))
        Rb = data.oMf[base].rotation
        rows.append(pin.log3(Rb))
        jac.append(pin.Jlog3(Rb) @ pin.getFrameJacobian(
            model, data, base, pin.ReferenceFrame.LOCAL)[3:])
        e = np.concatenate(rows)
        err = float(np.linalg.norm(e))
        if err < 1e-9:
            break
        J = np.concatenate(jac)[:, cols]
        dq = -J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(len(e)), e)
        v = np.zeros(model.nv)
        v[cols] = dq
        q = pin.integrate(model, q, v)
        q[idx] = np.clip(q[idx], lo[idx], hi[idx])
    if err > 1e-6:
        raise InvalidRobotDescription(
            f"no standing posture within the joint limits (less "
            f"{LIMIT_MARGIN} rad): expected the soles flat under the "
            f"hips and the COM at {fraction:g} of its straight-leg height "
            f"over the support, got a residual of {err:.3g} (m, rad) "
            f"after {iterations} iterations")
    q[:3] -= [0.0, 0.0, z_sole]
    q[:7] = np.concatenate([q[:3], [0, 0, 0, 1]])
    analysis.posture = q
    analysis.com_height = float(pin.centerOfMass(model, data, q)[2])


def analyze_urdf(urdf: Path, share: Path, srdf: Path | None = None,
                 reference: str = "",
                 fraction: float = COM_HEIGHT_FRACTION) -> BipedAnalysis:
    """Analyse a URDF as a walking biped (see the module's rules).

    Args:
        urdf: The URDF file.
        share: Folder its ``package://`` URIs resolve against.
        srdf: An SRDF whose ``reference`` configuration puts the joints
            off the legs at rest (None: neutral).
        reference: The SRDF's configuration name.
        fraction: Standing COM height over straight-leg COM height.

    Returns:
        The analysis, posture included.

    Raises:
        RobotDataMissing: Pinocchio cannot build the model (e.g. meshes
            not found).
        NotABiped: Not two legs and feet, or a foot without a flat sole.
        InvalidRobotDescription: No posture within the joint limits.
    """
    try:
        model, collision, _ = pin.buildModelsFromUrdf(
            str(urdf), str(share), pin.JointModelFreeFlyer())
    except (ValueError, RuntimeError) as exc:
        lines = [ln for ln in str(exc).splitlines() if ln.strip()]
        why = next((ln for ln in lines if ln.startswith("message:")),
                   lines[0] if lines else type(exc).__name__)
        raise RobotDataMissing(
            f"cannot build a model of {urdf} (package:// resolved against "
            f"{share}): {why}") from None
    q0 = pin.neutral(model)
    feet = find_feet(model, collision, q0)
    masses = _link_masses(Path(urdf))
    analysis = BipedAnalysis(
        urdf=Path(urdf), share=Path(share), model=model,
        collision_model=collision, base_frame=find_base(model, masses),
        torso_frame=find_torso(model, feet), feet=feet,
        mass=float(sum(i.mass for i in model.inertias)))
    for side in SIDES:
        _sole(model, collision, q0, feet[side])
    analysis.rest, analysis.rest_rule = _rest(model, srdf, reference)
    check_model(analysis, analysis.rest)
    standing_posture(analysis, fraction)
    return analysis


def imu_frame(model: pin.Model, base_frame: str) -> str:
    """The frame of the robot's IMU.

    The first frame named ``*imu*`` that moves with the floating base (the
    base frame when there is none).

    Args:
        model: Pinocchio model (free flyer).
        base_frame: Floating-base frame name.
    """
    base_joint = model.frames[model.getFrameId(base_frame)].parentJoint
    for frame in model.frames:
        if "imu" in frame.name.lower() and frame.parentJoint == base_joint:
            return frame.name
    return base_frame
