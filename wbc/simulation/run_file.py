"""Run files: the one writer and the one reader of ``run.npz`` + ``run.json``.

A run folder holds, per control tick, the arrays recorded by the loop in
``run.npz`` (:data:`RUN_ARRAYS`: name, dtype, trailing shape) and a JSON
file with the robot, time steps, plan, gains, how the run ended and its
summary in ``run.json`` (:data:`RUN_JSON_KEYS`). :class:`Recorder` fills
the arrays during a run, :func:`write_run` writes both files (each one
atomically) and :func:`load_run` reads them; both check the schema.

Trailing shapes name their robot-dependent sizes: ``nq`` and ``nv``
(configuration and velocity sizes), ``nj = nv - 6`` (actuated joints),
``P`` (contact points, both soles).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Callable, Mapping, NamedTuple

import numpy as np

from ..control.outputs import ControlOutput
from ..exceptions import InvalidConfig
from ..model.robot import SIDES
from ..planning.footstep_plan import FootstepPlan
from ..terrain import Terrain

#: Version of the run-file layout, written as ``run.json["version"]``.
RUN_FILE_VERSION = 1


class ArraySpec(NamedTuple):
    """One array of ``run.npz``.

    Attributes:
        dtype: ``float``, ``int`` or ``bool`` (stored as float64, int64,
            bool).
        shape: Trailing shape after the tick axis; a str names a size
            that depends on the robot (``nq``, ``nv``, ``nj``, ``P``).
        per_tick: Whether axis 0 is the tick (else the array is the
            shape itself, e.g. ``tau_max``).
        required: Whether every run must hold it.
        doc: What it is, with its unit.
        estimate: Recorded only when the controller runs on the
            estimated state (the truth's arrays stay beside it).
    """

    dtype: type
    shape: tuple[int | str, ...]
    per_tick: bool = True
    required: bool = False
    doc: str = ""
    estimate: bool = False


#: The arrays of ``run.npz``. ``Recorder`` records the per-tick ones.
RUN_ARRAYS: dict[str, ArraySpec] = {
    "t": ArraySpec(float, (), required=True, doc="tick time, in [s]"),
    "q": ArraySpec(float, ("nq",), required=True,
                   doc="configuration at the tick (Pinocchio order)"),
    "v": ArraySpec(float, ("nv",), doc="velocity, in [m/s] and [rad/s]"),
    "tau": ArraySpec(float, ("nj",), doc="commanded torques, in [N.m]"),
    "com": ArraySpec(float, (3,), required=True, doc="real CoM, in [m]"),
    "com_ref": ArraySpec(float, (3,), required=True,
                         doc="planned CoM reference, in [m]"),
    "com_des": ArraySpec(float, (3,), doc="desired CoM generator, in [m]"),
    "zmp_ref": ArraySpec(float, (2,), required=True,
                         doc="reference ZMP, in [m]"),
    "zmp": ArraySpec(float, (2,), required=True,
                     doc="measured ZMP (NaN without contact), in [m]"),
    "zmp_cmd": ArraySpec(float, (2,), doc="commanded ZMP, in [m]"),
    "zmp_raw": ArraySpec(float, (2,),
                         doc="ZMP of the law (18) before clamping, in [m]"),
    "com_vel": ArraySpec(float, (3,), doc="real CoM velocity, in [m/s]"),
    "com_ref_vel": ArraySpec(float, (2,),
                             doc="reference CoM velocity, in [m/s]"),
    "com_ref_acc": ArraySpec(float, (2,),
                             doc="reference CoM acceleration, in [m/s^2]"),
    "com_des_vel": ArraySpec(float, (2,),
                             doc="desired CoM velocity, in [m/s]"),
    "com_des_acc": ArraySpec(float, (2,),
                             doc="desired CoM acceleration, in [m/s^2]"),
    "contact_points": ArraySpec(float, ("P", 3),
                                doc="sole contact points, world, in [m]"),
    "contact_forces": ArraySpec(float, ("P", 3),
                                doc="measured contact forces, world, in [N]"),
    "swing_target": ArraySpec(float, (3,),
                              doc="swing landing point (NaN), in [m]"),
    "stance": ArraySpec(bool, (len(SIDES),),
                        doc="contact state per side (left, right)"),
    "qp_time": ArraySpec(float, (), doc="QP stage time (assembly, solve, "
                       "fallbacks), in [s]"),
    "qp_status": ArraySpec(int, (), doc="0 when the QP solved"),
    "qp_iterations": ArraySpec(int, (), doc="QP iterations"),
    "tick_time": ArraySpec(float, (), doc="controller step time, in [s]"),
    "zmp_extension": ArraySpec(int, (), doc="extension of the ZMP clamp "
                               "that acted: bit 1 angular-momentum offset, "
                               "bit 2 generator restart (anti-windup), "
                               "bit 4 generator bounded"),
    "external_wrench": ArraySpec(float, (6,), doc="applied external "
                                 "wrench, world-aligned about the origin,"
                                 " mean over the tick, in [N] and [N.m]"),
    "tau_max": ArraySpec(float, ("nj",), per_tick=False,
                         doc="torque limits, in [N.m]"),
    "q_est": ArraySpec(float, ("nq",), estimate=True,
                       doc="estimated configuration the controller used"),
    "v_est": ArraySpec(float, ("nv",), estimate=True,
                       doc="estimated velocity, in [m/s] and [rad/s]"),
    "contact_est": ArraySpec(float, (len(SIDES),), estimate=True,
                             doc="estimated contact per side (0 or 1)"),
    "trusted_est": ArraySpec(float, (len(SIDES),), estimate=True,
                             doc="stance soles the estimator trusted"),
}

#: Arrays every run must hold, with their trailing shapes.
REQUIRED_ARRAYS: dict[str, tuple[int | str, ...]] = {
    k: s.shape for k, s in RUN_ARRAYS.items() if s.required}

#: The keys of ``run.json``: ``(JSON types, required, meaning)``. The
#: writer accepts only these; the reader needs the required ones and
#: checks the types of those present.
RUN_JSON_KEYS: dict[str, tuple[tuple[type, ...], bool, str]] = {
    "version": ((int,), False, "run-file layout version"),
    "robot": ((str,), True, "robot description name"),
    "dt": ((float, int), True, "control period, in [s]"),
    "plant_dt": ((float, int), False, "plant time step, in [s]"),
    "mu": ((float, int), False, "plant friction coefficient"),
    "plant": ((dict,), False, "plant engine, its version and settings"),
    "terrain": ((dict,), False,
                "the ground (Terrain.describe): kind and surfaces"),
    "gait": ((str,), False, "gait name, or 'custom'"),
    "status": ((str,), False,
               "'completed', 'fell', 'error' or 'interrupted'"),
    "stop_reason": ((str,), False, "why the run stopped early, or ''"),
    "stop_time": ((float, int, type(None)), False,
                  "time of the last recorded tick, in [s]"),
    "ticks": ((int,), False, "number of ticks recorded"),
    "fell": ((bool,), False, "whether the fall detector stopped it"),
    "fall_reason": ((str,), False, "the fall detector's reason, or ''"),
    "footprints": ((list,), True,
                   "planned footholds (the plan before any replan): side, "
                   "x, y, yaw, t_land"),
    "footholds_taken": ((list,), False,
                        "contacts the soles made (simulation.footholds): "
                        "side, x, y, z, yaw, t_land, t_lift"),
    "pushes": ((list,), False,
               "pushes applied: t, duration, impulse, direction_deg, "
               "delta_v, frame, force"),
    "plan": ((dict,), False, "the footstep plan (FootstepPlan.to_dict)"),
    "gains": ((dict,), False, "controller settings"),
    "qp": ((dict,), False, "QP settings"),
    "joint_names": ((list,), False, "joint names, in q order"),
    "omega2": ((float, int), False, "LIPM omega^2, in [1/s^2]"),
    "com_height": ((float, int), False, "CoM height target, in [m]"),
    "summary": ((dict,), False, "summary figures (metrics.summarize)"),
    "state_source": ((str,), False,
                     "what the controller measured: 'true' (the plant's "
                     "state) or 'estimated' (sensors and estimator)"),
}

#: Default cap of a run's in-memory log, in [bytes]; the environment
#: variable ``WBC_MAX_RUN_BYTES`` overrides it.
MAX_RUN_BYTES = 2 * 1024 ** 3


def plan_footprints(plan: FootstepPlan) -> list[dict[str, Any]]:
    """Every foothold of a plan as ``run.json`` footprints.

    Keys: side, x, y, yaw (sole frame pose, in [m] and [rad]), t_land.
    """
    out = []
    for item in plan.footholds_sequence():
        side, fh, t_land = item[0], item[1], item[2]
        out.append({"side": side, "x": fh.x, "y": fh.y, "yaw": fh.yaw,
                    "t_land": t_land})
    return out


def _sizes(nq: int, nv: int, n_points: int) -> dict[str, int]:
    return {"nq": nq, "nv": nv, "nj": nv - 6, "P": n_points}


def _shape(spec: ArraySpec, sizes: Mapping[str, int]) -> tuple[int, ...]:
    return tuple(sizes[d] if isinstance(d, str) else d for d in spec.shape)


def tick_bytes(nq: int, nv: int, n_points: int,
               estimated: bool = False) -> int:
    """Memory the recorder takes per tick, in [bytes].

    Args:
        nq: Configuration size.
        nv: Velocity size.
        n_points: Contact points (both soles).
        estimated: With the estimate's arrays.
    """
    sizes = _sizes(nq, nv, n_points)
    return sum(np.dtype(s.dtype).itemsize
               * math.prod(_shape(s, sizes))
               for s in RUN_ARRAYS.values()
               if s.per_tick and (estimated or not s.estimate))


def max_run_bytes() -> int:
    """The cap on a run's log: ``WBC_MAX_RUN_BYTES`` or the default.

    Raises:
        InvalidConfig: ``WBC_MAX_RUN_BYTES`` is not a positive number.
    """
    env = os.environ.get("WBC_MAX_RUN_BYTES")
    if env is None:
        return MAX_RUN_BYTES
    try:
        value = float(env)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise InvalidConfig(
            f"Expected WBC_MAX_RUN_BYTES > 0 in [bytes], got '{env}'")
    return int(value)


def _gib(n: float) -> str:
    return f"{n / 1024 ** 3:.3g} GiB"


def check_run_size(n_ticks: int, nq: int, nv: int, n_points: int,
                   max_bytes: int | None = None,
                   estimated: bool = False) -> int:
    """Refuse a run whose log would not fit the memory cap.

    Args:
        n_ticks: Control ticks of the run.
        nq: Configuration size.
        nv: Velocity size.
        n_points: Contact points (both soles).
        max_bytes: Cap, in [bytes]; default :func:`max_run_bytes`.
        estimated: With the estimate's arrays.

    Returns:
        The log's estimated size, in [bytes].

    Raises:
        InvalidConfig: The log would exceed the cap.
    """
    cap = max_run_bytes() if max_bytes is None else int(max_bytes)
    per_tick = tick_bytes(nq, nv, n_points, estimated)
    size = n_ticks * per_tick
    if size > cap:
        raise InvalidConfig(
            f"The run's log would take about {_gib(size)} ({n_ticks} ticks "
            f"x {per_tick} bytes), over the limit of {_gib(cap)}: shorten "
            f"the run, raise control_dt, or raise the limit "
            f"(max_run_bytes=..., or the environment variable "
            f"WBC_MAX_RUN_BYTES)")
    return size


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

    @property
    def terrain(self) -> Terrain:
        """The ground the run walked on (older runs: the flat floor)."""
        return Terrain.from_description(self.meta.get("terrain"))

    @property
    def footholds(self) -> list[dict[str, Any]]:
        """The footholds the run took, else (older runs) the planned ones.

        Dicts with ``side``, ``x``, ``y``, ``yaw`` (and more, see
        ``run.json``).
        """
        taken = self.meta.get("footholds_taken")
        return list(taken) if taken is not None else self.footprints

    @property
    def status(self) -> str:
        """How the run ended: ``completed``, ``fell``, ``error``..."""
        return str(self.meta.get("status", "completed"))


_KINDS = {float: "f", int: "iu", bool: "b"}


def check_arrays(arrays: Mapping[str, np.ndarray], where: str) -> None:
    """Check arrays against :data:`RUN_ARRAYS`.

    Every required array is there; every known array has its dtype kind,
    the same tick count and consistent robot sizes (``nj = nv - 6``).

    Args:
        arrays: Arrays by name.
        where: File named in the messages.

    Raises:
        InvalidConfig: A required array is missing, or an array has the
            wrong dtype or shape.
    """
    for name, spec in RUN_ARRAYS.items():
        if spec.required and name not in arrays:
            raise InvalidConfig(
                f"{where}: missing array '{name}' (has {sorted(arrays)})")
    n = len(arrays["t"])
    sizes: dict[str, int] = {}
    for name, spec in RUN_ARRAYS.items():
        if name not in arrays:
            continue
        a = arrays[name]
        if a.dtype.kind not in _KINDS[spec.dtype]:
            raise InvalidConfig(
                f"{where}: expected '{name}' of dtype "
                f"{spec.dtype.__name__}, got {a.dtype}")
        lead = ("N",) if spec.per_tick else ()
        ok = a.ndim == len(lead) + len(spec.shape) and (
            not spec.per_tick or len(a) == n)
        if ok:
            for d, got in zip(spec.shape, a.shape[len(lead):]):
                if isinstance(d, str):
                    ok = ok and sizes.setdefault(d, got) == got
                else:
                    ok = ok and d == got
        if ok and "nv" in sizes and "nj" in sizes:
            ok = sizes["nj"] == sizes["nv"] - 6
        if not ok:
            want = ", ".join(lead + tuple(str(d) for d in spec.shape))
            known = "".join(f", {k} = {v}" for k, v in sizes.items())
            raise InvalidConfig(
                f"{where}: expected '{name}' of shape ({want}) with N = {n}"
                f"{known}, got {a.shape}")


def check_meta(meta: Mapping[str, Any], where: str, *,
               strict: bool) -> None:
    """Check the content of ``run.json`` against :data:`RUN_JSON_KEYS`.

    Args:
        meta: The content.
        where: File named in the messages.
        strict: Also refuse unknown keys (the writer).

    Raises:
        InvalidConfig: A required key is missing, a key has the wrong type
            or (strict) is unknown.
    """
    missing = [k for k, (_, req, _) in RUN_JSON_KEYS.items()
               if req and k not in meta]
    if missing:
        raise InvalidConfig(
            f"{where}: missing key(s) {missing} (has {sorted(meta)})")
    for key, value in meta.items():
        if key not in RUN_JSON_KEYS:
            if strict:
                raise InvalidConfig(
                    f"{where}: unknown key '{key}', expected one of "
                    f"{sorted(RUN_JSON_KEYS)}")
            continue
        types = RUN_JSON_KEYS[key][0]
        bad_bool = isinstance(value, bool) and bool not in types
        if bad_bool or not isinstance(value, types):
            names = " or ".join(t.__name__ for t in types)
            raise InvalidConfig(
                f"{where}: expected '{key}' of type {names}, got "
                f"{type(value).__name__} {value!r:.60}")


def _write_atomically(path: Path, write: Callable[[IO[bytes]], object]
                      ) -> None:
    """Write ``path`` through a temporary file of its folder."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")
    try:
        with open(tmp, "xb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite number replaced by None.

    Recursively through dicts, lists and tuples; NumPy scalars and arrays
    become Python numbers and lists. What strict JSON can hold.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def json_text(value: Any, **kwargs: Any) -> str:
    """Strict JSON of ``value``: NaN and infinities written as null.

    Every JSON file wbc writes goes through here, so that any JSON reader
    can read it (``json.dumps`` writes ``NaN`` otherwise, which is not
    JSON).

    Args:
        value: The content.
        **kwargs: Passed to :func:`json.dumps` (e.g. ``indent``).
    """
    return json.dumps(finite_or_none(value), allow_nan=False, **kwargs)


def write_run(run_dir: str | Path, arrays: Mapping[str, np.ndarray],
              meta: Mapping[str, Any]) -> Path:
    """Write ``run.npz`` and ``run.json``, each atomically.

    Each file goes to a temporary file of ``run_dir`` first, then replaces
    the old one (``os.replace``): a reader sees the old file or the new
    one, never a part. ``version`` is added to ``meta``.

    Args:
        run_dir: Run folder (created).
        arrays: Arrays by name (:data:`RUN_ARRAYS`).
        meta: Content of ``run.json`` (:data:`RUN_JSON_KEYS`).

    Returns:
        The run folder.

    Raises:
        InvalidConfig: The arrays or the meta do not follow the schema.
    """
    run_dir = Path(run_dir)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    unknown = sorted(set(arrays) - set(RUN_ARRAYS))
    if unknown:
        raise InvalidConfig(
            f"{run_dir / 'run.npz'}: unknown array(s) {unknown}, expected "
            f"among {sorted(RUN_ARRAYS)}")
    check_arrays(arrays, str(run_dir / "run.npz"))
    meta = {"version": RUN_FILE_VERSION, **meta}
    check_meta(meta, str(run_dir / "run.json"), strict=True)
    text = json_text(meta, indent=2)
    run_dir.mkdir(parents=True, exist_ok=True)

    def write_npz(fh: IO[bytes]) -> None:
        # numpy's stub has allow_pickle: bool next to **kwds: ArrayLike,
        # so mypy checks a **dict of arrays against allow_pickle too
        np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]

    _write_atomically(run_dir / "run.npz", write_npz)
    _write_atomically(run_dir / "run.json",
                      lambda fh: fh.write(text.encode()))
    return run_dir


