"""Campaign data safety from Python: one campaign per folder, and resuming checks what
it resumes (issue 12, items 1 and 2). The folder's lock is taken by the campaign runner
itself, so `SimCell.measure` gets the same protection as `trical measure`.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

import trical


@pytest.fixture(scope="module")
def small_plan(nominal: trical.Robot, artifact: trical.Artifact, cell_path: Path) -> trical.Plan:
    return trical.plan(nominal, artifact, cell_path, per_ball=3, pool=800, seed=1)


def pose_column(csv: Path) -> list[int]:
    lines = [l for l in csv.read_text().splitlines() if l and not l.startswith("#")]
    assert lines[0].split(",")[0] == "pose"
    return [int(l.split(",")[0]) for l in lines[1:]]


def test_two_measures_on_one_folder_do_not_interleave(
    truth: trical.Robot, artifact: trical.Artifact, small_plan: trical.Plan, tmp_path: Path
) -> None:
    started, answered = threading.Event(), threading.Event()
    result: dict[str, object] = {}

    def hold(done: int, total: int, iteration: int, residual: float) -> None:
        # Keep the first campaign running until the second one has been answered.
        if not started.is_set():
            started.set()
            assert answered.wait(60)

    def first() -> None:
        with trical.SimCell(truth, artifact, seed=1) as cell:
            result["first"] = cell.measure(small_plan, tmp_path, progress=hold)

    t = threading.Thread(target=first)
    t.start()
    try:
        assert started.wait(60)
        with trical.SimCell(truth, artifact, seed=2) as other:
            with pytest.raises(trical.TricalIOError, match=f"pid {os.getpid()}") as e:
                other.measure(small_plan, tmp_path, resume=True)
        assert "--" not in str(e.value), "a library message names no CLI flag"
    finally:
        answered.set()
        t.join(120)
    run = result["first"]
    assert run.measured == len(small_plan)  # type: ignore[attr-defined]
    assert sorted(pose_column(tmp_path / "measurements.csv")) == list(
        range(1, len(small_plan) + 1)
    )
    assert not (tmp_path / "campaign.lock").exists()


def test_resume_refuses_a_file_that_is_not_a_campaign_and_another_plan(
    truth: trical.Robot,
    artifact: trical.Artifact,
    nominal: trical.Robot,
    cell_path: Path,
    small_plan: trical.Plan,
    tmp_path: Path,
) -> None:
    # A ball-measurement file (ball ids first, no `pose` column) is not resumed.
    csv = tmp_path / "balls" / "measurements.csv"
    csv.parent.mkdir()
    csv.write_text("ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg\n1,0,-90,90,0,30,0,0,0,0,\n")
    before = csv.read_bytes()
    with trical.SimCell(truth, artifact, seed=3) as cell:
        with pytest.raises(trical.TricalIOError, match="pose"):
            cell.measure(small_plan, csv.parent, resume=True)
        assert csv.read_bytes() == before
        # A campaign of one plan (stopped at its first pose) is not resumed with another.
        with pytest.raises(trical.DeviceError):
            cell.measure(small_plan, tmp_path / "run", max_iterations=1)
        other = trical.plan(nominal, artifact, cell_path, per_ball=3, pool=800, seed=2)
        kept = (tmp_path / "run" / "measurements.csv").read_bytes()
        with pytest.raises(trical.TricalIOError, match="another plan"):
            cell.measure(other, tmp_path / "run", resume=True)
        assert (tmp_path / "run" / "measurements.csv").read_bytes() == kept
