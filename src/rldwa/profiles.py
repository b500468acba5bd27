"""Sensing and actuation profiles: ``ideal`` (today's best case) and ``real`` (the paper's robot).

A profile is a set of parameter values merged *under* a parameter file's own values
(:func:`rldwa.config.load_config` does it when the file, or ``--profile``, names
``sim.profile``), so every effect stays overridable one key at a time, e.g.
``--profile real --params lat.yaml`` with ``perception: {latency_s: 0.2}``.

``ideal``
    The defaults of :mod:`rldwa.config`: a detection and a scan at every 20 Hz control step, no
    latency, exact odometry, commands executed at once (only the acceleration limit), the
    person walking at constant speed. Bitwise the behaviour before profiles existed.

``real`` (:data:`REAL`), one value per effect with its source; *assumption* marks the values
that no data sheet or measurement gives and that were set by judgement, not tuned to a result:

camera + pose estimator
    - ``perception.rate_hz = 30``: PoseNet on a Coral Edge TPU at the D435i's 30 FPS (the paper,
      section III-A).
    - ``perception.latency_s = 0.12``: capture-to-use latency of the D435 colour stream,
      66-133 ms reported in the realsense-ros and librealsense issue trackers (frame transport
      and decoding), plus the Edge TPU inference (PoseNet MobileNet ~15 ms, Coral benchmarks)
      inside that range.
    - ``perception.miss_prob = 0.10``, ``perception.miss_burst_s = 0.2``: whole-frame misses of
      the pose estimator in bursts (motion blur, partial views); ~10 % and the burst length are
      *assumptions* (a two-state Markov chain).
    - ``perception.false_prob = 0.005``: a false detection in 1 frame out of 200 (*assumption*:
      "rare").
    - ``camera.pixel_noise = 5``: keypoint jitter of a light pose network at 640x480, ~5 px
      (*assumption*; PoseNet's output stride 16 quantises keypoints to 16 px before offsets).
    - ``camera.depth_noise = 0.0036``: the D435 depth RMS formula (Intel, "Tuning depth cameras
      for best performance"): ``RMS = d^2 * subpixel / (f_px * baseline)`` with subpixel 0.08,
      baseline 50 mm and f_px ~447 at 848x480 gives 3.6 mm at 1 m and 14 mm at 2 m.
    - ``camera.depth_frame_corr = 0.5``: half of that variance common to a frame (the stereo
      error of a flat patch is mostly an offset; *assumption*); ``camera.depth_hole_prob = 0.05``:
      5 % of depth pixels without a stereo match on clothing (*assumption*; the pipeline takes the
      median of a 5 x 5 window).

LiDAR (RPLIDAR A1M8 data sheet)
    - ``lidar.rate_hz = 5.5``: the typical scan frequency; ``lidar.noise_frac = 0.01``: range
      accuracy 1 % of the distance (below 3 m; 2-2.5 % beyond).

base (Marvin, four mecanum wheels)
    - ``robot.actuator_tau_s = 0.1``: first-order lag of the wheel velocity loops and the base
      controller (*assumption*, typical of small DC-motor bases).
    - ``robot.acc_lin = 2.5``, ``robot.acc_ang = 3.2``: Nav2 DWB's default acceleration limits
      (``acc_lim_x`` / ``acc_lim_y`` 2.5 m/s^2, ``acc_lim_theta`` 3.2 rad/s^2).
    - ``robot.slip_vy = 0.05``, ``robot.slip_omega = 0.03``: mecanum rollers lose part of the
      lateral and rotational motion (*assumption*; lateral errors of a few percent are reported
      for mecanum platforms).
    - ``robot.odom_drift = 0.01``: the RealSense T265 (the paper's odometry) data sheet's
      drift, < 1 % of the distance travelled.
    - map localisation (the follower plans against the static map, so it needs its pose in it,
      as Nav2's AMCL gives): ``robot.loc_update_dist = 0.25``, ``robot.loc_update_angle = 0.2``,
      Nav2 AMCL's defaults (``update_min_d``, ``update_min_a``); the error after an update
      ``robot.loc_sigma_xy = 0.05`` m per axis and ``robot.loc_sigma_theta = 0.02`` rad
      (*assumption*: laser Monte-Carlo localisation is accurate to a few centimetres,
      Röwekämper et al., "On the position accuracy of mobile robot localization based on
      particle filters combined with scan matching", IROS 2012; the paper's RPLIDAR A1 is a
      low-end scanner, hence the upper end); the error is correlated along the path
      (``robot.loc_corr_dist = 2.0`` m, *assumption*: a particle cloud moves with the odometry
      and is only reweighted by each scan, so its mean wanders rather than jumps).

person
    - ``person.sway_amplitude = 0.02`` at ``person.sway_freq_hz = 0.9``: the body centre moves
      ~4 cm peak to peak sideways once per stride (Orendurff et al. 2004, mediolateral centre of
      mass displacement; strides at half the ~1.8 Hz step cadence).
    - ``person.speed_jitter = 0.2``: indoor walking speed varies by ~20 % (*assumption*);
      ``person.stop_rate_hz = 0.03``, ``person.stop_s = 1.0``: a short stop about every 30 s
      (*assumption*).

tracker (not a sensor: the pipeline's answer to the above)
    - ``tracking.max_age_s = 0.5``, ``tracking.confirm_s = 0.1``, ``tracking.keep_confirmed``:
      track age and confirmation as durations with DeepSORT's track states (Wojke et al. 2017:
      ``max_age`` 30 frames = 1 s at 30 FPS, ``n_init`` 3), so a burst of misses or a lower frame
      rate does not drop the person. ``ideal`` keeps the SORT reference's frame counts (max_age 1,
      min_hits 3) so that its results stay bitwise those before profiles.

The evaluation metric gets the paper's measurement too (:func:`rldwa.eval.metrics.uwb_bearing`:
UWB sigma 0.10 m at 10 Hz, the tag held 0.2 m off the body centre), under both profiles.
"""