def load_run(run_dir: str | Path) -> RecordedRun:
    """Read a run folder (the only reader of run files).

    Args:
        run_dir: Folder holding ``run.npz`` and ``run.json``.

    Returns:
        The recorded run.

    Raises:
        InvalidConfig: A file is missing or unreadable, an array is
            missing or has the wrong dtype or shape, or a required key of
            ``run.json`` is missing or has the wrong type.
    """
    run_dir = Path(run_dir)
    npz, js = run_dir / "run.npz", run_dir / "run.json"
    for path in (npz, js):
        if not path.is_file():
            raise InvalidConfig(
                f"Run folder {run_dir} should hold run.npz and run.json; "
                f"{path.name} is missing")
    try:
        with np.load(npz) as f:
            arrays = {k: np.asarray(f[k]) for k in f.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InvalidConfig(f"{npz}: not a readable npz file ({exc})")
    try:
        meta = json.loads(js.read_text())
    except (OSError, ValueError) as exc:
        raise InvalidConfig(f"{js}: not a readable JSON file ({exc})")
    if not isinstance(meta, dict):
        raise InvalidConfig(
            f"{js}: expected a JSON object, got {type(meta).__name__}")
    check_arrays(arrays, str(npz))
    check_meta(meta, str(js), strict=False)
    return RecordedRun(path=run_dir, arrays=arrays, meta=meta)


class Recorder:
    """Preallocated per-tick log of a walk (the arrays of :data:`RUN_ARRAYS`).

    Args:
        n: Ticks to hold.
        nq: Configuration size.
        nv: Velocity size.
        P: Contact points (both soles).
        max_bytes: Cap on the log, in [bytes]; default
            :func:`max_run_bytes`.
        estimated: Also hold the estimate's arrays (``q_est``, ...).

    Raises:
        InvalidConfig: The log would exceed the cap (checked before any
            allocation).
    """

    def __init__(self, n: int, nq: int, nv: int, P: int,
                 max_bytes: int | None = None, estimated: bool = False):
        check_run_size(n, nq, nv, P, max_bytes, estimated)
        self.i = 0
        sizes = _sizes(nq, nv, P)
        self.arrays: dict[str, np.ndarray] = {
            k: np.zeros((n,) + _shape(s, sizes), dtype=s.dtype)
            for k, s in RUN_ARRAYS.items()
            if s.per_tick and (estimated or not s.estimate)}

    @property
    def capacity(self) -> int:
        """Ticks the recorder can hold."""
        return len(self.arrays["t"])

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
        a["zmp_raw"][i] = out.zmp_raw
        a["com_vel"][i] = out.com_vel
        a["com_ref_vel"][i] = out.com_ref_vel
        a["com_ref_acc"][i] = out.com_ref_acc
        a["com_des_vel"][i] = out.com_des_vel
        a["com_des_acc"][i] = out.com_des_acc
        a["contact_points"][i] = points
        a["contact_forces"][i] = forces
        a["swing_target"][i] = out.swing_target
        a["stance"][i] = [out.stance[s] for s in SIDES]
        a["qp_time"][i] = out.qp_time
        a["qp_status"][i] = out.qp_status
        a["qp_iterations"][i] = out.qp_iterations
        a["tick_time"][i] = tick_time
        a["zmp_extension"][i] = out.zmp_extension
        self.i += 1

    def add_estimate(self, q: np.ndarray, v: np.ndarray,
                     contact: np.ndarray, trusted: np.ndarray) -> None:
        """Record the estimate of the tick last added."""
        a, i = self.arrays, self.i - 1
        a["q_est"][i] = q
        a["v_est"][i] = v
        a["contact_est"][i] = contact
        a["trusted_est"][i] = trusted

    def trimmed(self) -> dict[str, np.ndarray]:
        """Arrays cut to the ticks recorded."""
        return {k: v[:self.i] for k, v in self.arrays.items()}
