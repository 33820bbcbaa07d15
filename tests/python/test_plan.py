"""trical.Cell, trical.plan and trical.Plan: every planned pose checked here with FK and
numpy against the rules of docs/formats.md, the plan.json format, and DETMAX against
random pose sets."""

from __future__ import annotations

import json
import math
import os
import threading
from pathlib import Path

import numpy as np
import pytest

import trical

PER_BALL = 10
POOL = 1500
CLEARANCE_MM = 30.0
# The fixed pose rules of trical-core's PlanOptions::default (docs/formats.md).
LIMIT_MARGIN_DEG = 5.0
CONE_DEG = 40.0
STEM_MARGIN_DEG = 10.0
DIAGONAL = np.ones(3) / math.sqrt(3.0)  # the approach axis in the TCP frame


@pytest.fixture(scope="module")
def cell(cell_path: Path) -> trical.Cell:
    return trical.Cell.from_toml(cell_path)


@pytest.fixture(scope="module")
def plan(nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell) -> trical.Plan:
    return trical.plan(nominal, artifact, cell, per_ball=PER_BALL, pool=POOL, seed=0)


# --- Cell ---------------------------------------------------------------------------------


def test_cell_reads_the_thesis_cell(cell: trical.Cell, cell_path: Path, data_dir: Path) -> None:
    assert cell.path == cell_path
    assert cell.driver == "sim"
    assert cell.address == "127.0.0.1:7000"
    # Paths relative to the cell file's folder.
    assert cell.robot_model_path.resolve() == (data_dir / "robots" / "kr6-r700-sixx.toml")
    assert cell.truth_model_path is not None
    assert cell.truth_model_path.resolve() == (data_dir / "robots" / "kr6-r700-sixx-thesis.toml")
    assert cell.artifact_path.resolve() == (data_dir / "artifacts" / "thesis-4ball.toml")
    assert cell.table_z_mm == -58.349
    assert cell.clearance_mm == 5.0
    assert [b["name"] for b in cell.boxes] == [
        "riser 4x4x12 in (ball 3)",
        "riser 4x4x8 in (ball 4)",
    ]
    assert cell.boxes[0]["min_mm"] == [-130.450, -72.758, -58.349]
    assert len(cell.capsules) == 15
    stem = cell.capsules[0]
    assert stem == {
        "name": "stem of ball 1",
        "frame": -1,
        "from_mm": [-79.539, -330.141, -58.349],
        "to_mm": [-79.539, -330.141, 4.831],
        "radius_mm": 6.0,
    }
    assert {c["frame"] for c in cell.capsules} == set(range(-1, 8))
    assert cell.load_robot().name == "KUKA KR6 R700 sixx"
    assert cell.load_artifact().ids == [1, 2, 3, 4]
    assert "thesis-cell.toml" in repr(cell)


def test_bad_cells_raise_with_the_path(cell_path: Path, tmp_path: Path) -> None:
    with pytest.raises(trical.TricalIOError, match="no-such-cell.toml"):
        trical.Cell.from_toml(tmp_path / "no-such-cell.toml")
    good = cell_path.read_text()
    bad = tmp_path / "bad-cell.toml"
    bad.write_text(good.replace("clearance_mm = 5.0", "clearance_mm = -1.0"))
    with pytest.raises(trical.ModelError, match=r"bad-cell\.toml.*clearance_mm"):
        trical.Cell.from_toml(bad)
    bad.write_text(good + "\n[extra]\nx = 1\n")
    with pytest.raises(trical.ModelError, match=r"bad-cell\.toml"):
        trical.Cell.from_toml(str(bad))
    # The files it names are read only on demand.
    bad.write_text(good.replace("../robots/kr6-r700-sixx.toml", "../robots/missing.toml"))
    c = trical.Cell.from_toml(bad)
    with pytest.raises(trical.TricalIOError, match="missing.toml"):
        c.load_robot()


# --- the planned poses --------------------------------------------------------------------