from __future__ import annotations

from typing import Any

PROFILES: tuple[str, ...] = ("ideal", "real")

#: The ``real`` profile's values (see the module docstring for their sources).
REAL: dict[str, dict[str, Any]] = {
    "sim": {"profile": "real"},
    "perception": {"rate_hz": 30.0, "latency_s": 0.12, "miss_prob": 0.10, "miss_burst_s": 0.2,
                   "false_prob": 0.005},
    "camera": {"pixel_noise": 5.0, "depth_noise": 0.0036, "depth_frame_corr": 0.5,
               "depth_hole_prob": 0.05},
    "lidar": {"rate_hz": 5.5, "noise_frac": 0.01},
    "robot": {"actuator_tau_s": 0.1, "acc_lin": 2.5, "acc_ang": 3.2, "slip_vy": 0.05,
              "slip_omega": 0.03, "odom_drift": 0.01, "loc_update_dist": 0.25,
              "loc_update_angle": 0.2, "loc_sigma_xy": 0.05, "loc_sigma_theta": 0.02,
              "loc_corr_dist": 2.0},
    "person": {"sway_amplitude": 0.02, "sway_freq_hz": 0.9, "speed_jitter": 0.2,
               "stop_rate_hz": 0.03, "stop_s": 1.0},
    "tracking": {"max_age_s": 0.5, "confirm_s": 0.1, "keep_confirmed": True},
}


def profile_values(name: str) -> dict[str, dict[str, Any]]:
    """The parameter overrides of profile ``name`` (``ideal``: none but its name).

    Raises
    ------
    ValueError
        Unknown profile.
    """
    if name == "ideal":
        return {"sim": {"profile": "ideal"}}
    if name == "real":
        return {k: dict(v) for k, v in REAL.items()}
    raise ValueError(f"unknown profile {name!r}; choose from {', '.join(PROFILES)}")


__all__ = ["PROFILES", "REAL", "profile_values"]
