"""`trical.identify` on simulated data.

The numbers the results are checked against come from elsewhere: the thesis' Table 5.1
read with tomllib from data/reference/thesis-tables.toml, the artifact file, this
suite's own numpy MDH+β chain (crosscheck.mdh_points) with pinocchio's gravity torques,
and scipy's least_squares solving the same problem with that chain.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import load_toml, mdh_points, model_parameters, pin_gravity, pin_model, table_5_1

SEED_80 = 1  # the 80 centred noise-free poses of the recovery tests
COMPLIANCES = [f"c{i}" for i in range(1, 7)]


@pytest.fixture(scope="module")
def meas80(truth: trical.Robot, artifact: trical.Artifact) -> trical.Measurements:
    return trical.simulate.ball_measurements(truth, artifact, 20, seed=SEED_80, noise_free=True)


def centres_of(artifact_path: Path, balls: np.ndarray) -> np.ndarray:
    """The artifact centres of each measurement's ball, read from the file with tomllib."""
    by_id = {b["id"]: b["xyz_mm"] for b in load_toml(artifact_path)["balls"]}
    return np.array([by_id[int(b)] for b in balls], dtype=float)


def world_points(robot: trical.Robot, q_deg: np.ndarray, r_mm: np.ndarray) -> np.ndarray:
    """robot.fk(q) @ [r, 1] of each row, mm."""
    t = robot.fk_many(q_deg)
    return np.einsum("nij,nj->ni", t[:, :3, :3], r_mm) + t[:, :3, 3]


# --- 1. noise-free recovery of Table 5.1 ------------------------------------------------


def test_eighty_noise_free_poses_recover_table_5_1(
    nominal: trical.Robot,
    artifact: trical.Artifact,
    meas80: trical.Measurements,
    tables_path: Path,
) -> None:
    assert len(meas80) == 80
    res = trical.identify(nominal, artifact, meas80)
    table = table_5_1(tables_path)
    assert len(res.names) == 31
    assert res.converged
    assert res.rms_mm < 1e-9 and res.max_mm < 1e-9
    for name, got in zip(res.names, res.identified):
        assert got == pytest.approx(table[name], abs=1e-6), name
    # Every parameter not identified keeps its nominal value exactly.
    calibrated = res.robot.parameters()
    start = nominal.parameters()
    untouched = [n for n in trical.PARAMETER_NAMES if n not in res.names]
    assert len(trical.PARAMETER_NAMES) == 48 + 24  # MDH, base, tool; the transmission terms
    assert len(untouched) == len(trical.PARAMETER_NAMES) - 31
    for n in untouched:
        assert calibrated[n] == start[n], n
    for n in res.names:
        assert calibrated[n] == res.identified[res.names.index(n)]
    np.testing.assert_array_equal(res.nominal, [start[n] for n in res.names])


def test_result_arrays_units_and_report(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements
) -> None:
    res = trical.identify(nominal, artifact, meas80)
    m = len(res.names)
    units = trical.Robot.parameter_units()
    assert res.units == [units[n] for n in res.names]
    assert res.names == nominal.identified_parameter_names()
    for a in (res.nominal, res.identified, res.std):
        assert a.shape == (m,) and a.dtype == np.float64
    assert res.residuals_mm.shape == (80, 3)
    assert np.all(res.std >= 0)
    assert res.truncated == []
    assert 1 <= res.iterations <= 50
    assert set(res.observability) == {"O1", "O2", "O3", "O4", "O5"}
    assert res.singular_values.shape == (m,)
    assert np.all(np.diff(res.singular_values) <= 0)

    report = res.report
    assert report == json.loads(res.report_json())
    assert report is not res.report  # a fresh dict each time
    assert report["iterations"] == res.iterations
    assert report["converged"] is res.converged
    assert report["residual_mm"] == {"rms": res.rms_mm, "max": res.max_mm}
    assert report["n_ball"] == 80 and report["n_point"] == 0
    assert [p["name"] for p in report["parameters"]] == res.names
    np.testing.assert_array_equal([p["identified"] for p in report["parameters"]], res.identified)
    np.testing.assert_array_equal([p["std"] for p in report["parameters"]], res.std)
    assert report["observability"] == res.observability
    groups = report["residuals_per_group"]
    assert [(g["ball"], g["n"]) for g in groups] == [(1, 20), (2, 20), (3, 20), (4, 20)]

    table = res.parameter_table()
    assert [row["name"] for row in table] == res.names
    for row, p in zip(table, report["parameters"]):
        assert set(row) == {"name", "unit", "nominal", "identified", "change", "std"}
        for k in ("unit", "nominal", "identified", "std"):
            assert row[k] == p[k]
        assert row["change"] == row["identified"] - row["nominal"]
    assert "IdentifyResult(parameters=31, measurements=80" in repr(res)


