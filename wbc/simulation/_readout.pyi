"""Type stub of the compiled plant readout ``wbc.simulation._readout``.

The C++ is ``src/plant_readout.cpp``; arrays are float64 NumPy arrays. The
readout's properties are views of its own buffers, rewritten by every
:meth:`MujocoReadout.read` and :meth:`MujocoReadout.clear`.
"""

import numpy as np
import numpy.typing as npt

def centre_of_pressure(points: npt.ArrayLike, forces: npt.ArrayLike,
                       flat: bool, min_normal: float) -> np.ndarray: ...
def to_pinocchio(qpos: npt.ArrayLike, qvel: npt.ArrayLike,
                 q_from_mj: npt.ArrayLike, v_from_mj: npt.ArrayLike
                 ) -> tuple[np.ndarray, np.ndarray]: ...

class MujocoReadout:
    def __init__(self, foot_bodies: npt.ArrayLike,
                 homes_in_body: np.ndarray, foot_of_geom: npt.ArrayLike,
                 touch_of_geom: npt.ArrayLike, floor_only: bool, flat: bool,
                 q_from_mj: npt.ArrayLike, v_from_mj: npt.ArrayLike,
                 min_normal: float) -> None: ...
    def clear(self, xmat: np.ndarray, xpos: np.ndarray) -> None: ...
    def read(self, ncon: int, nefc: int, efc_force: np.ndarray,
             geom: np.ndarray, frame: np.ndarray, pos: np.ndarray,
             xmat: np.ndarray, xpos: np.ndarray, qpos: np.ndarray,
             qvel: np.ndarray) -> bool: ...
    @property
    def forces(self) -> np.ndarray: ...
    @property
    def normal_forces(self) -> np.ndarray: ...
    @property
    def points(self) -> np.ndarray: ...
    @property
    def touch_forces(self) -> np.ndarray: ...
    @property
    def zmp(self) -> np.ndarray: ...
    @property
    def q(self) -> np.ndarray: ...
    @property
    def v(self) -> np.ndarray: ...
