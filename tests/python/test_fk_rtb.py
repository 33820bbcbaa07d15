"""Forward kinematics against roboticstoolbox-python.

The reference robots are built from the model TOML read with tomllib (crosscheck.py),
never through trical: rtb's `DHRobot` of `RevoluteMDH` links (Rx(α) Tx(a) Rz(θ) Tz(d),
ours with β = 0) and an elementary-transform `Robot` that also carries β.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import (
    fkine_many,
    load_toml,
    pin_gravity,
    pin_model,
    random_q_deg,
    rigid,
    rtb_dh_robot,
    rtb_ets_robot,
    zeroing_dict,
)

N = 1000
POS_TOL_MM = 1e-9
ROT_TOL = 1e-12


def assert_poses_close(ours: np.ndarray, ref: np.ndarray) -> None:
    assert ours.shape == ref.shape
    dp = np.abs(ours[:, :3, 3] - ref[:, :3, 3]).max()
    dr = np.abs(ours[:, :3, :3] - ref[:, :3, :3]).max()
    assert dp < POS_TOL_MM, f"position differs by {dp:.3e} mm"
    assert dr < ROT_TOL, f"rotation differs by {dr:.3e}"
    np.testing.assert_array_equal(ours[:, 3, :], np.tile([0.0, 0.0, 0.0, 1.0], (len(ours), 1)))


def test_fk_many_matches_rtb_mdh(model_path: Path, rng: np.random.Generator) -> None:
    """β = 0 and compliance = 0: fk_many equals rtb DHRobot.fkine on 1000 random q."""
    model = rigid(load_toml(model_path))
    robot = trical.Robot.from_toml(model_path).with_parameters(zeroing_dict())
    q = random_q_deg(model, rng, N)
    ref = fkine_many(rtb_dh_robot(model), np.radians(q))
    assert_poses_close(robot.fk_many(q), ref)


def test_fk_single_matches_fk_many(model_path: Path, rng: np.random.Generator) -> None:
    """fk is the scalar reference; fk_many runs on SIMD lanes (trical.SIMD) with its own
    sin/cos: the same poses to 1e-9 mm and 1e-12 in the rotation."""
    robot = trical.Robot.from_toml(model_path)
    q = random_q_deg(load_toml(model_path), rng, 50)
    many = robot.fk_many(q)
    for qi, ti in zip(q, many):
        single = robot.fk(qi)
        np.testing.assert_allclose(single[:3, 3], ti[:3, 3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(single[:3, :3], ti[:3, :3], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(single[3], ti[3])
        frames = robot.link_frames(qi)
        assert frames.shape == (7, 4, 4)


def test_link_frames_match_rtb(model_path: Path, rng: np.random.Generator) -> None:
    """F0..F6 of the rigid, β = 0 chain equal rtb's per-link frames (base included)."""
    model = rigid(load_toml(model_path))
    robot = trical.Robot.from_toml(model_path).with_parameters(zeroing_dict())
    dh = rtb_dh_robot(model)
    for q in random_q_deg(model, rng, 20):
        ours = robot.link_frames(q)
        ref = np.asarray(dh.fkine_all(np.radians(q)).A).reshape(-1, 4, 4)
        assert ref.shape == (7, 4, 4)  # base, then links 1..6 (no tool)
        assert_poses_close(ours, ref)


def test_fk_with_beta_matches_rtb_ets(thesis_path: Path, rng: np.random.Generator) -> None:
    """The thesis model's β2 ≠ 0 (compliance 0) against rtb's elementary transforms with Ry."""
    model = rigid(load_toml(thesis_path), beta=True)
    assert model["joints"][2]["beta_deg"] != 0.0
    robot = trical.Robot.from_toml(thesis_path).with_parameters(zeroing_dict(beta=False))
    q = random_q_deg(model, rng, N)
    ref = fkine_many(rtb_ets_robot(model), np.radians(q))
    assert_poses_close(robot.fk_many(q), ref)
    # β matters: it moves the TCP by far more than the tolerance.
    flat = trical.Robot.from_toml(thesis_path).with_parameters(zeroing_dict())
    assert np.abs(flat.fk_many(q)[:, :3, 3] - ref[:, :3, 3]).max() > 1e-3


