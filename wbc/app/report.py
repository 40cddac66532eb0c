"""``wbc report``: run the four walks of Talos and write docs/walking.md."""

from __future__ import annotations

import math
import platform
import shutil
from importlib.metadata import version
from pathlib import Path
from typing import Any

from ..exceptions import InvalidConfig
from .walk import WalkConfig, WalkResult, run_walk

WALKS = {
    "a": ("10 steps straight ahead, 0.25 m steps",
          WalkConfig(gait="straight", steps=10, step_length=0.25)),
    "b": ("90 degree turn over 10 steps",
          WalkConfig(gait="turn", steps=10, turn_angle=math.pi / 2)),
    "c": ("20 s of stepping in place",
          WalkConfig(gait="in-place", duration=20.0)),
    "d": ("the paper's periodic gait (10-13) scaled to Talos",
          WalkConfig(gait="paper", steps=10)),
}

WALK_D_NOTE = (
    "Walk (d) is the paper's periodic footstep and ZMP pattern (10)-(11) "
    "on Talos's real feet (A = half the sole-centre separation, 0.085 m, "
    "ERRATA 10; B = 0.25 m; T0 = 1 s, of which 0.2 s double support where "
    "the paper's ZMP jumps), started and stopped at rest. Its COG "
    "reference comes from the bounded planner, the n -> infinity limit "
    "of the Fourier series (12)-(13) (two-sided exponential kernel) with "
    "start/stop windows, because the truncated series (12)-(13) starts "
    "moving (c_x(0) = -B/2, c_y'(0) != 0) and never stops; the Fourier "
    "planner itself is reproduced on the paper's model in docs/paper.md.")

ROWS = [
    ("fell", "fell", "{}"),
    ("simulated time [s]", "duration_simulated", "{:.2f}"),
    ("COM RMS error x [mm]", "com_rms_error_x", "{:.2f}", 1e3),
    ("COM RMS error y [mm]", "com_rms_error_y", "{:.2f}", 1e3),
    ("final COM error to plan [mm]", "com_final_error", "{:.3f}", 1e3),
    ("measured ZMP RMS distance to reference [mm]", "zmp_rms_distance",
     "{:.1f}", 1e3),
    ("ZMP stability margin, min [mm]", "zmp_margin_min", "{:.1f}", 1e3),
    ("ZMP stability margin, median [mm]", "zmp_margin_median", "{:.1f}",
     1e3),
    ("max stance sole slip [mm]", "max_sole_slip", "{:.3f}", 1e3),
    ("max stance sole tilt [deg]", "max_sole_tilt_deg", "{:.3f}"),
    ("friction cone max excess |f_t| - mu f_n [N]",
     "friction_cone_max_excess", "{:.1e}"),
    ("peak torque / limit", "tau_over_limit_max", "{:.3f}"),
    ("QP failures", "qp_failures", "{}"),
    ("QP cold restarts", "qp_cold_restarts", "{}"),
    ("QP iterations median / p99", ("qp_iterations_median",
                                    "qp_iterations_p99"), "{:.0f} / {:.0f}"),
    ("QP solve time median / p99 [ms]", ("qp_time_median", "qp_time_p99"),
     "{:.3f} / {:.3f}", 1e3),
    ("control tick median / p99 [ms]", ("tick_time_median",
                                        "tick_time_p99"),
     "{:.3f} / {:.3f}", 1e3),
    ("real-time factor (sim time / wall time)", "real_time_factor",
     "{:.2f}"),
]


def _cell(result: WalkResult, row: tuple) -> str:
    keys, fmt = row[1], row[2]
    scale = row[3] if len(row) > 3 else 1.0
    s = dict(result.summary, fell=result.fell)
    if isinstance(keys, tuple):
        return fmt.format(*(s[k] * scale for k in keys))
    value = s[keys]
    if isinstance(value, bool) or scale == 1.0:
        return fmt.format(value)
    return fmt.format(value * scale)


def walking_report(out_dir: str | Path = "out/report",
                   doc: str | Path | None = "docs/walking.md",
                   walks: str = "abcd") -> dict[str, Any]:
    """Run the walks, write each run to ``out_dir/<walk>`` and the table.

    Args:
        out_dir: Folder of the runs.
        doc: Markdown file to write, or None.
        walks: Which walks, letters among ``abcd``.

    Returns:
        The results per walk letter.

    Raises:
        InvalidConfig: A letter of ``walks`` names no walk.
    """
    unknown = sorted(set(walks) - set(WALKS))
    if unknown or not walks:
        raise InvalidConfig(
            f"Expected walks among {''.join(WALKS)}, got '{walks}'")
    out = Path(out_dir)
    results = {}
    for key in walks:
        title, config = WALKS[key]
        print(f"walk ({key}): {title}", flush=True)
        results[key] = run_walk(config, out_dir=out / key, progress=True,
                                replay=False)
    if doc is not None:
        img = Path(doc).parent / "img"
        img.mkdir(parents=True, exist_ok=True)
        for key in walks:
            src = out / key / "zmp_com.png"
            if src.is_file():
                shutil.copyfile(src, img / f"walk_{key}_zmp_com.png")
        lines = [
            "# Walks of Talos",
            "",
            "Closed loop at 1 kHz: footstep plan -> ZMP reference -> "
            "bounded COG reference -> indirect ZMP controller (gamma 10, "
            "zeta 0.707, commanded ZMP clamped to the support polygon) -> "
            "task-space QP (ProxQP) -> torques -> Pinocchio 4 contact "
            "plant (ADMM, 4 corner contacts per sole, mu 0.8, dt 1 ms). "
            "The controller reads only q, v and the measured contact "
            "forces. Regenerate with `wbc report` "
            "(writes this file and the runs in out/report/).",
            "",
            WALK_D_NOTE,
            "",
            "| | " + " | ".join(f"({k}) {WALKS[k][0]}" for k in walks)
            + " |",
            "|---|" + "---|" * len(walks),
        ]
        for row in ROWS:
            lines.append(f"| {row[0]} | " + " | ".join(
                _cell(results[k], row) for k in walks) + " |")
        lines += [
            "",
            "Definitions: COM errors are real minus planned reference "
            "COG; the ZMP is measured from the plant's contact forces; "
            "the stability margin is the signed distance from the "
            "measured ZMP to the edge of the convex hull of the loaded "
            "soles; slip is the largest horizontal drift of a loaded "
            "sole's centre while it stays loaded; tilt is from the "
            "height spread of its corners.",
            "",
            f"Machine: {platform.machine()}, {platform.processor() or ''} "
            f"Python {platform.python_version()}, pin {version('pin')}, "
            f"proxsuite {version('proxsuite')}, numpy {version('numpy')}. "
            "Timings are from a single run on a shared 2-core machine: "
            "compare them only within a run.",
            "",
        ]
        for k in walks:
            lines.append(f"![walk ({k})](img/walk_{k}_zmp_com.png)")
        Path(doc).write_text("\n".join(lines) + "\n")
    return results
