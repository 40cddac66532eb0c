"""Stand-ins shared by the tests: an unsimulated walk, quiet sensors."""

import dataclasses

from wbc.app.walk import WalkResult

#: Summary figures the ``wbc walk`` summary prints, all zero.
_PRINTED = ("com_rms_error_x", "com_rms_error_y", "com_final_error",
            "zmp_rms_distance", "zmp_margin_min", "tick_time_median",
            "tick_time_p99", "tick_time_max", "real_time_factor",
            "com_final_speed", "duration_simulated")


def unsimulated_walk(run_dir=None) -> WalkResult:
    """A finished walk whose printed figures are all zero, no log."""
    summary = dict.fromkeys(_PRINTED, 0.0)
    summary.update(qp_failures=0, qp_fallbacks=0, qp_torque_holds=0,
                   ticks_over_period=0)
    return WalkResult(fell=False, fall_reason="", summary=summary, log={},
                      run_dir=run_dir)


def quiet_sensors(spec, *, exact_encoders: bool = False):
    """The same sensors without noise, bias nor offset (``exact_encoders``:
    and encoders of infinite resolution)."""
    imu = dataclasses.replace(spec.imu, gyro_noise=0.0, gyro_bias_walk=0.0,
                              accel_noise=0.0, accel_bias_walk=0.0)
    ft = spec.force_torque and dataclasses.replace(
        spec.force_torque, force_noise=0.0, torque_noise=0.0,
        force_offset=(0.0, 0.0, 0.0), torque_offset=(0.0, 0.0, 0.0))
    enc = dataclasses.replace(spec.encoders, resolution=0.0) \
        if exact_encoders else spec.encoders
    return dataclasses.replace(spec, imu=imu, force_torque=ft, encoders=enc)
