"""The robots found and what they are: the table of ``wbc robots``."""

from __future__ import annotations

from typing import Any

from ..exceptions import WbcError
from .loading import load_robot
from .registry import description_path, known_robots, shipped_robots_dirs


def robot_table() -> list[dict[str, Any]]:
    """One row per robot found: name, description file, size, mass.

    Returns:
        Dicts with ``name``, ``path`` (the description file), ``origin``
        (``WBC_ROBOTS_PATH`` or ``shipped``), ``urdf``, ``nq``, ``nv``,
        ``actuated``, ``mass`` (in [kg]) and ``error`` (empty, or why the
        robot does not load; the size figures are then None).
    """
    shipped = [p.resolve() for p in shipped_robots_dirs()]
    rows = []
    for name in known_robots():
        path = description_path(name)
        assert path is not None
        origin = ("shipped" if any(path.resolve().is_relative_to(d)
                                   for d in shipped)
                  else "WBC_ROBOTS_PATH")
        row: dict[str, Any] = {"name": name, "path": str(path),
                               "origin": origin, "urdf": "", "nq": None,
                               "nv": None, "actuated": None, "mass": None,
                               "error": ""}
        try:
            robot = load_robot(name)
        except (WbcError, OSError, ValueError) as exc:
            row["error"] = str(exc)
        else:
            row.update(urdf=robot.description.urdf
                       or str(robot.description.urdf_path), nq=robot.nq,
                       nv=robot.nv, actuated=robot.n_actuated,
                       mass=robot.mass)
        rows.append(row)
    return rows