def test_residuals_are_target_minus_prediction_balls_then_points(
    nominal: trical.Robot,
    truth: trical.Robot,
    artifact: trical.Artifact,
    artifact_path: Path,
) -> None:
    """With noisy balls and points together the residuals are non-zero: each must be
    target − calibrated.fk(q)·[r, 1], ball measurements first, then points."""
    meas = trical.simulate.ball_measurements(truth, artifact, 12, seed=11)
    pts = trical.simulate.tracker_points(truth, 30, seed=12)
    res = trical.identify(nominal, artifact, meas, pts)
    assert res.residuals_mm.shape == (48 + 30, 3)
    assert res.report["n_ball"] == 48 and res.report["n_point"] == 30
    want_ball = centres_of(artifact_path, meas.ball) - world_points(res.robot, meas.q_deg, meas.r_mm)
    want_pts = pts.xyz_mm - res.robot.fk_many(pts.q_deg)[:, :3, 3]
    assert np.abs(want_ball).max() > 1e-4  # noise: the check means something
    np.testing.assert_allclose(res.residuals_mm[:48], want_ball, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.residuals_mm[48:], want_pts, rtol=0, atol=1e-9)
    norms = np.linalg.norm(res.residuals_mm, axis=1)
    assert res.rms_mm == pytest.approx(math.sqrt(np.mean(norms**2)), rel=1e-12)
    assert res.max_mm == pytest.approx(norms.max(), rel=1e-12)
    assert res.report["residuals_per_group"][-1]["ball"] is None


# --- 2. independent checks: the measurement equation and the solution ------------------


@pytest.mark.parametrize("max_offset_mm", [0.0, 2.0])
def test_simulated_measurements_satisfy_the_measurement_equation(
    truth: trical.Robot,
    artifact: trical.Artifact,
    artifact_path: Path,
    thesis_path: Path,
    max_offset_mm: float,
) -> None:
    """ball_centre = T_world_tcp(q) · [r, 1] on the true robot, noise-free: with trical's
    FK, and with this suite's numpy chain deflected by pinocchio's gravity torques."""
    meas = trical.simulate.ball_measurements(
        truth, artifact, 10, seed=21, max_offset_mm=max_offset_mm, noise_free=True
    )
    centres = centres_of(artifact_path, meas.ball)
    if max_offset_mm > 0:
        r = np.linalg.norm(meas.r_mm, axis=1)
        assert r.max() > 1.0 and r.max() <= max_offset_mm + 1e-9
    else:
        assert np.abs(meas.r_mm).max() < 1e-9
    err = np.linalg.norm(world_points(truth, meas.q_deg, meas.r_mm) - centres, axis=1)
    assert err.max() < 1e-9, err.max()

    model = load_toml(thesis_path)
    tau = pin_gravity(pin_model(model), np.radians(meas.q_deg))
    ours = mdh_points(model_parameters(model), meas.q_deg, meas.r_mm, tau)
    err = np.linalg.norm(ours - centres, axis=1)
    assert err.max() < 1e-9, err.max()
    # The compliance matters here: without it the chain misses the balls by far more.
    rigid = mdh_points(model_parameters(model), meas.q_deg, meas.r_mm)
    assert np.linalg.norm(rigid - centres, axis=1).max() > 0.05


