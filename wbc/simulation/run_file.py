"""Run files: the one writer and the one reader of ``run.npz`` + ``run.json``.

A run folder holds, per control tick, the arrays recorded by the loop
(``t``, ``q``, ``com``, ``com_ref``, ``zmp``, ``zmp_ref``,
``contact_forces``, ``tau``, ``qp_time``...) in ``run.npz`` and a JSON
file with the robot name, time step, footprints and summary in
``run.json``. :class:`Recorder` fills the arrays during a run,
:func:`write_run` writes both files and :func:`load_run` reads them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..control.walking_controller import ControlOutput
from ..exceptions import InvalidConfig
from ..model.robot import SIDES

#: Arrays every run must hold, with their trailing shapes (``None`` for a
#: size that depends on the robot).
REQUIRED_ARRAYS: dict[str, tuple] = {
    "t": (),
    "q": (None,),
    "com": (3,),
    "com_ref": (3,),
    "zmp_ref": (2,),
    "zmp": (2,),
}



@dataclass(frozen=True)
class RecordedRun:
    """A walk recorded to ``run.npz`` and ``run.json``.

    Attributes:
        path: Run folder.
        arrays: Time series by name, time on axis 0 (``t`` of shape (N,),
            ``q`` of shape (N, nq), ``com`` of shape (N, 3)...).
        meta: Content of ``run.json`` (``robot``, ``dt``, ``footprints``,
            ``joint_names``...).
    """

    path: Path
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray:
        """Time series ``name``, e.g. ``run["com"]`` of shape (N, 3)."""
        return self.arrays[name]

    def get(self, name: str) -> np.ndarray | None:
        """Time series ``name``, or None when the run does not hold it."""
        return self.arrays.get(name)

    @property
    def t(self) -> np.ndarray:
        """Tick times, in [s]. Shape (N,)."""
        return self.arrays["t"]

    @property
    def duration(self) -> float:
        """Time from the first to the last tick, in [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def robot_name(self) -> str:
        """Name of the robot description, e.g. ``"talos_reduced"``."""
        return str(self.meta.get("robot", "talos_reduced"))

    @property
    def footprints(self) -> list[dict[str, Any]]:
        """Planned footprints: dicts with ``side``, ``x``, ``y``, ``yaw``."""
        return list(self.meta.get("footprints", []))


def load_run(run_dir: str | Path) -> RecordedRun:
    """Read a run folder written by the walking loop.

    Args:
        run_dir: Folder holding ``run.npz`` and ``run.json``.

    Returns:
        The recorded run.

    Raises:
        InvalidConfig: A file is missing, or an array is missing or has
            the wrong shape.
    """
    run_dir = Path(run_dir)
    npz, js = run_dir / "run.npz", run_dir / "run.json"
    for path in (npz, js):
        if not path.is_file():
            raise InvalidConfig(
                f"Run folder {run_dir} should hold run.npz and run.json; "
                f"{path.name} is missing")
    with np.load(npz) as f:
        arrays = {k: np.asarray(f[k]) for k in f.files}
    meta = json.loads(js.read_text())
    n = None
    for name, tail in REQUIRED_ARRAYS.items():
        if name not in arrays:
            raise InvalidConfig(
                f"{npz}: missing array '{name}' (has {sorted(arrays)})")
        a = arrays[name]
        n = len(a) if n is None else n
        ok = a.ndim == 1 + len(tail) and len(a) == n and all(
            s is None or s == d for s, d in zip(tail, a.shape[1:]))
        if not ok:
            want = ", ".join(["N"] + ["n" if s is None else str(s)
                                      for s in tail])
            raise InvalidConfig(
                f"{npz}: expected '{name}' of shape ({want}) with N = {n}, "
                f"got {a.shape}")
    return RecordedRun(path=run_dir, arrays=arrays, meta=meta)


class Recorder:
    """Preallocated per-tick log of a walk."""

    def __init__(self, n: int, nq: int, nv: int, P: int):
        self.i = 0
        z = np.zeros
        self.arrays = {
            "t": z(n), "q": z((n, nq)), "v": z((n, nv)),
            "tau": z((n, nv - 6)), "com": z((n, 3)), "com_ref": z((n, 3)),
            "com_des": z((n, 3)), "zmp_ref": z((n, 2)), "zmp": z((n, 2)),
            "zmp_cmd": z((n, 2)), "contact_points": z((n, P, 3)),
            "contact_forces": z((n, P, 3)), "swing_target": z((n, 3)),
            "stance": z((n, 2), dtype=bool), "qp_time": z(n),
            "qp_status": z(n, dtype=int), "qp_iterations": z(n, dtype=int),
            "tick_time": z(n),
        }

    def add(self, t: float, q: np.ndarray, v: np.ndarray,
            out: ControlOutput, points: np.ndarray, forces: np.ndarray,
            zmp: np.ndarray, tick_time: float) -> None:
        """Record one control tick."""
        a, i = self.arrays, self.i
        a["t"][i] = t
        a["q"][i] = q
        a["v"][i] = v
        a["tau"][i] = out.tau
        a["com"][i] = out.com
        a["com_ref"][i] = out.com_ref
        a["com_des"][i] = out.com_des
        a["zmp_ref"][i] = out.zmp_ref
        a["zmp"][i] = zmp
        a["zmp_cmd"][i] = out.zmp_cmd
        a["contact_points"][i] = points
        a["contact_forces"][i] = forces
        a["swing_target"][i] = out.swing_target
        a["stance"][i] = [out.stance[s] for s in SIDES]
        a["qp_time"][i] = out.qp_time
        a["qp_status"][i] = out.qp_status
        a["qp_iterations"][i] = out.qp_iterations
        a["tick_time"][i] = tick_time
        self.i += 1

    def trimmed(self) -> dict[str, np.ndarray]:
        """Arrays cut to the ticks recorded."""
        return {k: v[:self.i] for k, v in self.arrays.items()}
