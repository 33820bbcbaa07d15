"""The type stubs: `mypy.stubtest` finds them true to the compiled module, and strict mypy
accepts ordinary use of the API."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("mypy")


def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


def test_stubtest(repo_root: Path) -> None:
    r = run(["mypy.stubtest", "trical._trical"], repo_root)
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_is_typed() -> None:
    import trical

    pkg = Path(trical.__file__).parent
    assert (pkg / "py.typed").is_file()
    assert (pkg / "_trical.pyi").is_file()


def test_mypy_strict_on_example_use(tmp_path: Path) -> None:
    example = tmp_path / "example.py"
    example.write_text(
        textwrap.dedent(
            """
            from pathlib import Path

            import numpy as np
            import numpy.typing as npt
            import trical

            def use(path: str) -> float:
                robot: trical.Robot = trical.Robot.from_toml(path)
                t: npt.NDArray[np.float64] = robot.fk([0, -90, 90, 0, 45, 0])
                many = robot.fk_many(np.zeros((3, 6)), out=np.empty((3, 4, 4)))
                sols: list[npt.NDArray[np.float64]] = robot.ik(t)
                flags: dict[str, str] = robot.configuration(sols[0])
                p: dict[str, float] = robot.parameters()
                r2 = robot.with_parameters({"a2": p["a2"] + 0.1})
                names: list[str] = r2.identified_parameter_names()
                try:
                    robot.ik([5000.0, 0, 0, 0, 0, 0])
                except trical.KinematicsError as e:
                    print(e, flags, names)
                return float(many[0, 0, 3]) + robot.get("d1") + len(robot.name)

            def calibrate(robot: trical.Robot, art_path: str, csv_path: str) -> trical.Robot:
                art: trical.Artifact = trical.Artifact.from_toml(art_path)
                c: npt.NDArray[np.float64] = art.centre(art.ids[0])
                meas = trical.Measurements.from_csv(csv_path)
                ids: npt.NDArray[np.int64] = meas.ball
                more = trical.Measurements.from_arrays(ids, meas.q_deg, meas.r_mm + c[0])
                truth = trical.simulate.true_robot(robot, 1, magnitudes={"length_mm": 0.1})
                pts: trical.Points = trical.simulate.tracker_points(truth, 40, seed=2)
                sim = trical.simulate.ball_measurements(truth, art, 5, noise_free=True)
                try:
                    res = trical.identify(
                        robot, art, more, pts, parameters=["a2", "d4"], truncate=True
                    )
                except trical.IdentificationError as e:
                    raise RuntimeError(str(e)) from e
                rows: list[dict[str, object]] = res.parameter_table()
                dropped: list[list[str]] = res.truncated
                std: npt.NDArray[np.float64] = res.std
                print(rows, dropped, std, res.report["iterations"], len(sim), res.rms_mm)
                return res.robot

            def planning(robot: trical.Robot, art: trical.Artifact, cell_path: str) -> float:
                cell: trical.Cell = trical.Cell.from_toml(cell_path)
                z: float = cell.table_z_mm + cell.clearance_mm
                model: Path = cell.robot_model_path
                p: trical.Plan = trical.plan(robot, art, cell, per_ball=5, pool=800)
                p2 = trical.plan(robot, art, Path(cell_path), seed=1, clearance_mm=20.0)
                balls: npt.NDArray[np.int64] = p.ball
                q: npt.NDArray[np.float64] = p.probe_deg
                rej: dict[str, int] = p.rejected
                p.write("plan.json")
                back = trical.Plan.from_json(Path("plan.json"))
                o: dict[str, float] = trical.observability(robot, q, parameters=["a2", "d4"])
                o2 = trical.observability_indices(np.eye(6), n_poses=2)
                print(model, balls, rej, back == p, len(p2), p.to_json()[:10])
                po = p.observability  # None for a plan file from another tool
                assert po is not None
                return o["O1"] + o2["O5"] + po["O1"] + p.travel_s + z

            def measure_and_check(
                nominal: trical.Robot, truth: trical.Robot, art: trical.Artifact, p: trical.Plan
            ) -> float:
                with trical.SimCell(truth, art, seed=2, home_deg=[0, -90, 90, 0, 45, 0]) as cell:
                    cell.inject_faults(drop_after_calls=None)
                    run: trical.Campaign = cell.measure(
                        p, Path("out"), accept_below_mm=0.2, progress=lambda d, t, i, r: None
                    )
                    tcp: npt.NDArray[np.float64] = cell.actual_tcp()
                    addr: str | None = cell.address
                try:
                    served = trical.SimCell.from_cell("cell.toml", serve=True, port=0)
                    ports: list[str] = served.indicator_ports
                    served.close()
                except trical.DeviceError as e:
                    print(e)
                    ports = []
                res = trical.identify(nominal, art, run.measurements)
                pts = trical.simulate.tracker_points(truth, 50, seed=3)
                v: trical.Validation = trical.validate(res.robot, pts, nominal=nominal)
                s: dict[str, float] = v.stats
                e_nom = v.nominal_errors_mm
                t, resid = trical.register(np.eye(3), np.eye(3))
                moved: trical.Points = trical.transform_points(pts, t)
                iso: list[dict[str, object]] = trical.iso9283(res.robot, moved)
                fake, q = trical.compensate(nominal, res.robot, nominal.fk_many(pts.q_deg))
                qf = trical.compensate_joints(nominal, res.robot, q, on_unreachable="nan")
                text, report = trical.compensate_krl(nominal, res.robot, "DEF x()\\nEND\\n")
                errs: npt.NDArray[np.float64] = trical.position_errors(res.robot, pts)
                print(tcp, addr, ports, e_nom, iso, fake, qf, text, report, run.csv, resid)
                return s["mean"] + trical.error_stats(errs)["max"]

            def wrong(robot: trical.Robot) -> None:
                robot.fk(1, 2)  # E: too many arguments
            """
        )
    )
    r = run(["mypy", "--strict", "--no-incremental", "--show-error-codes", str(example)], tmp_path)
    out = r.stdout + r.stderr
    errors = [line for line in out.splitlines() if ": error:" in line]
    # Exactly the deliberate error in `wrong`.
    assert len(errors) == 1 and "Too many arguments" in errors[0], out