def test_compliance_is_fk_of_deflected_joints_dh(thesis_path: Path, rng: np.random.Generator) -> None:
    """FK(q) with compliance = rtb fkine(q + c·τ(q)), τ from pinocchio (β zeroed for rtb's MDH)."""
    model = rigid(load_toml(thesis_path), beta=False, compliance=True)
    robot = trical.Robot.from_toml(thesis_path).with_parameters(zeroing_dict(compliance=False))
    c = np.radians([j["compliance_deg_per_nm"] for j in model["joints"]])
    assert np.count_nonzero(c) >= 5
    q = np.radians(random_q_deg(model, rng, N))
    tau = pin_gravity(pin_model(model), q)
    ref = fkine_many(rtb_dh_robot(model), q + c * tau)
    assert_poses_close(robot.fk_many(np.degrees(q)), ref)


def test_compliance_full_thesis_model_ets(thesis_path: Path, rng: np.random.Generator) -> None:
    """The full thesis model (β2 and compliances) = rtb ETS fkine(q + c·τ_pinocchio(q))."""
    model = load_toml(thesis_path)
    robot = trical.Robot.from_toml(thesis_path)
    c = np.radians([j["compliance_deg_per_nm"] for j in model["joints"]])
    q = np.radians(random_q_deg(model, rng, N))
    tau = pin_gravity(pin_model(model), q)
    ours = robot.fk_many(np.degrees(q))
    assert_poses_close(ours, fkine_many(rtb_ets_robot(model), q + c * tau))
    # The deflection is large enough that this test would see it missing.
    rigid_ref = fkine_many(rtb_ets_robot(model), q)
    assert np.abs(ours[:, :3, 3] - rigid_ref[:, :3, 3]).max() > 0.1


def test_fk_many_empty_and_threads(nominal_path: Path, rng: np.random.Generator) -> None:
    from concurrent.futures import ThreadPoolExecutor

    robot = trical.Robot.from_toml(nominal_path)
    assert robot.fk_many(np.zeros((0, 6))).shape == (0, 4, 4)
    q = random_q_deg(load_toml(nominal_path), rng, 2000)
    expected = robot.fk_many(q)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(robot.fk_many, [q] * 8))
    for r in results:
        np.testing.assert_array_equal(r, expected)


@pytest.mark.parametrize("layout", ["C", "F", "strided", "list", "int"])
def test_fk_many_accepts_any_layout(nominal_path: Path, layout: str) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    q = np.array([[0, -90, 90, 0, 45, 0], [10, -80, 70, 20, 30, 40], [1, 2, 3, 4, 5, 6]], dtype=float)
    # Every layout is converted to the same rows first: the same bits as C order.
    expected = robot.fk_many(np.ascontiguousarray(q))
    np.testing.assert_allclose(expected, np.stack([robot.fk(qi) for qi in q]), rtol=0, atol=1e-9)
    arg: object
    if layout == "C":
        arg = np.ascontiguousarray(q)
    elif layout == "F":
        arg = np.asfortranarray(q)
    elif layout == "strided":
        big = np.zeros((6, 12))
        big[::2, ::2] = q
        arg = big[::2, ::2]
    elif layout == "list":
        arg = q.tolist()
    else:
        arg = q.astype(np.int64)
    np.testing.assert_allclose(robot.fk_many(arg), expected, rtol=0, atol=0)


def test_fk_reads_any_six_vector_and_refuses_non_finite(nominal_path: Path) -> None:
    """fk reads a contiguous float64 (6,) array in place and converts anything else: the
    same pose from a list, ints, float32, a strided view; NaN and a wrong shape refused,
    naming the argument."""
    robot = trical.Robot.from_toml(nominal_path)
    q = np.array([10.0, -80.0, 70.0, 20.0, 30.0, 40.0])
    want = robot.fk(q)
    big = np.zeros(12)
    big[::2] = q
    for arg in (q.tolist(), q.astype(np.int64), q.astype(np.float32), big[::2], tuple(q)):
        np.testing.assert_array_equal(robot.fk(arg), want)
    bad = q.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"q_deg\[3\].*not finite"):
        robot.fk(bad)
    with pytest.raises(ValueError, match=r"q_deg.*\(6,\)"):
        robot.fk(np.zeros(7))
    with pytest.raises(TypeError, match="q_deg"):
        robot.fk("not joints")
