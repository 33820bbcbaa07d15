"""trical.simulate: true robots and measurements taken on them, checked with numpy."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import load_toml


def test_module_layout() -> None:
    from trical import simulate

    assert trical.simulate is simulate
    assert sorted(simulate.__all__) == ["ball_measurements", "tracker_points", "true_robot"]
    assert simulate.true_robot is trical._trical.simulate_true_robot


# Half-ranges of ErrorMagnitudes::default, by parameter kind (docs in the stubs).
DEFAULTS = {
    "length_mm": 0.5,
    "angle_deg": 0.05,
    "beta_deg": 0.02,
    "base_mm": 2.0,
    "base_deg": 0.3,
    "tool_mm": 0.2,
    "tool_deg": 0.05,
    "compliance_deg_per_nm": 0.03,
}


def kind(name: str) -> str:
    if name.startswith(("base_", "tool_")):
        frame, k = name.split("_")
        return f"{frame}_mm" if k in "xyz" else f"{frame}_deg"
    head = name.rstrip("0123456789")
    return {
        "a": "length_mm",
        "d": "length_mm",
        "alpha": "angle_deg",
        "theta": "angle_deg",
        "beta": "beta_deg",
        "c": "compliance_deg_per_nm",
    }[head]


def test_true_robot_perturbs_the_listed_parameters_within_their_magnitudes(
    nominal: trical.Robot,
) -> None:
    start = nominal.parameters()
    listed = nominal.identified_parameter_names()
    t1 = trical.simulate.true_robot(nominal, 7)
    p1 = t1.parameters()
    for name in trical.PARAMETER_NAMES:
        delta = p1[name] - start[name]
        if name in listed:
            assert delta != 0.0, name
            assert abs(delta) <= DEFAULTS[kind(name)] + 1e-12, (name, delta)
        else:
            assert delta == 0.0, name
    # Seeded: the same seed gives the same robot, another seed another one.
    assert trical.simulate.true_robot(nominal, 7).parameters() == p1
    assert trical.simulate.true_robot(nominal, 8).parameters() != p1
    # Spread: over the 31 parameters, the errors use their ranges.
    rel = [abs(p1[n] - start[n]) / DEFAULTS[kind(n)] for n in listed]
    assert max(rel) > 0.5


def test_true_robot_options(nominal: trical.Robot) -> None:
    start = nominal.parameters()
    t = trical.simulate.true_robot(nominal, 3, parameters=["a2", "tool_z"], magnitudes={"length_mm": 5.0})
    p = t.parameters()
    changed = {n for n in trical.PARAMETER_NAMES if p[n] != start[n]}
    assert changed == {"a2", "tool_z"}
    assert abs(p["a2"] - start["a2"]) <= 5.0 and abs(p["tool_z"] - start["tool_z"]) <= 0.2
    zero = trical.simulate.true_robot(nominal, 3, magnitudes={k: 0.0 for k in DEFAULTS})
    assert zero.parameters() == start
    with pytest.raises(ValueError, match="unknown key `length`"):
        trical.simulate.true_robot(nominal, 3, magnitudes={"length": 1.0})
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="angle_deg"):
            trical.simulate.true_robot(nominal, 3, magnitudes={"angle_deg": bad})
    with pytest.raises(trical.ModelError, match="unknown parameter"):
        trical.simulate.true_robot(nominal, 3, parameters=["zz"])
    # Integers no seed can be: ValueError naming the range, not OverflowError.
    for seed in (-1, 10**30):
        with pytest.raises(ValueError, match="whole number from 0 to 18446744073709551615"):
            trical.simulate.true_robot(nominal, seed)


def test_ball_measurements_layout_limits_and_determinism(
    truth: trical.Robot, artifact: trical.Artifact, thesis_path: Path
) -> None:
    m = trical.simulate.ball_measurements(truth, artifact, 6, seed=2, margin_deg=8.0)
    assert len(m) == 24
    np.testing.assert_array_equal(m.ball, np.repeat([1, 2, 3, 4], 6))
    assert np.isnan(m.payload_kg).all()
    lim = np.array([j["limits_deg"] for j in load_toml(thesis_path)["joints"]], dtype=float)
    # Noise moves the readings by ~1e-3 degrees at most a few sigma.
    assert np.all(m.q_deg >= lim[:, 0] + 8.0 - 0.01) and np.all(m.q_deg <= lim[:, 1] - 8.0 + 0.01)
    again = trical.simulate.ball_measurements(truth, artifact, 6, seed=2, margin_deg=8.0)
    np.testing.assert_array_equal(again.q_deg, m.q_deg)
    np.testing.assert_array_equal(again.r_mm, m.r_mm)
    other = trical.simulate.ball_measurements(truth, artifact, 6, seed=3, margin_deg=8.0)
    assert not np.array_equal(other.q_deg, m.q_deg)


def test_probe_axis_stays_in_the_cone(truth: trical.Robot, artifact: trical.Artifact) -> None:
    """The TCP's z axis (the probe points along −z) is within cone_deg of world up."""
    for cone in (10.0, 45.0):
        m = trical.simulate.ball_measurements(truth, artifact, 8, seed=4, cone_deg=cone, noise_free=True)
        z = truth.fk_many(m.q_deg)[:, :3, 2]
        tilt = np.degrees(np.arccos(np.clip(z[:, 2], -1, 1)))
        assert tilt.max() <= cone + 1e-9