def test_plan_has_per_ball_poses_at_every_ball(
    plan: trical.Plan, artifact: trical.Artifact
) -> None:
    n = PER_BALL * len(artifact)
    assert len(plan) == n
    assert plan.ball.dtype == np.int64 and plan.ball.shape == (n,)
    assert plan.probe_deg.shape == (n, 6) and plan.approach_deg.shape == (n, 6)
    ids, counts = np.unique(plan.ball, return_counts=True)
    assert ids.tolist() == artifact.ids and counts.tolist() == [PER_BALL] * len(artifact)
    assert plan.robot == "KUKA KR6 R700 sixx"
    assert plan.pool_size >= n
    assert sorted(plan.rejected) == sorted(
        ["joint_limits", "collision", "singular", "contact", "unreachable"]
    )
    assert all(isinstance(v, int) and v >= 0 for v in plan.rejected.values())
    assert plan.rejected["collision"] > 0 and plan.rejected["contact"] > 0
    assert sorted(plan.observability) == ["O1", "O2", "O3", "O4", "O5"]
    assert all(v > 0.0 for v in plan.observability.values())
    assert plan.travel_s > 0.0
    assert "poses=40" in repr(plan)


def test_probe_poses_put_the_tcp_on_the_ball_centre(
    plan: trical.Plan, nominal: trical.Robot, artifact: trical.Artifact
) -> None:
    tcp = nominal.fk_many(plan.probe_deg)
    centres = np.array([artifact.centre(int(b)) for b in plan.ball])
    assert np.abs(tcp[:, :3, 3] - centres).max() < 1e-6


def test_approach_poses_back_off_along_the_diagonal(
    plan: trical.Plan, nominal: trical.Robot, artifact: trical.Artifact
) -> None:
    probe = nominal.fk_many(plan.probe_deg)
    app = nominal.fk_many(plan.approach_deg)
    centres = np.array([artifact.centre(int(b)) for b in plan.ball])
    # Same orientation, the TCP CLEARANCE_MM from the ball along R · (1, 1, 1)/√3.
    assert np.abs(app[:, :3, :3] - probe[:, :3, :3]).max() < 1e-8
    offset = app[:, :3, 3] - centres
    assert np.abs(np.linalg.norm(offset, axis=1) - CLEARANCE_MM).max() < 1e-6
    along = probe[:, :3, :3] @ DIAGONAL * CLEARANCE_MM
    assert np.abs(offset - along).max() < 1e-6


def test_poses_are_inside_the_joint_limits_with_margin(
    plan: trical.Plan, nominal: trical.Robot
) -> None:
    lim = nominal.joint_limits_deg()
    for q in (plan.probe_deg, plan.approach_deg):
        assert (q >= lim[:, 0] + LIMIT_MARGIN_DEG - 1e-9).all()
        assert (q <= lim[:, 1] - LIMIT_MARGIN_DEG + 1e-9).all()


def test_poses_follow_the_orientation_rules(plan: trical.Plan, nominal: trical.Robot) -> None:
    r = nominal.fk_many(plan.probe_deg)[:, :3, :3]
    # The approach axis within the cone around straight up.
    axis = r @ DIAGONAL
    assert (axis[:, 2] >= math.cos(math.radians(CONE_DEG)) - 1e-9).all()
    # The stem (straight down, world) leaves through the open (−, −, −) octant of the TCP
    # frame, STEM_MARGIN_DEG inside it.
    stem_tcp = np.einsum("nji,j->ni", r, [0.0, 0.0, -1.0])
    assert (stem_tcp < -math.sin(math.radians(STEM_MARGIN_DEG))).all()


def test_poses_keep_the_arm_above_the_table(
    plan: trical.Plan, nominal: trical.Robot, cell: trical.Cell
) -> None:
    # Frames 2..6 lie on the link capsules, which the plan keeps above the table.
    for q in np.vstack([plan.probe_deg, plan.approach_deg]):
        z = nominal.link_frames(q)[2:, 2, 3]
        assert (z > cell.table_z_mm + cell.clearance_mm).all()


