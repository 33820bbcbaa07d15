"""trical.SimCell: the simulated cell for a script, in process and on the real protocols.

Every recorded measurement is checked against the measurement equation with the true
robot's FK on the numpy side: FK_truth(q) · r lands on the CMM centre of its ball (to
the noise of the encoders and indicators). Resume after a pulled cable is checked on the
file itself: every planned pose ends up in it exactly once.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import trical


@pytest.fixture(scope="module")
def small_plan(nominal: trical.Robot, artifact: trical.Artifact, cell_path: Path) -> trical.Plan:
    return trical.plan(nominal, artifact, cell_path, per_ball=3, pool=800, seed=1)


def ball_misses(truth: trical.Robot, art: trical.Artifact, m: trical.Measurements) -> np.ndarray:
    """|FK_truth(q) · r − centre of the ball| per measurement, mm."""
    t = truth.fk_many(m.q_deg)
    world = np.einsum("nij,nj->ni", t[:, :3, :3], m.r_mm) + t[:, :3, 3]
    centres = np.array([art.centre(int(b)) for b in m.ball])
    return np.linalg.norm(world - centres, axis=1)


def pose_column(csv: Path) -> list[int]:
    lines = [l for l in csv.read_text().splitlines() if l and not l.startswith("#")]
    assert lines[0].split(",")[0] == "pose"
    return [int(l.split(",")[0]) for l in lines[1:]]


def test_measure_in_process_records_the_plan(
    truth: trical.Robot,
    artifact: trical.Artifact,
    small_plan: trical.Plan,
    tmp_path: Path,
) -> None:
    calls: list[tuple[int, int, int, float]] = []
    # Exact encoders: the recorded rows then satisfy the equation to the indicators' noise.
    with trical.SimCell(truth, artifact, seed=3, encoder_noise_deg=0.0) as cell:
        assert cell.is_open and not cell.served
        assert cell.address is None and cell.indicator_ports == []
        run = cell.measure(small_plan, tmp_path, progress=lambda *a: calls.append(a))
        tcp = cell.actual_tcp()
    assert not cell.is_open
    m = run.measurements
    assert run.measured == len(small_plan) == len(m) and run.skipped == 0
    assert run.csv == tmp_path / "measurements.csv" and run.mcap.is_file()
    assert run.motion_s is not None and run.motion_s > 0
    np.testing.assert_array_equal(m.ball, small_plan.ball)
    # Centred to 3 µm: r is the ball centre in the TCP frame within the tolerance.
    assert np.abs(m.r_mm).max() < 0.0031
    assert ball_misses(truth, artifact, m).max() < 0.02
    # Progress: every pose reported, the last one as done.
    assert calls and calls[-1][1] == len(small_plan)
    assert max(c[0] for c in calls) >= len(small_plan) - 1
    # The arm ended retracted from the last ball, somewhere reachable.
    assert np.isfinite(tcp).all()
    with pytest.raises(trical.TricalError, match="closed"):
        cell.measure(small_plan, tmp_path / "again")
    cell.close()  # twice is fine


def test_accept_residual_mode_and_centring_options(
    truth: trical.Robot, artifact: trical.Artifact, small_plan: trical.Plan, tmp_path: Path
) -> None:
    with trical.SimCell(truth, artifact, seed=4, encoder_noise_deg=0.0) as cell:
        full = cell.measure(small_plan, tmp_path / "full")
        loose = cell.measure(small_plan, tmp_path / "loose", accept_below_mm=0.2)
        with pytest.raises(ValueError, match="tolerance_um"):
            cell.measure(small_plan, tmp_path / "x", tolerance_um=-1.0)
        with pytest.raises(ValueError, match="max_iterations"):
            cell.measure(small_plan, tmp_path / "x", max_iterations=0)
        with pytest.raises(TypeError, match="progress"):
            cell.measure(small_plan, tmp_path / "x", progress=3)  # type: ignore[arg-type]
    assert loose.centering_moves < full.centering_moves
    assert np.abs(loose.measurements.r_mm).max() < 0.2
    # The residual is part of the measurement: the equation holds either way.
    assert ball_misses(truth, artifact, loose.measurements).max() < 0.02


def test_a_pulled_cable_keeps_what_was_measured_and_resume_completes(
    truth: trical.Robot, artifact: trical.Artifact, small_plan: trical.Plan, tmp_path: Path
) -> None:
    with trical.SimCell(truth, artifact, seed=5, encoder_noise_deg=0.0) as cell:
        cell.inject_faults(drop_after_calls=40)
        with pytest.raises(trical.DeviceError, match=r"pose \d+ \(ball \d+\).*resume") as e:
            cell.measure(small_plan, tmp_path)
        done = pose_column(tmp_path / "measurements.csv")
        assert 0 < len(done) < len(small_plan)
        assert f"{len(done)} of {len(small_plan)} poses are recorded" in str(e.value)
        cell.inject_faults()  # the cable is back
        run = cell.measure(small_plan, tmp_path, resume=True)
    assert run.skipped == len(done) and run.measured == len(small_plan) - len(done)
    assert sorted(pose_column(tmp_path / "measurements.csv")) == list(
        range(1, len(small_plan) + 1)
    )
    assert len(run.measurements) == len(small_plan)
    assert ball_misses(truth, artifact, run.measurements).max() < 0.02
    # Two sessions, two traces.
    assert (tmp_path / "session.mcap").is_file() and (tmp_path / "session-1.mcap").is_file()


def test_a_raising_progress_callback_stops_cleanly(
    truth: trical.Robot, artifact: trical.Artifact, small_plan: trical.Plan, tmp_path: Path
) -> None:
    class Enough(Exception):
        pass

    def stop_after_three(done: int, total: int, iteration: int, residual: float) -> None:
        if done >= 3:
            raise Enough(f"{done}/{total}")

    with trical.SimCell(truth, artifact, seed=6) as cell:
        with pytest.raises(Enough):
            cell.measure(small_plan, tmp_path, progress=stop_after_three)
        kept = pose_column(tmp_path / "measurements.csv")
        assert len(kept) == 3
        rest = cell.measure(small_plan, tmp_path, resume=True)
    assert rest.skipped == 3 and len(rest.measurements) == len(small_plan)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to oneself is a unix idiom")
def test_ctrl_c_stops_after_the_current_motion_and_keeps_the_file(
    truth: trical.Robot, artifact: trical.Artifact, small_plan: trical.Plan, tmp_path: Path
) -> None:
    import os
    import signal

    sent = []

    def press_ctrl_c(done: int, total: int, iteration: int, residual: float) -> None:
        if done == 2 and not sent:
            sent.append(done)
            os.kill(os.getpid(), signal.SIGINT)

    with trical.SimCell(truth, artifact, seed=7) as cell:
        with pytest.raises(KeyboardInterrupt):
            cell.measure(small_plan, tmp_path, progress=press_ctrl_c)
        kept = pose_column(tmp_path / "measurements.csv")
        assert 2 <= len(kept) < len(small_plan)
        rest = cell.measure(small_plan, tmp_path, resume=True)
    assert sorted(pose_column(rest.csv)) == list(range(1, len(small_plan) + 1))


def test_from_cell_uses_the_cell_file(
    cell_path: Path, nominal: trical.Robot, small_plan: trical.Plan, tmp_path: Path
) -> None:
    cell_file = trical.Cell.from_toml(cell_path)
    assert cell_file.driver == "sim"
    for source in (cell_file, cell_path):
        with trical.SimCell.from_cell(source, seed=2) as cell:
            truth_path = cell_file.truth_model_path or cell_file.robot_model_path
            assert cell.truth.to_toml() == trical.Robot.from_toml(truth_path).to_toml()
            assert cell.seed == 2
    plan_path = tmp_path / "plan.json"
    small_plan.write(plan_path)
    with trical.SimCell.from_cell(cell_path) as cell:
        run = cell.measure(plan_path, tmp_path / "out")
    # from_cell keeps the default encoder noise: still on the balls to a few hundredths.
    assert ball_misses(cell.truth, trical.Artifact.from_toml(cell_file.artifact_path), run.measurements).max() < 0.1
    assert run.measured == len(small_plan)


def test_the_encoders_noise_is_what_the_identification_expects(
    nominal: trical.Robot,
    truth: trical.Robot,
    artifact: trical.Artifact,
    cell_path: Path,
    tmp_path: Path,
) -> None:
    """With the default repeatability (σ 1e-3° per joint) the identification's σ-factor
    matches the one predicted from the joint noise through the arm's Jacobian (finite
    differences of FK here) and the indicators' 1.8 µm."""
    sigma_q = 1e-3
    plan = trical.plan(nominal, artifact, cell_path, per_ball=20, pool=2000, seed=3)
    with trical.SimCell(truth, artifact, seed=8, encoder_noise_deg=sigma_q) as cell:
        meas = cell.measure(plan, tmp_path).measurements
    res = trical.identify(nominal, artifact, meas)
    q = meas.q_deg
    h = 1e-4
    var = 0.0
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        dp = (truth.fk_many(q + dq)[:, :3, 3] - truth.fk_many(q - dq)[:, :3, 3]) / (2 * h)
        var += float((dp**2).sum(axis=1).mean()) * sigma_q**2  # mm² over x, y, z
    # E[SSR] = (n − m)·s² for a per-coordinate noise s, so σ-factor = √(SSR/(n − m))/σ = s/σ.
    per_coord = np.sqrt(var / 3 + 0.0018**2)
    predicted = per_coord / trical.DEFAULT_SIGMA_BALL_MM
    assert 0.7 * predicted < res.sigma_factor < 1.3 * predicted, (res.sigma_factor, predicted)
    exact = trical.SimCell(truth, artifact, seed=8, encoder_noise_deg=0.0)
    with exact:
        m0 = exact.measure(plan, tmp_path / "exact").measurements
    assert trical.identify(nominal, artifact, m0).sigma_factor < 0.5 * res.sigma_factor