def test_ball_measurement_noise_has_the_requested_size(
    truth: trical.Robot, artifact: trical.Artifact, artifact_path: Path
) -> None:
    """Indicator noise alone: the readings r differ from the true ball centre in the TCP
    frame of the (exact) joints by the requested standard deviation; encoder noise alone
    moves the arm's prediction by about the lever arm times the joint noise."""
    centres = {b["id"]: b["xyz_mm"] for b in load_toml(artifact_path)["balls"]}

    def r_true(m: trical.Measurements) -> np.ndarray:
        t = truth.fk_many(m.q_deg)
        c = np.array([centres[int(b)] for b in m.ball], dtype=float)
        return np.einsum("nji,nj->ni", t[:, :3, :3], c - t[:, :3, 3])

    kw = dict(seed=9, max_offset_mm=1.0)
    noisy = trical.simulate.ball_measurements(
        truth, artifact, 100, noise={"joint_deg": 0.0, "indicator_mm": 0.05}, **kw
    )
    d = noisy.r_mm - r_true(noisy)
    assert d.std() == pytest.approx(0.05, rel=0.05)
    assert abs(d.mean()) < 0.01
    joint = trical.simulate.ball_measurements(
        truth, artifact, 100, noise={"joint_deg": 0.01, "indicator_mm": 0.0}, **kw
    )
    d = np.linalg.norm(joint.r_mm - r_true(joint), axis=1)
    # 0.01° on six joints with lever arms of a few hundred mm: ~0.1 mm.
    assert 0.02 < np.sqrt(np.mean(d**2)) < 0.5
    clean = trical.simulate.ball_measurements(truth, artifact, 100, noise_free=True, **kw)
    assert np.abs(clean.r_mm - r_true(clean)).max() < 1e-9


def test_ball_measurement_errors(truth: trical.Robot, artifact: trical.Artifact) -> None:
    with pytest.raises(TypeError, match="contradict"):
        trical.simulate.ball_measurements(truth, artifact, 2, noise={"joint_deg": 0.0}, noise_free=True)
    with pytest.raises(ValueError, match="unknown key `joints_deg`"):
        trical.simulate.ball_measurements(truth, artifact, 2, noise={"joints_deg": 0.0})
    with pytest.raises(ValueError, match="indicator_mm"):
        trical.simulate.ball_measurements(truth, artifact, 2, noise={"indicator_mm": -1.0})
    for kw in ({"cone_deg": -1.0}, {"cone_deg": 200.0}, {"max_offset_mm": math.nan}, {"margin_deg": -2.0}):
        with pytest.raises(ValueError):
            trical.simulate.ball_measurements(truth, artifact, 2, **kw)  # type: ignore[arg-type]
    far = trical.Artifact.from_toml_str(
        'name = "far"\nball_diameter_mm = 25.4\n[[balls]]\nid = 1\nxyz_mm = [5000.0, 0.0, 0.0]\n'
    )
    with pytest.raises(trical.KinematicsError, match="ball 1"):
        trical.simulate.ball_measurements(truth, far, 2)


def test_tracker_points(truth: trical.Robot, thesis_path: Path) -> None:
    pts = trical.simulate.tracker_points(truth, 200, seed=5, margin_deg=20.0, noise_free=True)
    assert len(pts) == 200
    lim = np.array([j["limits_deg"] for j in load_toml(thesis_path)["joints"]], dtype=float)
    assert np.all(pts.q_deg >= lim[:, 0] + 20.0) and np.all(pts.q_deg <= lim[:, 1] - 20.0)
    # Uniform inside the limits: the spread is most of each joint's range.
    span = pts.q_deg.max(axis=0) - pts.q_deg.min(axis=0)
    assert np.all(span > 0.8 * (lim[:, 1] - lim[:, 0] - 40.0))
    err = np.linalg.norm(truth.fk_many(pts.q_deg)[:, :3, 3] - pts.xyz_mm, axis=1)
    assert err.max() < 1e-9
    noisy = trical.simulate.tracker_points(
        truth, 2000, seed=6, noise={"joint_deg": 0.0, "tracker_mm": 0.5}
    )
    d = noisy.xyz_mm - truth.fk_many(noisy.q_deg)[:, :3, 3]
    assert d.std() == pytest.approx(0.5, rel=0.05)
    # Defaults: encoder and tracker noise both present.
    default = trical.simulate.tracker_points(truth, 50, seed=6)
    d = np.linalg.norm(default.xyz_mm - truth.fk_many(default.q_deg)[:, :3, 3], axis=1)
    assert 1e-3 < d.mean() < 0.2
    with pytest.raises(ValueError, match="margin_deg"):
        trical.simulate.tracker_points(truth, 5, margin_deg=150.0)
    with pytest.raises(ValueError, match="margin_deg"):
        trical.simulate.tracker_points(truth, 5, margin_deg=-1.0)
    with pytest.raises(TypeError, match="contradict"):
        trical.simulate.tracker_points(truth, 5, noise={}, noise_free=True)


def test_counts_beyond_the_maximum_are_value_errors(truth: trical.Robot, artifact: trical.Artifact) -> None:
    # 10**12 fits the integer type but cannot be allocated; 10**30 does not fit it. Both
    # are the caller's ValueError, and neither aborts the process.
    for n in (10**12, 10**30):
        with pytest.raises(ValueError, match="per_ball"if n == 10**12 else "whole number"):
            trical.simulate.ball_measurements(truth, artifact, per_ball=n)
        with pytest.raises(ValueError):
            trical.simulate.tracker_points(truth, n)
    with pytest.raises(ValueError, match="at most 1000000"):
        trical.simulate.tracker_points(truth, 1_000_001)
