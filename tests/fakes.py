"""Stand-ins shared by the CLI tests: a walk that was not simulated."""

from wbc.app.walk import WalkResult

#: Summary figures the ``wbc walk`` summary prints, all zero.
_PRINTED = ("com_rms_error_x", "com_rms_error_y", "com_final_error",
            "zmp_rms_distance", "zmp_margin_min", "tick_time_median",
            "tick_time_p99", "tick_time_max", "real_time_factor",
            "com_final_speed", "duration_simulated")


def unsimulated_walk(run_dir=None) -> WalkResult:
    """A finished walk whose printed figures are all zero, no log."""
    summary = dict.fromkeys(_PRINTED, 0.0)
    summary.update(qp_failures=0, qp_fallbacks=0, qp_torque_holds=0)
    return WalkResult(fell=False, fall_reason="", summary=summary, log={},
                      run_dir=run_dir)
