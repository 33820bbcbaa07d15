"""trical.observability_indices and trical.observability, checked against numpy: the
singular values of numpy.linalg.svd, and an identification Jacobian built here by central
finite differences of Robot.fk."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import trical

KEYS = ["O1", "O2", "O3", "O4", "O5"]


def indices_from_svd(a: np.ndarray, n_poses: int) -> dict[str, float]:
    """The five indices from numpy's singular values (the formulas of the thesis §1)."""
    s = np.linalg.svd(a, compute_uv=False)
    smin, smax = s.min(), s.max()
    return {
        "O1": float(np.exp(np.mean(np.log(s))) / math.sqrt(n_poses)),
        "O2": float(smin / smax),
        "O3": float(smin),
        "O4": float(smin**2 / smax),
        "O5": float(1.0 / np.sum(1.0 / s)),
    }


def assert_indices_close(got: dict[str, float], want: dict[str, float], rtol: float) -> None:
    assert sorted(got) == KEYS
    for k in KEYS:
        assert got[k] == pytest.approx(want[k], rel=rtol, abs=0.0), (k, got, want)


SHAPES = [(240, 31), (60, 12), (120, 31), (90, 30), (3, 3), (6, 1), (31, 31), (144, 48)]


def random_matrices(rng: np.random.Generator) -> list[np.ndarray]:
    """24 matrices: plain Gaussian, columns of very different scales, and ill-conditioned
    ones (a prescribed spectrum over 4 decades)."""
    out = []
    for rows, cols in SHAPES:
        out.append(rng.normal(size=(rows, cols)))
        out.append(rng.normal(size=(rows, cols)) * 10.0 ** rng.uniform(-2, 2, size=cols))
        u, _ = np.linalg.qr(rng.normal(size=(rows, cols)))
        v, _ = np.linalg.qr(rng.normal(size=(cols, cols)))
        s = np.logspace(0, -4, cols) * rng.uniform(0.5, 5.0)
        out.append((u * s) @ v.T)
    return out


