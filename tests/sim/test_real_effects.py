"""The ``real`` profile's effects, one statistic each (rates, latency, misses, lag, drift, gait)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import Config, PersonConfig, RobotConfig, load_config, merge_config
from rldwa.geometry import Pose2D
from rldwa.sim.gait import GaitPerson
from rldwa.sim.kinematics import OmniKinematics
from rldwa.sim.person import WalkingPerson
from rldwa.sim.simulator import Simulator
from rldwa.sim.timing import DelayLine, DriftingOdometry, FrameClock, MapLocalization, MissChain
from rldwa.types import Command
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import PersonRoute, Scenario

START = Pose2D(1.0, 5.0, 0.0)


def _open_world(route, start=START, duration=20.0) -> Scenario:
    g = OccupancyGrid.empty((20.0, 10.0), 0.05)
    g.add_wall((0.05, 9.95), (19.95, 9.95), 0.1)
    return Scenario("open", g, start, PersonRoute(np.asarray(route, float), speed=0.5), duration)


def test_miss_chain_gives_its_miss_fraction_in_bursts(rng):
    chain = MissChain(0.10, burst_frames=6.0)
    chain.reset(rng)
    miss = np.array([chain.step(rng) for _ in range(60_000)])
    assert miss.mean() == pytest.approx(0.10, abs=0.01)
    starts = np.flatnonzero(np.diff(miss.astype(int)) == 1)
    ends = np.flatnonzero(np.diff(miss.astype(int)) == -1)
    n = min(len(starts), len(ends))
    lengths = ends[ends > starts[0]][: n - 1] - starts[: n - 1]
    assert lengths.mean() == pytest.approx(6.0, rel=0.1)   # bursts, not independent frames


def test_miss_chain_off_draws_nothing(rng):
    chain = MissChain(0.0, 5.0)
    state = rng.bit_generator.state
    assert not any(chain.step(rng) for _ in range(100))
    assert rng.bit_generator.state == state


def test_frame_clock_runs_at_its_rate_between_steps():
    clock = FrameClock(30.0)
    times = clock.due(-1.0, 0.0)
    for k in range(20):  # 1 s of 0.05 s steps
        times += clock.due(k * 0.05, (k + 1) * 0.05)
    assert len(times) == 31 and times[0] == 0.0
    assert np.allclose(np.diff(times), 1 / 30)
    assert FrameClock(0.0).due(0.0, 0.05) == [0.05]


def test_delay_line_releases_after_the_latency():
    line = DelayLine(0.12)
    line.push(1.0, "a")
    assert line.pop_ready(1.1) == []
    assert line.pop_ready(1.12) == ["a"]


def test_simulator_delivers_detections_one_latency_late():
    sc = _open_world([[3.0, 5.0], [18.0, 5.0]])
    cfg = load_config({"sim": {"perception": "ideal"},
                       "perception": {"rate_hz": 30.0, "latency_s": 0.12}})
    sim = Simulator(sc, cfg, rng=np.random.default_rng(0))
    ages = []
    for _ in range(100):
        obs = sim.step(Command(0.3, 0.0, 0.0))
        if obs.person is not None:
            assert obs.person.frame == "base"
            ages.append(obs.time - obs.person.stamp)
    ages = np.array(ages)
    assert len(ages) > 90
    assert ages.min() >= 0.12 - 1e-9 and ages.max() <= 0.12 + 1 / 30 + 1e-9


def test_simulator_misses_about_the_configured_fraction_of_frames():
    sc = _open_world([[3.0, 5.0], [3.0, 5.0]], duration=200.0)
    cfg = load_config({"sim": {"perception": "ideal"},
                       "perception": {"rate_hz": 20.0, "miss_prob": 0.10}})
    sim = Simulator(sc, cfg, rng=np.random.default_rng(1))
    got = [sim.step(Command()).person is not None for _ in range(4000)]
    assert 1.0 - np.mean(got) == pytest.approx(0.10, abs=0.02)


def test_real_runs_are_bitwise_reproducible():
    sc = _open_world([[3.0, 5.0], [12.0, 6.0]])
    cfg = load_config(profile="real")
    logs = []
    for _ in range(2):
        sim = Simulator(sc, cfg, rng=np.random.default_rng(7))
        for k in range(60):
            sim.step(Command(0.2, 0.05, 0.3 * math.sin(0.1 * k)))
        logs.append(sim.log.to_arrays())
    for key in logs[0]:
        assert np.array_equal(logs[0][key], logs[1][key])


def test_actuator_lag_reaches_63_percent_after_tau():
    robot = RobotConfig(actuator_tau_s=0.1, acc_lin=100.0, acc_ang=100.0)
    kin = OmniKinematics(robot)
    v = Command()
    pose = Pose2D(0.0, 0.0, 0.0)
    dt = 0.01
    for _ in range(10):  # 0.1 s
        pose, v = kin.step(pose, Command(0.5, 0.0, 1.0), v, dt)
    assert v.vx == pytest.approx(0.5 * (1 - math.exp(-1)), rel=1e-6)
    assert v.omega == pytest.approx(1 - math.exp(-1), rel=1e-6)


def test_mecanum_slip_scales_the_body_motion():
    kin = OmniKinematics(RobotConfig(slip_vy=0.05, slip_omega=0.03))
    v = Command(0.0, 0.3, 1.0)
    pose, _ = kin.step(Pose2D(0.0, 0.0, 0.0), v, v, 0.05)
    assert pose.theta == pytest.approx(0.97 * 0.05)
    assert math.hypot(pose.x, pose.y) == pytest.approx(0.95 * 0.3 * 0.05, rel=1e-3)


def test_odometry_drift_is_about_one_percent_of_the_distance():
    errs = []
    for seed in range(300):
        odo = DriftingOdometry(0.01)
        a = Pose2D(0.0, 0.0, 0.0)
        odo.reset(a, np.random.default_rng(seed))
        for k in range(100):  # 10 m straight
            b = Pose2D(0.1 * (k + 1), 0.0, 0.0)
            odo.advance(a, b)
            a = b
        errs.append(odo.pose.x - 10.0)
    assert np.std(errs) == pytest.approx(0.10, rel=0.15)   # 1 % of 10 m


def _drive_loop(loc: MapLocalization | None, seed: int, laps: int = 6) -> np.ndarray:
    """Drive ``laps`` turning laps of a 2 m circle (~75 m, ~38 rad) with 1 % odometry drift;
    returns the map-frame position error at every 5 cm step, m."""
    rng = np.random.default_rng(seed)
    odo = DriftingOdometry(0.01)
    a = Pose2D(5.0, 5.0, 0.0)
    odo.reset(a, rng)
    if loc is not None:
        loc.reset(odo.pose, a, np.random.default_rng(seed + 1000))
    err = []
    n = int(laps * 2 * math.pi * 2.0 / 0.05)
    for k in range(n):
        th = (k + 1) * 0.05 / 2.0
        b = Pose2D(5.0 + 2.0 * math.sin(th), 5.0 + 2.0 * (1.0 - math.cos(th)), th)
        o = odo.advance(a, b)
        p = loc.step(o, b) if loc is not None else o
        err.append(math.hypot(p.x - b.x, p.y - b.y))
        a = b
    return np.asarray(err)


def test_map_localisation_bounds_the_drift_at_its_sigma():
    sigma = 0.05
    runs = [_drive_loop(MapLocalization(0.25, 0.2, sigma, 0.02), s) for s in range(20)]
    drift = [_drive_loop(None, s) for s in range(20)]
    # dead reckoning: the error grows with the distance (~1 % of 75 m at the end)
    assert np.median([d[-1] for d in drift]) > 0.2
    # localised: a radial error of two N(0, sigma^2) axes (Rayleigh, mean sigma sqrt(pi/2)) on
    # top of at most 0.25 m of drift since the last update, and no growth over the drive
    e = np.concatenate(runs)
    assert np.mean(e) == pytest.approx(sigma * math.sqrt(math.pi / 2), rel=0.15)
    assert max(r.max() for r in runs) < 6 * sigma
    half = len(runs[0]) // 2
    assert np.mean([r[half:].mean() for r in runs]) < 1.2 * np.mean([r[:half].mean() for r in runs])


def test_map_localisation_updates_on_travel_and_on_turn_and_is_off_at_zero():
    loc = MapLocalization(0.25, 0.2, 0.0, 0.0)  # exact fixes: the pose snaps to the truth
    odo, true = Pose2D(0.0, 0.0, 0.0), Pose2D(1.0, 2.0, 0.5)
    loc.reset(odo, true, np.random.default_rng(0))
    assert loc.updates == 1
    p = loc.step(Pose2D(0.2, 0.0, 0.0), Pose2D(9.0, 9.0, 0.0))  # 0.2 m < 0.25: held
    assert loc.updates == 1
    assert (p.x, p.y) == pytest.approx((1.0 + 0.2 * math.cos(0.5), 2.0 + 0.2 * math.sin(0.5)))
    p = loc.step(Pose2D(0.2, 0.0, 0.25), Pose2D(7.0, 1.0, 2.0))  # turned 0.25 rad: update
    assert loc.updates == 2 and tuple(p) == pytest.approx((7.0, 1.0, 2.0))
    off = MapLocalization(0.0, 0.2, 0.05, 0.02)
    off.reset(odo, true, np.random.default_rng(0))
    assert not off.active and tuple(off.step(Pose2D(3.0, 0.0, 0.0), true)) == (3.0, 0.0, 0.0)


def _walker(cfg: PersonConfig, seed: int) -> GaitPerson:
    route = PersonRoute(np.array([[0.0, 0.0], [100.0, 0.0]]), speed=0.5)
    return GaitPerson(WalkingPerson(route, 0.25), cfg, np.random.default_rng(seed), 150.0)


def test_gait_sway_has_its_amplitude_and_frequency():
    p = _walker(PersonConfig(sway_amplitude=0.02, sway_freq_hz=0.9), 0)
    t = np.arange(0.0, 60.0, 0.01)
    y = np.array([p.state(float(tt)).y for tt in t])
    assert np.max(np.abs(y)) == pytest.approx(0.02, rel=0.02)
    spec = np.abs(np.fft.rfft(y))
    f = np.fft.rfftfreq(len(y), 0.01)
    assert f[np.argmax(spec)] == pytest.approx(0.9, abs=0.05)


def test_gait_speed_jitter_and_stops():
    p = _walker(PersonConfig(speed_jitter=0.2, stop_rate_hz=0.05, stop_s=1.0), 3)
    t = np.arange(0.0, 140.0, 0.05)
    speed = np.array([math.hypot(p.state(float(tt)).vx, p.state(float(tt)).vy) for tt in t])
    moving = speed[speed > 0]
    assert np.std(moving) / 0.5 == pytest.approx(0.2, abs=0.05)
    assert 0.02 < np.mean(speed == 0) < 0.12   # about rate x length = 5 % standing


def test_with_gait_the_duration_counts_in_the_persons_own_time():
    """Stops and slow stretches do not shorten the walk: the run lasts until the person's
    route time reaches the duration (at most GAIT_EXTRA s longer)."""
    from rldwa.sim.simulator import GAIT_EXTRA

    sc = _open_world([(3.0, 5.0), (12.0, 5.0)], duration=20.0)  # 18 s of walk, 2 s margin
    slow = merge_config(Config(), {"person": {"stop_rate_hz": 0.2, "stop_s": 2.0}})
    sim = Simulator(sc, slow, rng=np.random.default_rng(1))
    while not sim.done:
        sim.step(Command(0.0, 0.0, 0.0))  # a standing robot: the run ends on the duration
    t = sim.time
    assert sim.walker.warp(t)[0] == pytest.approx(20.0, abs=0.06)
    assert 21.0 < t < 20.0 + GAIT_EXTRA  # the stops took ~ a third of the time
    plain = Simulator(sc, Config(), rng=np.random.default_rng(1))
    while not plain.done:
        plain.step(Command(0.0, 0.0, 0.0))
    assert plain.time == pytest.approx(20.0, abs=0.06)


def test_lidar_scans_at_its_rate_with_relative_noise():
    sc = _open_world([[3.0, 5.0], [3.0, 5.0]])
    cfg = load_config({"sim": {"perception": "ideal"},
                       "lidar": {"rate_hz": 5.5, "noise_frac": 0.01, "noise_std": 0.0}})
    sim = Simulator(sc, cfg, rng=np.random.default_rng(0))
    stamps = {sim.step(Command()).scan.stamp for _ in range(220)}  # 11 s
    assert len(stamps) == pytest.approx(5.5 * 11, abs=2)
    r = []
    for _ in range(300):
        sim._scan = None
        r.append(sim._sense(Command(), False, None).scan.ranges[270])  # +y: wall at ~5 m
    assert np.std(r) == pytest.approx(0.01 * np.mean(r), rel=0.2)


def test_d435_depth_noise_and_holes():
    from rldwa.profiles import REAL
    from rldwa.sim.camera import Camera

    cam_cfg = merge_config(Config(), {"camera": REAL["camera"]}).camera
    assert cam_cfg.depth_noise * 1.0**2 == pytest.approx(0.0036)   # D435 RMS at 1 m
    assert cam_cfg.depth_noise * 2.0**2 == pytest.approx(0.0144)   # and at 2 m
    cam = Camera(cam_cfg)
    g = OccupancyGrid.empty((10.0, 10.0), 0.05)
    rng, fx = np.random.default_rng(0), np.random.default_rng(1)
    person = np.array([[3.0, 5.0, math.pi]])
    frames = []
    for _ in range(400):
        look = cam.depth_lookup(g, Pose2D(1.0, 5.0, 0.0), person, rng, fx)
        frames.append(look(np.array([320, 321, 322]), np.array([200, 200, 200])))
    frames = np.array(frames)
    assert np.mean(frames == 0) == pytest.approx(0.05, abs=0.015)
    ok = (frames > 0).all(axis=1)
    d = frames[ok]
    corr = np.corrcoef(d[:, 0], d[:, 1])[0, 1]
    assert corr == pytest.approx(0.5, abs=0.15)      # half the variance shared by the frame
    assert np.std(d[:, 0]) == pytest.approx(0.0036 * np.mean(d[:, 0]) ** 2, rel=0.15)


def test_profiles_merge_under_the_file_and_name_the_bad_one(tmp_path):
    from rldwa.errors import ConfigError

    real = load_config(profile="real")
    assert real.sim.profile == "real" and real.perception.latency_s == 0.12
    assert real.robot.actuator_tau_s == 0.1 and real.lidar.rate_hz == 5.5
    f = tmp_path / "p.yaml"
    f.write_text("sim: {profile: real}\nperception: {latency_s: 0.2}\n")
    c = load_config(f)
    assert c.perception.latency_s == 0.2 and c.perception.rate_hz == 30.0
    ideal = load_config(f, profile="ideal")
    assert ideal.sim.profile == "ideal" and ideal.perception.rate_hz == 0.0
    assert ideal.perception.latency_s == 0.2
    assert load_config(profile="ideal") == Config()
    with pytest.raises(ConfigError, match="profile"):
        load_config(profile="fantasy")
    with pytest.raises(ConfigError, match=r"perception\.sync"):
        load_config({"perception": {"sync": "soon"}})
    with pytest.raises(ConfigError, match="miss_prob"):
        load_config({"perception": {"miss_prob": 1.0}})


def test_false_detections_come_at_their_rate_inside_the_view():
    sc = _open_world([[3.0, 5.0], [3.0, 5.0]], start=Pose2D(1.0, 5.0, math.pi), duration=200.0)
    cfg = load_config({"sim": {"perception": "ideal"},
                       "perception": {"rate_hz": 20.0, "false_prob": 0.05}})
    sim = Simulator(sc, cfg, rng=np.random.default_rng(2))   # facing away: nobody in view
    got = [sim.step(Command()).person for _ in range(4000)]
    false = [m for m in got if m is not None]
    assert len(false) / 4000 == pytest.approx(0.05, abs=0.01)
    half = 0.5 * cfg.camera.hfov
    assert all(m.track_id == -1 and m.frame == "base" and abs(math.atan2(m.y, m.x)) <= half
               for m in false)


def test_map_localisation_error_wanders_with_its_correlation_length():
    sigma, corr = 0.05, 2.0
    errs = []
    for seed in range(10):
        loc = MapLocalization(0.25, 0.2, sigma, 0.0, corr_dist=corr)
        a = Pose2D(0.0, 0.0, 0.0)
        loc.reset(a, a, np.random.default_rng(seed))
        e = []
        for k in range(1, 4001):  # 200 m straight in 5 cm steps, exact odometry
            b = Pose2D(0.05 * k + 1e-9, 0.0, 0.0)
            n = loc.updates
            p = loc.step(b, b)
            if loc.updates > n:
                e.append(p.y)
        errs.append(np.asarray(e))
    e = np.concatenate(errs)
    assert np.std(e) == pytest.approx(sigma, rel=0.1)  # stationary spread: sigma
    lag1 = np.mean([np.corrcoef(x[:-1], x[1:])[0, 1] for x in errs])
    assert lag1 == pytest.approx(math.exp(-0.25 / corr), abs=0.05)  # one update = 0.25 m
