"""Inverse kinematics: FK(IK(T)) = T for every solution, the original joints among them,
the numerical solver on the calibrated (thesis) model, and the failures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import frame_spec, load_toml, random_q_deg, rotation_error

N = 200
POS_TOL_MM = 1e-9
ROT_TOL_RAD = 1e-9
Q_TOL_DEG = 1e-6


def joint_distance_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Largest joint difference, joints 4 and 6 (range beyond ±180°) modulo 360°."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[[3, 5]] = (d[[3, 5]] + 180.0) % 360.0 - 180.0
    return float(np.abs(d).max())


def shoulder_distance_mm(robot: trical.Robot, q: np.ndarray) -> float:
    """Distance of the wrist centre (origin of F4) from axis 1 (z of F1)."""
    f = robot.link_frames(q)
    v = f[4][:3, 3] - f[1][:3, 3]
    z1 = f[1][:3, 2]
    return float(np.linalg.norm(v - z1 * (v @ z1)))


def away_from_singularities(robot: trical.Robot, q: np.ndarray) -> np.ndarray:
    """Rows of q off the wrist singularity (|q5| > 0.1°) and with the wrist centre more
    than 1 mm from axis 1 (shoulder singularity), where configurations are defined."""
    keep = np.abs(q[:, 4]) > 0.1
    keep &= np.array([shoulder_distance_mm(robot, qi) > 1.0 for qi in q])
    return q[keep]


def check_round_trip(robot: trical.Robot, model: dict, q: np.ndarray, *, all_configs: bool) -> None:
    """FK(IK(FK(q))) = FK(q) for every solution, q among them; with `all_configs` every
    solution's flags equal `configuration` of its joints, else only the original's."""
    lim = np.array([j["limits_deg"] for j in model["joints"]])
    targets = robot.fk_many(q)
    for qi, target in zip(q, targets):
        sols = robot.ik_solutions(target)
        assert 1 <= len(sols) <= 8
        for s in sols:
            qs = s["q_deg"]
            assert qs.shape == (6,)
            assert np.all(qs >= lim[:, 0]) and np.all(qs <= lim[:, 1]), qs
            t = robot.fk(qs)
            dp = float(np.linalg.norm(t[:3, 3] - target[:3, 3]))
            dr = rotation_error(t[:3, :3], target[:3, :3])
            assert dp < POS_TOL_MM and dr < ROT_TOL_RAD, (qi, qs, dp, dr)
            if all_configs:
                assert robot.configuration(qs) == {k: s[k] for k in ("shoulder", "elbow", "wrist")}
        dist = [joint_distance_deg(s["q_deg"], qi) for s in sols]
        k = int(np.argmin(dist))
        assert dist[k] < Q_TOL_DEG, f"q = {qi} not among the {len(sols)} solutions (nearest {dist[k]:.3e}°)"
        orig = sols[k]
        assert robot.configuration(qi) == {key: orig[key] for key in ("shoulder", "elbow", "wrist")}


def test_ik_round_trip_nominal_analytic(nominal_path: Path, rng: np.random.Generator) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    assert robot.is_analytic()
    model = load_toml(nominal_path)
    check_round_trip(robot, model, random_q_deg(model, rng, N), all_configs=True)


def test_ik_round_trip_thesis_numeric(thesis_path: Path, rng: np.random.Generator) -> None:
    """The thesis model (β2, perturbed α, a4, a5, compliances) needs the numerical solver."""
    robot = trical.Robot.from_toml(thesis_path)
    assert not robot.is_analytic()
    model = load_toml(thesis_path)
    q = away_from_singularities(robot, random_q_deg(model, rng, 2 * N))[:N]
    assert len(q) == N
    check_round_trip(robot, model, q, all_configs=True)


def test_ik_solution_configurations(model_path: Path, rng: np.random.Generator) -> None:
    robot = trical.Robot.from_toml(model_path)
    for qi in away_from_singularities(robot, random_q_deg(load_toml(model_path), rng, 80)):
        sols = robot.ik_solutions(robot.fk(qi))
        keys = set()
        for s in sols:
            assert set(s) == {"q_deg", "shoulder", "elbow", "wrist"}
            assert s["shoulder"] in ("front", "back")
            assert s["elbow"] in ("up", "down")
            assert s["wrist"] in ("noflip", "flip")
            flags = (s["shoulder"], s["elbow"], s["wrist"])
            assert flags not in keys, "one solution per configuration"
            keys.add(flags)
        plain = robot.ik(robot.fk(qi))
        assert len(plain) == len(sols)
        for a, b in zip(plain, sols):
            np.testing.assert_array_equal(a, b["q_deg"])


# Poses near branch boundaries of the calibrated model, where Newton from one seed can
# slide into the neighbouring branch (found by this suite in an earlier core).


def test_numeric_ik_near_stretched_elbow(thesis_path: Path) -> None:
    """q3 ≈ 6°: the analytic projection finds the pose just out of reach; the calibrated
    arm reaches it, and IK must find it."""
    robot = trical.Robot.from_toml(thesis_path)
    q = np.array([112.4822418, -35.69715567, 6.09147918, -33.89477445, 43.23638549, -176.56953272])
    sols = robot.ik(robot.fk(q))
    assert min(joint_distance_deg(s, q) for s in sols) < Q_TOL_DEG


def test_numeric_ik_near_wrist_singularity(thesis_path: Path) -> None:
    """|q5| = 0.3°: every solution's flags are those of its joints, the original is found."""
    robot = trical.Robot.from_toml(thesis_path)
    q = np.array([-103.43313808, 38.96651346, 142.81775476, -129.54915475, -0.31302625, 90.79646527])
    sols = robot.ik_solutions(robot.fk(q))
    for s in sols:
        assert robot.configuration(s["q_deg"]) == {k: s[k] for k in ("shoulder", "elbow", "wrist")}
    assert min(joint_distance_deg(s["q_deg"], q) for s in sols) < Q_TOL_DEG