def test_indices_equal_the_formulas_on_numpy_singular_values(rng: np.random.Generator) -> None:
    mats = random_matrices(rng)
    assert len(mats) >= 20
    for a in mats:
        n = max(a.shape[0] // 3, 1)
        assert_indices_close(trical.observability_indices(a), indices_from_svd(a, n), 1e-10)


def test_n_poses_only_scales_o1(rng: np.random.Generator) -> None:
    a = rng.normal(size=(240, 31))
    base = trical.observability_indices(a)
    for n in (1, 7, 80, 1000):
        got = trical.observability_indices(a, n)
        assert_indices_close(got, indices_from_svd(a, n), 1e-10)
        assert got["O1"] == pytest.approx(base["O1"] * math.sqrt(80 / n), rel=1e-12)
        for k in KEYS[1:]:
            assert got[k] == base[k]
    # Fewer than three rows: n defaults to 1.
    b = rng.normal(size=(2, 2))
    assert_indices_close(trical.observability_indices(b), indices_from_svd(b, 1), 1e-10)


def test_array_likes_and_layouts_give_the_same_indices(rng: np.random.Generator) -> None:
    a = rng.normal(size=(60, 12))
    want = trical.observability_indices(a)
    assert trical.observability_indices(a.tolist()) == want
    assert trical.observability_indices(np.asfortranarray(a)) == want
    assert trical.observability_indices(a.astype(np.float32).astype(np.float64)) == (
        trical.observability_indices(a.astype(np.float32))
    )
    # A strided view (every other row of a larger array) is read in its logical order.
    big = np.zeros((120, 12))
    big[::2] = a
    assert trical.observability_indices(big[::2]) == want


def test_undetermined_matrices_have_zero_indices(rng: np.random.Generator) -> None:
    # Fewer equations than parameters: a null space, σmin = 0.
    zeros = dict.fromkeys(KEYS, 0.0)
    assert trical.observability_indices(rng.normal(size=(15, 31))) == zeros
    # A parameter without effect (a zero column) or two that move the TCP alike.
    a = rng.normal(size=(60, 12))
    a[:, 4] = 0.0
    got = trical.observability_indices(a)
    assert got["O1"] == 0.0 and got["O3"] < 1e-12 and got["O5"] < 1e-12
    a = rng.normal(size=(60, 12))
    a[:, 3] = 2.0 * a[:, 7]
    assert trical.observability_indices(a)["O2"] < 1e-12


def test_bad_matrices_are_value_errors() -> None:
    with pytest.raises(ValueError, match="2-D"):
        trical.observability_indices(np.ones(6))
    with pytest.raises(ValueError, match="2-D"):
        trical.observability_indices(np.ones((3, 3, 3)))
    with pytest.raises(ValueError, match="at least one row"):
        trical.observability_indices(np.ones((0, 5)))
    bad = np.ones((6, 2))
    bad[4, 1] = np.nan
    with pytest.raises(ValueError, match=r"matrix\[4, 1\].*not finite"):
        trical.observability_indices(bad)
    with pytest.raises(ValueError, match="n_poses"):
        trical.observability_indices(np.eye(3), 0)
    with pytest.raises(ValueError, match="n_poses"):
        trical.observability_indices(np.eye(3), -2)


# --- the identification Jacobian of a robot ---------------------------------------------

# Central-difference steps in each parameter's outside unit.
STEP = {"mm": 1e-3, "deg": 1e-4, "deg/Nm": 1e-5}
# Outside unit → internal unit (mm, rad, rad/N·m): a derivative per degree is divided by this.
TO_INTERNAL = {"mm": 1.0, "deg": math.pi / 180.0, "deg/Nm": math.pi / 180.0}


@pytest.fixture(scope="module")
def thesis(thesis_path: Path) -> trical.Robot:
    return trical.Robot.from_toml(thesis_path)


def random_poses(robot: trical.Robot, rng: np.random.Generator, n: int) -> np.ndarray:
    lim = robot.joint_limits_deg()
    return rng.uniform(lim[:, 0] + 10.0, lim[:, 1] - 10.0, size=(n, 6))


def fd_jacobian(robot: trical.Robot, q: np.ndarray, names: list[str]) -> np.ndarray:
    """(3N, m): ∂TCP/∂parameter by central differences, internal units."""
    p = robot.parameters()
    units = trical.Robot.parameter_units()
    cols = []
    for name in names:
        h = STEP[units[name]]
        plus = robot.with_parameters({name: p[name] + h}).fk_many(q)[:, :3, 3]
        minus = robot.with_parameters({name: p[name] - h}).fk_many(q)[:, :3, 3]
        cols.append(((plus - minus) / (2.0 * h)).reshape(-1) / TO_INTERNAL[units[name]])
    return np.stack(cols, axis=1)


def rms_scaled(j: np.ndarray, n_poses: int) -> np.ndarray:
    return j / (np.linalg.norm(j, axis=0) / math.sqrt(n_poses))


def test_observability_is_that_of_the_rms_scaled_finite_difference_jacobian(
    thesis: trical.Robot, rng: np.random.Generator
) -> None:
    names = thesis.identified_parameter_names()
    assert len(names) == 31
    units = {trical.Robot.parameter_units()[n] for n in names}
    assert units == {"mm", "deg", "deg/Nm"}  # lengths, angles and compliances all tested
    q = random_poses(thesis, rng, 30)
    js = rms_scaled(fd_jacobian(thesis, q, names), 30)
    got = trical.observability(thesis, q)
    assert_indices_close(got, indices_from_svd(js, 30), 1e-6)
    assert_indices_close(got, trical.observability_indices(js), 1e-6)
    # An explicit parameter list, in another order (the indices do not depend on it).
    sub = ["d4", "a2", "theta3", "c2", "tool_x", "base_gamma", "beta2", "alpha4"]
    js = rms_scaled(fd_jacobian(thesis, q[:10], sub), 10)
    assert_indices_close(
        trical.observability(thesis, q[:10], parameters=sub), indices_from_svd(js, 10), 1e-6
    )
    assert_indices_close(
        trical.observability(thesis, q[:10], parameters=sub[::-1]),
        trical.observability(thesis, q[:10], parameters=sub),
        1e-12,
    )


def test_pose_order_does_not_matter_and_repeating_the_set_scales_as_it_should(
    thesis: trical.Robot, rng: np.random.Generator
) -> None:
    q = random_poses(thesis, rng, 20)
    once = trical.observability(thesis, q)
    assert_indices_close(trical.observability(thesis, q[::-1]), once, 1e-10)
    # Every pose twice: the RMS scales are unchanged and every σ grows by √2, so O1 (with
    # its 1/√n) and O2 stay, O3, O4 and O5 grow by √2.
    twice = trical.observability(thesis, np.vstack([q, q]))
    for k, f in zip(KEYS, [1.0, 1.0, math.sqrt(2), math.sqrt(2), math.sqrt(2)]):
        assert twice[k] == pytest.approx(once[k] * f, rel=1e-10), k


def test_observability_arguments(thesis: trical.Robot, rng: np.random.Generator) -> None:
    q = random_poses(thesis, rng, 5)
    zeros = dict.fromkeys(KEYS, 0.0)
    # 15 equations for 31 parameters: undetermined.
    assert trical.observability(thesis, q) == zeros
    assert trical.observability(thesis, q, parameters=["a2", "d4"])["O1"] > 0.0
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        trical.observability(thesis, q[:, :5])
    with pytest.raises(ValueError, match="no poses"):
        trical.observability(thesis, np.zeros((0, 6)))
    with pytest.raises(ValueError, match="no parameters"):
        trical.observability(thesis, q, parameters=[])
    with pytest.raises(ValueError, match="twice"):
        trical.observability(thesis, q, parameters=["a2", "a2"])
    with pytest.raises(trical.ModelError, match="nope"):
        trical.observability(thesis, q, parameters=["nope"])
    with pytest.raises(TypeError):
        trical.observability(thesis, q, parameters="a2")
    bad = q.copy()
    bad[2, 3] = np.inf
    with pytest.raises(ValueError, match="not finite"):
        trical.observability(thesis, bad)