def test_plans_are_deterministic(
    plan: trical.Plan,
    nominal: trical.Robot,
    artifact: trical.Artifact,
    cell: trical.Cell,
    cell_path: Path,
) -> None:
    again = trical.plan(nominal, artifact, cell, per_ball=PER_BALL, pool=POOL, seed=0)
    assert again == plan and again.to_json() == plan.to_json()
    np.testing.assert_array_equal(again.probe_deg, plan.probe_deg)
    # A path (str or path-like) instead of a Cell: the same collision model, same plan.
    assert trical.plan(nominal, artifact, str(cell_path), per_ball=PER_BALL, pool=POOL) == plan
    assert trical.plan(nominal, artifact, cell_path, per_ball=PER_BALL, pool=POOL) == plan
    other = trical.plan(nominal, artifact, cell, per_ball=PER_BALL, pool=POOL, seed=1)
    assert other != plan
    assert not np.array_equal(other.probe_deg, plan.probe_deg)


def test_plans_run_in_threads(
    plan: trical.Plan, nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell
) -> None:
    results: list[trical.Plan] = []

    def work() -> None:
        results.append(trical.plan(nominal, artifact, cell, per_ball=PER_BALL, pool=POOL))

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [plan] * 3


def test_clearance_and_options(
    nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell
) -> None:
    p = trical.plan(nominal, artifact, cell, per_ball=8, pool=1200, clearance_mm=12.5, starts=1)
    assert len(p) == 32
    off = nominal.fk_many(p.approach_deg)[:, :3, 3] - nominal.fk_many(p.probe_deg)[:, :3, 3]
    assert np.abs(np.linalg.norm(off, axis=1) - 12.5).max() < 1e-6


def test_bad_plan_arguments(
    nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell, tmp_path: Path
) -> None:
    for kw in ({"per_ball": 0}, {"pool": 0}, {"starts": 0}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            trical.plan(nominal, artifact, cell, **kw)  # type: ignore[arg-type]
    for c in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="clearance_mm"):
            trical.plan(nominal, artifact, cell, clearance_mm=c)
    with pytest.raises(TypeError, match="Cell"):
        trical.plan(nominal, artifact, 42)  # type: ignore[arg-type]
    with pytest.raises(trical.TricalIOError, match="nothing.toml"):
        trical.plan(nominal, artifact, tmp_path / "nothing.toml")
    # A pool too small for the quota: a planning error that names the ball.
    with pytest.raises(trical.PlanningError, match="ball #1 has .* candidate poses"):
        trical.plan(nominal, artifact, cell, per_ball=20, pool=8)


# --- plan.json ----------------------------------------------------------------------------


def test_to_json_is_the_plan_file_format(plan: trical.Plan) -> None:
    d = json.loads(plan.to_json())
    assert set(d) == {
        "robot", "pool_size", "rejected", "observability", "travel_s", "cell_time_s", "poses"
    }
    assert d["cell_time_s"] == plan.cell_time_s
    assert d["robot"] == plan.robot and d["pool_size"] == plan.pool_size
    assert set(d["rejected"]) >= {"joint_limits", "collision", "singular", "contact"}
    assert d["rejected"] == plan.rejected
    assert d["observability"] == plan.observability
    assert d["travel_s"] == plan.travel_s
    assert len(d["poses"]) == len(plan)
    for k, pose in enumerate(d["poses"]):
        assert set(pose) == {"ball", "probe_deg", "approach_deg"}
        assert pose["ball"] == plan.ball[k]
        assert pose["probe_deg"] == plan.probe_deg[k].tolist()
        assert pose["approach_deg"] == plan.approach_deg[k].tolist()