def test_configuration_of_home_and_flip(nominal_path: Path) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    assert robot.configuration([0, -90, 90, 0, 30, 0]) == {"shoulder": "front", "elbow": "up", "wrist": "noflip"}
    assert robot.configuration([0, -90, 90, 0, -30, 0])["wrist"] == "flip"


def test_ik_pose_as_xyz_zyx(model_path: Path, rng: np.random.Generator) -> None:
    """A length-6 [x, y, z, alpha, beta, gamma] pose (mm, deg, Tr·Rz·Ry·Rx) equals its matrix."""
    robot = trical.Robot.from_toml(model_path)
    for qi in random_q_deg(load_toml(model_path), rng, 20):
        t = robot.fk(qi)
        r = t[:3, :3]
        beta = math.asin(-r[2, 0])
        alpha = math.atan2(r[1, 0], r[0, 0])
        gamma = math.atan2(r[2, 1], r[2, 2])
        xyzabc = [*t[:3, 3], *np.degrees([alpha, beta, gamma])]
        m = frame_spec({"xyz_mm": xyzabc[:3], "zyx_deg": xyzabc[3:]})
        np.testing.assert_allclose(m, t, atol=1e-9)
        for s in robot.ik(xyzabc):
            ts = robot.fk(s)
            assert np.linalg.norm(ts[:3, 3] - t[:3, 3]) < 1e-8
            assert rotation_error(ts[:3, :3], t[:3, :3]) < 1e-9


def test_ik_unreachable(model_path: Path) -> None:
    robot = trical.Robot.from_toml(model_path)
    with pytest.raises(trical.KinematicsError, match="unreachable"):
        robot.ik([5000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(trical.TricalError):
        robot.ik_solutions([5000.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_ik_bad_input(nominal_path: Path) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    good = robot.fk([0, -90, 90, 0, 45, 0])
    with pytest.raises(ValueError, match="not finite"):
        robot.ik([np.nan, 0, 0, 0, 0, 0])
    bad = good.copy()
    bad[0, 3] = np.inf
    with pytest.raises(ValueError):
        robot.ik(bad)
    with pytest.raises(ValueError, match="shape"):
        robot.ik(good[:3])
    with pytest.raises(ValueError, match="shape"):
        robot.ik([1.0, 2.0, 3.0])
    scaled = good.copy()
    scaled[:3, :3] *= 2.0
    with pytest.raises(ValueError, match="rotation"):
        robot.ik(scaled)
    mirrored = good.copy()
    mirrored[:3, 0] *= -1.0
    with pytest.raises(ValueError, match="rotation"):
        robot.ik(mirrored)
    last = good.copy()
    last[3, 0] = 1.0
    with pytest.raises(ValueError, match="last row"):
        robot.ik(last)