def test_tracker_identification_agrees_with_scipy_least_squares(
    nominal: trical.Robot, truth: trical.Robot, nominal_path: Path
) -> None:
    """Geometric parameters from noisy tracker points (a truth without compliance):
    scipy's least_squares on the numpy chain reaches the same optimum."""
    least_squares = pytest.importorskip("scipy.optimize").least_squares
    stiff = truth.with_parameters({c: 0.0 for c in COMPLIANCES})
    geometric = [n for n in nominal.identified_parameter_names() if n not in COMPLIANCES]
    assert len(geometric) == 26
    pts = trical.simulate.tracker_points(stiff, 80, seed=3)
    res = trical.identify(nominal, points=pts, parameters=geometric)
    assert res.names == geometric and res.converged
    assert res.rms_mm > 0.005  # noisy data: the optimum is not the truth

    start = model_parameters(load_toml(nominal_path))
    q, xyz = pts.q_deg, pts.xyz_mm

    def residual(x: np.ndarray) -> np.ndarray:
        p = dict(start)
        p.update(zip(geometric, x))
        return (mdh_points(p, q) - xyz).ravel()

    def jacobian(x: np.ndarray) -> np.ndarray:  # central differences
        jac = np.empty((3 * len(q), len(x)))
        for k in range(len(x)):
            h = 1e-6 * max(1.0, abs(x[k]))
            hi, lo = x.copy(), x.copy()
            hi[k] += h
            lo[k] -= h
            jac[:, k] = (residual(hi) - residual(lo)) / (2 * h)
        return jac

    x0 = np.array([start[n] for n in geometric])
    ref = least_squares(
        residual, x0, jac=jacobian, method="lm", x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    assert ref.success, ref.message
    np.testing.assert_allclose(res.identified, ref.x, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(res.nominal, x0)
    ref_rms = math.sqrt(np.mean(np.sum(ref.fun.reshape(-1, 3) ** 2, axis=1)))
    assert res.rms_mm == pytest.approx(ref_rms, rel=1e-9)


# --- 4. refusals: rank deficiency, too few poses, bad arguments -------------------------


def tcp_on_axis_6(robot: trical.Robot) -> trical.Robot:
    """The robot with the TCP and the payload's centre of mass on the axis of joint 6."""
    text = robot.with_parameters({"tool_x": 0.0, "tool_y": 0.0}).to_toml()
    old = "[payload]\nmass_kg = 6.0\ncom_mm = [20.0, 0.0, -70.0]\n"
    assert old in text
    return trical.Robot.from_toml_str(text.replace(old, old.replace("20.0", "0.0")))


def test_tcp_on_the_axis_of_joint_6_is_refused_naming_theta6(
    nominal: trical.Robot, truth: trical.Robot, artifact: trical.Artifact
) -> None:
    nominal6, truth6 = tcp_on_axis_6(nominal), tcp_on_axis_6(truth)
    meas = trical.simulate.ball_measurements(truth6, artifact, 20, seed=5, noise_free=True)
    with pytest.raises(trical.IdentificationError, match="theta6") as e:
        trical.identify(nominal6, artifact, meas)
    assert "rank-deficient" in str(e.value)
    assert isinstance(e.value, trical.TricalError)

    res = trical.identify(nominal6, artifact, meas, truncate=True)
    assert res.truncated[0] == ["theta6"]
    assert res.report["truncated"] == res.truncated
    # Left unsolved: the directions determined worse than 1 mm, far below the 0.01 mm σ.
    assert res.rms_mm < 1e-3
    assert res.robot.get("theta6") == nominal6.get("theta6")


def test_too_few_poses(
    nominal: trical.Robot, truth: trical.Robot, artifact: trical.Artifact
) -> None:
    meas = trical.simulate.ball_measurements(truth, artifact, 2, seed=7, noise_free=True)
    assert len(meas) == 8
    with pytest.raises(trical.IdentificationError, match="too few") as e:
        trical.identify(nominal, artifact, meas)
    assert "24 equations for 31 parameters" in str(e.value)


def test_unknown_ball_is_a_measurement_error(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements
) -> None:
    ball = meas80.ball.copy()
    ball[5] = 9
    bad = trical.Measurements.from_arrays(ball, meas80.q_deg, meas80.r_mm)
    with pytest.raises(trical.MeasurementError, match="unknown ball 9"):
        trical.identify(nominal, artifact, bad)


def test_bad_arguments(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements
) -> None:
    with pytest.raises(TypeError, match="no measurements"):
        trical.identify(nominal, artifact)
    with pytest.raises(TypeError, match="artifact"):
        trical.identify(nominal, measurements=meas80)
    # Options are judged by core (IdentifyOptions::validate and the observation
    # builders), with the names core gives them: the same words as `trical identify`.
    for sigma in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(trical.IdentificationError, match="sigma of the ball measurements"):
            trical.identify(nominal, artifact, meas80, sigma_ball_mm=sigma)
    with pytest.raises(trical.IdentificationError, match="rank_tolerance"):
        trical.identify(nominal, artifact, meas80, rank_tolerance=-1.0)
    # Zero iterations would return the nominal model as if calibrated.
    with pytest.raises(trical.IdentificationError, match="max_iterations"):
        trical.identify(nominal, artifact, meas80, max_iterations=0)
    with pytest.raises(trical.IdentificationError, match="max_std_mm"):
        trical.identify(nominal, artifact, meas80, max_std_mm=0.0)
    with pytest.raises(trical.ModelError, match="unknown parameter `a9`"):
        trical.identify(nominal, artifact, meas80, parameters=["a2", "a9"])
    with pytest.raises(ValueError, match="parameter `a2` listed twice"):
        trical.identify(nominal, artifact, meas80, parameters=["a2", "a2"])
    with pytest.raises(TypeError, match="single str"):
        trical.identify(nominal, artifact, meas80, parameters="a2")
    with pytest.raises(trical.IdentificationError, match="no parameter"):
        trical.identify(nominal, artifact, meas80, parameters=[])
    with pytest.raises(TypeError):
        trical.identify(nominal, artifact, meas80, "points")  # type: ignore[arg-type]


def test_parameter_subset_and_the_model_identify_list(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements
) -> None:
    """A subset is identified in the order given; a model's [identify] list is the
    default."""
    subset = ["a2", "base_x", "theta3"]
    res = trical.identify(nominal, artifact, meas80, parameters=iter(subset))
    assert res.names == subset and res.units == ["mm", "mm", "deg"]
    text = nominal.to_toml() + '\n[identify]\nparameters = ["a2", "base_x", "theta3"]\n'
    listed = trical.Robot.from_toml_str(text)
    assert listed.identified_parameter_names() == subset
    again = trical.identify(listed, artifact, meas80)
    assert again.names == subset
    np.testing.assert_array_equal(again.identified, res.identified)


def test_runs_in_threads(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements
) -> None:
    """identify releases the GIL; concurrent calls give the same answer as one alone."""
    one = trical.identify(nominal, artifact, meas80).identified
    with ThreadPoolExecutor(max_workers=4) as pool:
        many = list(pool.map(lambda _: trical.identify(nominal, artifact, meas80), range(8)))
    for r in many:
        np.testing.assert_array_equal(r.identified, one)


# --- 5. Monte Carlo: the reported standard deviations are honest ------------------------


def test_reported_std_matches_the_monte_carlo_spread(
    nominal: trical.Robot,
    truth: trical.Robot,
    artifact: trical.Artifact,
    tables_path: Path,
    rng: np.random.Generator,
) -> None:
    """50 runs with Gaussian noise (σ = 1.8 µm) added with numpy to the readings r of
    the same 80 noise-free poses: for every parameter, the RMS over the runs of
    (identified − true) / std is near 1."""
    sigma, runs = 0.0018, 50
    clean = trical.simulate.ball_measurements(truth, artifact, 20, seed=4, noise_free=True)
    table = table_5_1(tables_path)
    names = nominal.identified_parameter_names()
    true_values = np.array([table[n] for n in names])
    sum_sq = np.zeros(len(names))
    for _ in range(runs):
        noisy = trical.Measurements.from_arrays(
            clean.ball, clean.q_deg, clean.r_mm + rng.normal(0.0, sigma, size=(80, 3))
        )
        res = trical.identify(nominal, artifact, noisy, sigma_ball_mm=sigma)
        assert res.names == names
        sum_sq += ((res.identified - true_values) / res.std) ** 2
    ratio = np.sqrt(sum_sq / runs)
    bad = {n: round(float(v), 3) for n, v in zip(names, ratio) if not 0.7 <= v <= 1.35}
    assert not bad, f"RMS of error/std outside [0.7, 1.35]: {bad}"


def test_one_ball_and_eleven_poses_are_refused_naming_the_base(
    nominal: trical.Robot, truth: trical.Robot, nominal_path: Path, artifact_path: Path
) -> None:
    """One ball cannot tell the base's position from the arm's lengths: the a-priori σ of
    base_y, from a central-difference Jacobian of this suite's own numpy chain
    (crosscheck.mdh_points) over the geometric parameters, is tens of mm — a lower bound
    of its σ among all 31 (more parameters only widen it) — and identify refuses naming
    it."""
    blocks = artifact_path.read_text().split("[[balls]]")
    assert "id = 3" in blocks[3]
    one = trical.Artifact.from_toml_str(blocks[0] + "[[balls]]" + blocks[3])
    meas = trical.simulate.ball_measurements(truth, one, 11, seed=3)
    params = model_parameters(load_toml(nominal_path))
    names = [n for n in nominal.identified_parameter_names() if n not in COMPLIANCES]
    q, r = meas.q_deg, meas.r_mm

    def column(n: str) -> np.ndarray:
        h = 1e-4
        up, down = dict(params), dict(params)
        up[n] += h
        down[n] -= h
        return (mdh_points(up, q, r) - mdh_points(down, q, r)).reshape(-1) / (2 * h) / 0.01

    j = np.column_stack([column(n) for n in names])
    cov = np.linalg.pinv(j.T @ j)
    k = names.index("base_y")
    assert math.sqrt(cov[k, k]) > 10.0, math.sqrt(cov[k, k])
    with pytest.raises(trical.IdentificationError, match="base_y") as e:
        trical.identify(nominal, one, meas)
    assert "rank-deficient" in str(e.value)
    res = trical.identify(nominal, one, meas, truncate=True)
    assert any("base_y" in d for d in res.truncated)


def test_a_robust_loss_gives_a_bad_centring_no_say(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements,
    tables_path: Path,
) -> None:
    # One of the 80 noise-free poses logged 0.5 mm off (a dirty ball, a slipped plunger):
    # least squares spreads it into the parameters; Huber weights (robust=3) all but
    # ignore it, so Table 5.1 comes back far closer.
    r = meas80.r_mm.copy()
    r[17, 0] += 0.5
    bad = trical.Measurements.from_arrays(meas80.ball, meas80.q_deg, r)
    table = table_5_1(tables_path)

    def worst(res: trical.IdentifyResult) -> float:
        return max(abs(got - table[n]) for n, got in zip(res.names, res.identified)
                   if not n.startswith("c"))

    ls = trical.identify(nominal, artifact, bad)
    robust = trical.identify(nominal, artifact, bad, robust=3.0)
    assert worst(robust) < 0.2 * worst(ls), (worst(robust), worst(ls))
    for k in (0.0, -1.0, math.nan):
        with pytest.raises(trical.IdentificationError, match="robust"):
            trical.identify(nominal, artifact, meas80, robust=k)


def with_scatter(m: trical.Measurements, sigma_mm: float, seed: int) -> trical.Measurements:
    """`m` with normal scatter of `sigma_mm` added to every indicator reading."""
    rng = np.random.default_rng(seed)
    r = m.r_mm + rng.normal(0.0, sigma_mm, m.r_mm.shape)
    return trical.Measurements.from_arrays(m.ball, m.q_deg, r)


def test_a_prior_pulls_toward_nominal_and_reports_its_bias(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements,
) -> None:
    # With 20 µm of scatter on the readings, a 0.05 mm prior pulls the weakly determined
    # parameters toward nominal; the report gives each parameter's bias, the
    # regularised value minus the least-squares one (computed here by a second call;
    # the closed form is checked in crates/trical-core/tests/prior.rs).
    noisy = with_scatter(meas80, 0.02, seed=4)
    ls = trical.identify(nominal, artifact, noisy)
    reg = trical.identify(nominal, artifact, noisy, prior_mm=0.05)
    rep = json.loads(reg.report_json())
    assert rep["prior_mm"] == 0.05
    bias = np.array([p["bias"] for p in rep["parameters"]])
    np.testing.assert_allclose(bias, reg.identified - ls.identified, atol=1e-12)
    assert np.abs(bias).max() > 1e-4, bias
    assert "prior_mm" not in json.loads(ls.report_json())
    for p in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(trical.IdentificationError, match="prior_mm"):
            trical.identify(nominal, artifact, meas80, prior_mm=p)


def test_joint_noise_weights_change_the_fit_and_bad_sigmas_are_named(
    nominal: trical.Robot, artifact: trical.Artifact, meas80: trical.Measurements,
) -> None:
    # Weighted least squares (joint_sigma_deg): noisy readings give another solution
    # than equal weights; exact data still give Table 5.1's; a σ that is not a finite
    # angle ≥ 0 is refused naming its joint.
    noisy = with_scatter(meas80, 0.02, seed=5)
    sq = [0.01, 0.01, 0.01, 0.02, 0.02, 0.02]
    ls = trical.identify(nominal, artifact, noisy)
    wls = trical.identify(nominal, artifact, noisy, joint_sigma_deg=sq)
    assert np.abs(wls.identified - ls.identified).max() > 1e-4
    exact = trical.identify(nominal, artifact, meas80, joint_sigma_deg=sq)
    np.testing.assert_allclose(
        exact.identified, trical.identify(nominal, artifact, meas80).identified, atol=1e-6)
    for bad in (math.nan, -0.01, math.inf):
        with pytest.raises(trical.IdentificationError, match=r"joint_sigma_deg\[2\]"):
            trical.identify(nominal, artifact, meas80,
                            joint_sigma_deg=[0.01, 0.01, bad, 0.01, 0.01, 0.01])
