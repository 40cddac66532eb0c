"""The sole rectangle measured from a foot's collision geometries."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidRobotDescription
from .robot_model import RobotModel


def geometry_points(geom: Any) -> tuple[np.ndarray, bool]:
    """Points of a collision geometry in its own frame, in [m].

    Returns:
        ``(points, lowest_only)``: mesh vertices (scaled) or box corners
        with ``lowest_only`` False, or for round primitives (sphere,
        capsule, cylinder rim) the candidate points from which only the
        lowest one touches a flat ground, with ``lowest_only`` True.
    """
    shape = geom.geometry
    kind = type(shape).__name__
    if hasattr(shape, "vertices"):
        return np.asarray(shape.vertices()) * np.asarray(geom.meshScale), \
            False
    if kind == "Convex":
        return np.asarray(shape.points()), False
    if kind == "Box":
        half = np.asarray(shape.halfSide)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                          for sz in (-1, 1)], dtype=float)
        return signs * half, False
    if kind == "Sphere":
        return np.zeros((1, 3)), True
    if kind in ("Capsule", "Cylinder"):
        angles = np.linspace(0.0, 2 * math.pi, 73)[:-1]
        ring = np.stack([np.cos(angles), np.sin(angles),
                         np.zeros_like(angles)], axis=1)
        r, h = float(shape.radius), float(shape.halfLength)
        if kind == "Capsule":
            return np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), True
        return np.concatenate([r * ring + [0, 0, -h], r * ring + [0, 0, h]]
                              ), False
    raise InvalidRobotDescription(
        f"Collision geometry '{geom.name}': cannot measure a {kind} "
        "(expected a mesh, convex, box, sphere, capsule or cylinder)")


def measure_sole_rectangle(robot: RobotModel, side: str = "left",
                           band: float = 0.01) -> np.ndarray:
    """Measure the sole rectangle from the foot's collision geometries.

    Meshes give their vertices, boxes and cylinders their corners and
    rims, spheres and capsules their lowest surface point (where they
    touch a flat ground). Points of every geometry of the foot, in the
    sole frame, within ``band`` of the lowest one are kept and their
    bounding box returned.

    Args:
        robot: Loaded robot.
        side: ``"left"`` or ``"right"``.
        band: Height of the bottom slab kept, in [m].

    Returns:
        ``[x_min, x_max, y_min, y_max]`` in the sole frame, in [m].

    Raises:
        InvalidRobotDescription: No or unknown geometry, a geometry on
            another joint than the sole frame, or an unsupported shape.
    """
    sole = robot.description.soles[side]
    names = sole.geometries
    if not names:
        raise InvalidRobotDescription(
            f"Robot '{robot.name}': [soles.{side}] names no collision "
            "geometry (collision_geometry or collision_geometries)")
    return measure_rectangle(robot.model, robot.collision_model,
                             robot.sole_frame_ids[side], names, band,
                             f"Robot '{robot.name}'", side)


def measure_rectangle(model: pin.Model, collision_model: pin.GeometryModel,
                      frame_id: int, names: list[str], band: float = 0.01,
                      label: str = "Robot", side: str = "") -> np.ndarray:
    """Bounding box of the bottom of some geometries, in a sole frame.

    See :func:`measure_sole_rectangle`: the same measure on any model,
    frame and geometries (e.g. a URDF being turned into a description).

    Args:
        model: Pinocchio model holding the frame.
        collision_model: Its collision geometries.
        frame_id: The sole frame (z along the contact normal).
        names: Collision geometry names, on the frame's joint.
        band: Height of the bottom slab kept, in [m].
        label: Start of error messages (e.g. the robot's name).
        side: The foot's side, for error messages.

    Returns:
        ``[x_min, x_max, y_min, y_max]`` in the sole frame, in [m].

    Raises:
        InvalidRobotDescription: Unknown geometry, a geometry on another
            joint than the frame, or an unsupported shape.
    """
    frame = model.frames[frame_id]
    points = []
    for name in names:
        gid = collision_model.getGeometryId(name)
        if gid >= len(collision_model.geometryObjects):
            raise InvalidRobotDescription(
                f"{label}: no collision geometry '{name}'")
        geom = collision_model.geometryObjects[gid]
        if frame.parentJoint != geom.parentJoint:
            raise InvalidRobotDescription(
                f"{label}: sole frame and collision geometry "
                f"'{name}' of the {side} foot hang from different joints")
        pts, lowest_only = geometry_points(geom)
        in_joint = pts @ geom.placement.rotation.T + \
            geom.placement.translation
        in_sole = (in_joint - frame.placement.translation) @ \
            frame.placement.rotation
        if lowest_only:
            # round shape: its lowest point, radius below the lowest centre
            radius = float(geom.geometry.radius)
            low = in_sole[np.argmin(in_sole[:, 2])]
            in_sole = (low - radius * np.array([0.0, 0.0, 1.0]))[None]
        points.append(in_sole)
    allp = np.concatenate(points)
    bottom = allp[allp[:, 2] < allp[:, 2].min() + band]
    return np.array([bottom[:, 0].min(), bottom[:, 0].max(),
                     bottom[:, 1].min(), bottom[:, 1].max()])