def test_write_and_from_json_round_trip(plan: trical.Plan, tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    plan.write(path)
    assert path.read_text() == plan.to_json()
    back = trical.Plan.from_json(path)
    assert back == plan
    assert trical.Plan.from_json(str(path)) == plan
    np.testing.assert_array_equal(back.approach_deg, plan.approach_deg)
    assert back.observability == plan.observability and back.rejected == plan.rejected
    # Written atomically: nothing else is left in the folder.
    assert os.listdir(tmp_path) == ["plan.json"]
    with pytest.raises(trical.TricalIOError, match="no-dir"):
        plan.write(tmp_path / "no-dir" / "plan.json")


def test_malformed_plan_files_are_measurement_errors(plan: trical.Plan, tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    with pytest.raises(trical.TricalIOError, match="bad.json"):
        trical.Plan.from_json(path)
    path.write_text('{"robot": "x", "pool_size": 3}')
    with pytest.raises(trical.MeasurementError, match="bad.json"):
        trical.Plan.from_json(path)
    d = json.loads(plan.to_json())
    d["poses"][0]["probe_deg"] = [0.0] * 5
    path.write_text(json.dumps(d))
    with pytest.raises(trical.MeasurementError, match="bad.json"):
        trical.Plan.from_json(path)
    path.write_text(plan.to_json().replace('"poses": [', '"poses": [1e999, ', 1))
    with pytest.raises(trical.MeasurementError, match="bad.json"):
        trical.Plan.from_json(path)
    # An older file without `unreachable` and `travel_s` still reads.
    d = json.loads(plan.to_json())
    del d["rejected"]["unreachable"], d["travel_s"]
    path.write_text(json.dumps(d))
    old = trical.Plan.from_json(path)
    assert old.rejected["unreachable"] == 0 and old.travel_s == 0.0
    assert len(old) == len(plan)


# --- DETMAX against random pose sets ------------------------------------------------------


def test_planned_poses_are_more_observable_than_random_ones(
    plan: trical.Plan, nominal: trical.Robot, artifact: trical.Artifact
) -> None:
    """The planned probe poses against 20 random sets of the same size (PER_BALL at each
    ball) drawn from random IK poses at the balls, all judged by the same O1 (columns
    scaled over each set's own poses)."""
    planned = trical.observability(nominal, plan.probe_deg)["O1"]
    meas = trical.simulate.ball_measurements(nominal, artifact, 60, seed=5, noise_free=True)
    rng = np.random.default_rng(11)
    by_ball = [np.flatnonzero(meas.ball == b) for b in artifact.ids]
    random_o1 = []
    for _ in range(20):
        pick = np.concatenate([rng.choice(ix, PER_BALL, replace=False) for ix in by_ball])
        random_o1.append(trical.observability(nominal, meas.q_deg[pick])["O1"])
    assert planned > max(random_o1), (planned, sorted(random_o1))
    # The plan's own O1 (scaled over its pool) is close to that of its poses alone.
    assert plan.observability["O1"] == pytest.approx(planned, rel=0.2)


def test_huge_counts_are_value_errors(
    nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell
) -> None:
    # Beyond the integer type (10**30) or beyond what a plan can allocate (10**12): the
    # caller's ValueError naming the argument's bound, not OverflowError or an abort.
    with pytest.raises(ValueError, match="whole number"):
        trical.plan(nominal, artifact, cell, per_ball=10**30)
    with pytest.raises(ValueError, match="whole number"):
        trical.plan(nominal, artifact, cell, seed=10**30)
    with pytest.raises(ValueError, match="pool_orientations.*1000000"):
        trical.plan(nominal, artifact, cell, pool=10**12)
    with pytest.raises(ValueError, match="per_ball.*1000000"):
        trical.plan(nominal, artifact, cell, per_ball=10**12, pool=8)


def test_cell_errors_name_the_cell_or_collision_model(cell_path: Path, tmp_path: Path) -> None:
    good = cell_path.read_text()
    bad = tmp_path / "far-cell.toml"
    bad.write_text(good.replace("clearance_mm = 5.0", "clearance_mm = 1e308"))
    with pytest.raises(trical.ModelError, match=r"collision model: `collision.clearance_mm`") as e:
        trical.Cell.from_toml(bad)
    assert e.value.path == str(bad) and e.value.field == "collision.clearance_mm"


# --- The accuracy objective ---------------------------------------------------------------


def test_plan_for_accuracy_keeps_each_balls_count_and_records_its_objective(
    nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell
) -> None:
    validation = trical.plan_validation(nominal, cell, count=60, seed=3)
    o1 = trical.plan(nominal, artifact, cell, per_ball=8, pool=POOL, seed=0)
    acc = trical.plan(
        nominal, artifact, cell, per_ball=8, pool=POOL, seed=0,
        objective="accuracy", validation_q_deg=validation,
    )
    assert sorted(acc.ball.tolist()) == sorted(o1.ball.tolist())
    assert not np.array_equal(np.sort(acc.probe_deg, axis=0), np.sort(o1.probe_deg, axis=0))
    record = json.loads(acc.to_json())["accuracy"]
    assert record["variance"] < record["o1_variance"] and record["exchanges"] > 0
    assert "accuracy" not in json.loads(o1.to_json())
    # The estimated cell time: at least the 0.3 s settles of three PTPs per pose.
    assert o1.cell_time_s > len(o1) * 3 * 0.3
    assert json.loads(o1.to_json())["cell_time_s"] == o1.cell_time_s
    with pytest.raises(ValueError, match="validation poses"):
        trical.plan(nominal, artifact, cell, per_ball=8, pool=POOL, objective="accuracy")
    with pytest.raises(ValueError, match='"best" is not o1 or accuracy'):
        trical.plan(nominal, artifact, cell, per_ball=8, pool=POOL, objective="best")


def test_a_budget_plans_the_most_poses_per_ball_that_fit(
    nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell
) -> None:
    budget_s = 20 * 60.0

    # docs/formats.md: two σ (0.14 cycles a pose, full centring) of 8 s + 0.3 s cycles.
    def margin(n: int) -> float:
        return 2 * 0.14 * n * (8.0 + 0.3)

    b = trical.plan(nominal, artifact, cell, pool=POOL, seed=0, budget_min=20)
    k = len(b) // len(artifact)
    assert len(b) == k * len(artifact) and 3 <= k < 20
    assert b.cell_time_s + margin(len(b)) <= budget_s
    more = trical.plan(nominal, artifact, cell, per_ball=k + 1, pool=POOL, seed=0)
    assert more.cell_time_s + margin(len(more)) > budget_s
    # The thesis' auto-centring took 30 s a pose on average (§2.5); travel adds a little.
    assert 30.0 < b.cell_time_s / len(b) < 40.0
    for bad in (math.nan, 0.0, -5.0, math.inf):
        with pytest.raises(ValueError, match="budget"):
            trical.plan(nominal, artifact, cell, pool=POOL, budget_min=bad)
    with pytest.raises(ValueError, match="cannot hold the fewest poses"):
        trical.plan(nominal, artifact, cell, pool=POOL, budget_min=0.5)


def test_payloads_give_each_pose_one_in_the_plan_file(
    nominal: trical.Robot, artifact: trical.Artifact, cell: trical.Cell
) -> None:
    p = trical.plan(nominal, artifact, cell, per_ball=6, pool=POOL, payloads_kg=[1.3, 6.0])
    kg = [q["payload_kg"] for q in json.loads(p.to_json())["poses"]]
    assert sorted(set(kg)) == [1.3, 6.0] and len(kg) == 6 * len(artifact)
    # Poses come in one run per payload: the operator changes the disks once.
    assert sum(1 for a, b in zip(kg, kg[1:]) if a != b) == 1
    assert "payload_kg" not in json.loads(trical.plan(nominal, artifact, cell, per_ball=6,
                                                      pool=POOL).to_json())["poses"][0]
    with pytest.raises(ValueError, match="payloads"):
        trical.plan(nominal, artifact, cell, per_ball=6, pool=POOL, payloads_kg=[1.3, 1.3])
