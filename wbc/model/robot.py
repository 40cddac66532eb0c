"""Robot descriptions and their Pinocchio models: the model layer's API.

The layer is split by job; this module re-exports the public names so
that ``from wbc.model.robot import load_robot`` keeps working:

- :mod:`~wbc.model.description`: the schema of ``robots/<name>.toml``
  (:class:`RobotDescription`, :func:`parse_description`);
- :mod:`~wbc.model.registry`: where descriptions are found
  (:func:`robots_dirs`, :func:`known_robots`, :func:`find_description`);
- :mod:`~wbc.model.robot_model`: :class:`RobotModel`, a loaded robot;
- :mod:`~wbc.model.loading`: :func:`load_robot`, a description turned
  into Pinocchio models;
- :mod:`~wbc.model.checks`: :func:`check_simulable`;
- :mod:`~wbc.model.soles`: :func:`measure_sole_rectangle`;
- :mod:`~wbc.model.catalog`: :func:`robot_table` (``wbc robots``).
"""

from .catalog import robot_table
from .checks import check_simulable
from .description import (
    SIDES,
    ActuatorsTable,
    DescriptionFile,
    FramesTable,
    RobotDescription,
    SoleDescription,
    SoleRectangle,
    SolesTable,
    SourceTable,
    WalkingLimits,
    parse_description,
)
from .loading import load_robot, package_share_dir
from .registry import (
    description_path,
    find_description,
    known_robots,
    robots_dirs,
    shipped_robots_dirs,
)
from .robot_model import RobotModel
from .soles import measure_sole_rectangle

__all__ = [
    "SIDES",
    "ActuatorsTable",
    "DescriptionFile",
    "FramesTable",
    "RobotDescription",
    "RobotModel",
    "SoleDescription",
    "SoleRectangle",
    "SolesTable",
    "SourceTable",
    "WalkingLimits",
    "check_simulable",
    "description_path",
    "find_description",
    "known_robots",
    "load_robot",
    "measure_sole_rectangle",
    "package_share_dir",
    "parse_description",
    "robot_table",
    "robots_dirs",
    "shipped_robots_dirs",
]