def test_bad_arguments_are_refused(
    truth: trical.Robot, artifact: trical.Artifact, cell_path: Path, tmp_path: Path
) -> None:
    with pytest.raises(ValueError, match="unmodelled_deg"):
        trical.SimCell(truth, artifact, unmodelled_deg=-1.0)
    with pytest.raises(ValueError, match="encoder_noise_deg"):
        trical.SimCell(truth, artifact, encoder_noise_deg=float("nan"))
    with pytest.raises(ValueError, match="home_deg"):
        trical.SimCell(truth, artifact, home_deg=[0, 0, 0])
    with pytest.raises(TypeError, match="plan"):
        with trical.SimCell(truth, artifact) as cell:
            cell.measure(42, tmp_path)  # type: ignore[arg-type]
    kvp = tmp_path / "kvp-cell.toml"
    kvp.write_text(cell_path.read_text().replace('driver = "sim"', 'driver = "kukavarproxy"'))
    # The relative paths of the copy point nowhere, but the driver is checked first.
    with pytest.raises(ValueError, match='driver is "kukavarproxy"'):
        trical.SimCell.from_cell(kvp)
    with pytest.raises(trical.TricalIOError, match="missing.json"):
        with trical.SimCell(truth, artifact) as cell:
            cell.measure(tmp_path / "missing.json", tmp_path)


@pytest.mark.skipif(sys.platform == "win32", reason="the served cell needs pseudo-terminals")
def test_served_cell_measures_over_sockets_and_ptys(
    truth: trical.Robot, artifact: trical.Artifact, small_plan: trical.Plan, tmp_path: Path
) -> None:
    with trical.SimCell(truth, artifact, serve=True, time_scale=200.0) as cell:
        assert cell.served and cell.address is not None
        assert cell.address.startswith("127.0.0.1:")
        ports = cell.indicator_ports
        assert len(ports) == 3 and all(Path(p).exists() for p in ports)
        with pytest.raises(trical.TricalError, match="in-process"):
            cell.inject_faults(drop_after_calls=1)
        # The socket cell shows 0.001 mm like a real Sylvac: accept-residual centring.
        run = cell.measure(small_plan, tmp_path, accept_below_mm=0.05)
        assert run.motion_s is None
    assert not cell.is_open
    assert run.measured == len(small_plan)
    assert np.abs(run.measurements.r_mm).max() < 0.05
    # The served controller adds 1e-4° repeatability per move and the display rounds to
    # 1 µm: the equation holds to a few hundredths.
    assert ball_misses(truth, artifact, run.measurements).max() < 0.05


def test_a_cell_without_collision_runs_the_sim_but_cannot_plan(
    cell_path: Path, nominal: trical.Robot, artifact: trical.Artifact, tmp_path: Path
) -> None:
    """`[collision]` is optional (io's one cell setup): the simulated cell runs from such a
    file, and planning says what it lacks, naming the file."""
    text = cell_path.read_text()
    text = text[: text.index("[collision]")]
    for rel in ("../robots/", "../artifacts/"):
        text = text.replace(f'"{rel}', f'"{(cell_path.parent / rel).resolve()}/')
    bare = tmp_path / "bare-cell.toml"
    bare.write_text(text)
    c = trical.Cell.from_toml(bare)
    assert c.boxes == [] and c.table_z_mm is None
    with trical.SimCell.from_cell(bare, seed=2) as cell:
        assert cell.seed == 2
    with pytest.raises(trical.ModelError, match=r"bare-cell.toml has no \[collision\] section"):
        trical.plan(nominal, artifact, bare, per_ball=3, pool=200, seed=0)
