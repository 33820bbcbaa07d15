#!/usr/bin/env python3
"""Benchmark identification (issue 3): `trical.identify` against pybotics' calibration on
the same problem, side by side; prints a Markdown table.

The problem pybotics can model: a KR6 R700 sixx without β and without compliance. The
"true" robot is the thesis' calibrated model (Table 5.1) with every β and compliance set
to 0; 80 laser-tracker points (TCP positions, seeded, default encoder and tracker noise)
are simulated on it with `trical.simulate.tracker_points`; both libraries start from the
nominal model and identify the same 25 parameters:

    base_x base_y base_z base_alpha base_beta base_gamma      (pybotics: world frame)
    alpha1..alpha5  a1..a5  d3..d6  theta2..theta6            (pybotics: MDH link masks)

that is the thesis' 31 without β2 and the 5 compliances. Both minimise the same sum of
squared position errors (pybotics' residual is the error norm of each pose, trical's the
three components; the sums of squares are equal), so both reach the same optimum: the
script checks that the identified parameters agree.

What differs: pybotics runs scipy's `least_squares` with its defaults (trust-region
reflective, a 2-point finite-difference Jacobian: 25 extra residual evaluations per
Jacobian, tolerances 1e-8) on its pure-Python FK; trical runs Gauss–Newton with an
analytic Jacobian and SVD (Levenberg–Marquardt damping only if a step fails) in Rust,
and also computes the covariance, observability indices and the report. trical's time is
the whole Python call `trical.identify(...)` (observations, identification, report).

For context the table also has trical's TriCal problem of issue 3: 80 ball measurements
on the 4-ball artifact × the 31 parameters (with β2 and the compliances), on the thesis
robot, from nominal to convergence (goal ≤ 2 ms).

pybotics needs numpy < 2, so it runs in its own virtual environment (`.venv-pybotics`,
created on first use: `python -m venv` + `pip install numpy==1.26.4 pybotics==3.1.2
scipy==1.17.1`) as a subprocess (scripts/pybotics_identify.py); this script runs in
trical's environment (tests/python/requirements.txt, trical installed). The test suite does
not need the pybotics environment.

Usage:
    .venv/bin/python scripts/bench_identify_pybotics.py [--repeat 200] [--pybotics-repeat 3]
        [--seed 3] [--venv .venv-pybotics] [--no-install]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import trical

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "data" / "robots" / "kr6-r700-sixx.toml"
THESIS = ROOT / "data" / "robots" / "kr6-r700-sixx-thesis.toml"
ARTIFACT = ROOT / "data" / "artifacts" / "thesis-4ball.toml"
PYBOTICS_SCRIPT = ROOT / "scripts" / "pybotics_identify.py"
PYBOTICS_PACKAGES = ["numpy==1.26.4", "pybotics==3.1.2", "scipy==1.17.1"]

BASE = ["base_x", "base_y", "base_z", "base_alpha", "base_beta", "base_gamma"]
# pybotics' MDH link vector: [alpha_{i-1}, a_{i-1}, theta_i, d_i]; trical's names per link.
LINK_NAMES = [[f"alpha{i}", f"a{i}", f"theta{i + 1}", f"d{i + 1}"] for i in range(6)]
PARAMS = BASE + [
    *(f"alpha{i}" for i in range(1, 6)),
    *(f"a{i}" for i in range(1, 6)),
    *(f"d{i}" for i in range(3, 7)),
    *(f"theta{i}" for i in range(2, 7)),
]
NO_BETA_NO_COMPLIANCE = {f"beta{i}": 0.0 for i in range(6)} | {f"c{i}": 0.0 for i in range(1, 7)}


def best_of(f: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """The best time of `repeat` calls (s) and the last result; the median is kept in
    MEDIANS for the footnote."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    MEDIANS.append(float(np.median(times)))
    return min(times), out


MEDIANS: list[float] = []


def pybotics_python(venv: Path, install: bool) -> Path:
    py = venv / "bin" / "python"
    if py.exists():
        return py
    if not install:
        sys.exit(f"{venv}: no pybotics environment (run without --no-install to create it)")
    print(f"creating {venv} (pybotics needs numpy < 2) ...", file=sys.stderr)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", *PYBOTICS_PACKAGES], check=True
    )
    return py


def run_pybotics(py: Path, problem: dict[str, Any]) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    r = subprocess.run(
        [str(py), str(PYBOTICS_SCRIPT)],
        input=json.dumps(problem),
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if r.returncode != 0:
        sys.exit(f"pybotics run failed:\n{r.stderr}")
    out: dict[str, Any] = json.loads(r.stdout)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=200, help="trical runs (best of)")
    ap.add_argument("--pybotics-repeat", type=int, default=3, help="pybotics runs (best of)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--n", type=int, default=80, help="tracker points")
    ap.add_argument("--venv", type=Path, default=ROOT / ".venv-pybotics")
    ap.add_argument("--no-install", action="store_true")
    ap.add_argument(
        "--skip-scaled", action="store_true", help="skip the (slow) x_scale='jac' pybotics run"
    )
    args = ap.parse_args()

    nominal = trical.Robot.from_toml(NOMINAL)
    thesis = trical.Robot.from_toml(THESIS)
    truth = thesis.with_parameters(NO_BETA_NO_COMPLIANCE)
    pts = trical.simulate.tracker_points(truth, args.n, seed=args.seed)

    # --- trical, tracker points × 25 -------------------------------------------------
    t_pts, res = best_of(
        lambda: trical.identify(nominal, points=pts, parameters=PARAMS), args.repeat
    )
    assert res.converged, res

    # --- trical, the TriCal problem of issue 3: 80 balls × 31 ------------------------
    artifact = trical.Artifact.from_toml(ARTIFACT)
    # The measurements of crates/trical-core/benches/identify.rs (seed 1, default noise).
    balls = trical.simulate.ball_measurements(thesis, artifact, 20, seed=1)
    t_balls, res_balls = best_of(lambda: trical.identify(nominal, artifact, balls), args.repeat)
    assert res_balls.converged and len(res_balls.names) == 31

    # --- pybotics, the same 25 from the same points ------------------------------------
    p = nominal.parameters()
    problem = {
        "links": [[p[n] for n in names] for names in LINK_NAMES],
        "world": [p[n] for n in BASE],
        "tool": [p[f"tool_{k}"] for k in ("x", "y", "z", "alpha", "beta", "gamma")],
        "link_mask": [[n in PARAMS for n in names] for names in LINK_NAMES],
        "world_mask": [True] * 6,
        "q_deg": pts.q_deg.tolist(),
        "xyz_mm": pts.xyz_mm.tolist(),
        "repeat": args.pybotics_repeat,
    }
    assert sum(map(sum, problem["link_mask"])) + 6 == len(PARAMS) == 25
    py = pybotics_python(args.venv, install=not args.no_install)
    ours = dict(zip(res.names, res.identified))
    units = trical.Robot.parameter_units()

    def pybotics_run(options: dict[str, Any], repeat: int) -> dict[str, Any]:
        out = run_pybotics(py, problem | {"least_squares": options, "repeat": repeat})
        got = {n: v for names, row in zip(LINK_NAMES, out["links"]) for n, v in zip(names, row)}
        got |= dict(zip(BASE, out["world"]))
        for unit in ("mm", "deg"):
            out[f"diff_{unit}"] = max(abs(got[n] - ours[n]) for n in PARAMS if units[n] == unit)
        out["best"] = min(out["seconds"])
        return out

    # pybotics' recipe as its example and tests use it: least_squares' defaults.
    pb = pybotics_run({}, args.pybotics_repeat)
    # The same with Jacobian-scaled variables, which it needs to reach the optimum.
    pb_opt = None if args.skip_scaled else pybotics_run({"x_scale": "jac"}, 1)
    true_p = truth.parameters()
    err_mm = max(abs(ours[n] - true_p[n]) for n in PARAMS if units[n] == "mm")

    # --- the table ----------------------------------------------------------------------
    n_par = len(PARAMS)

    def evaluations(out: dict[str, Any]) -> str:
        return (
            f"{out['njev']} Jacobians, {out['nfev'] + out['njev'] * n_par} FK passes "
            f"over the {args.n} poses"
        )

    print(
        f"Identification, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}, trical "
        f"{trical.__version__}; pybotics {pb['versions']['pybotics']} (numpy "
        f"{pb['versions']['numpy']}, scipy {pb['versions']['scipy']}). Best of "
        f"{args.repeat} (trical) / {args.pybotics_repeat} (pybotics defaults)"
        + ("" if pb_opt is None else " / 1 (pybotics scaled)")
        + " runs.\n"
    )
    print(
        "| implementation | problem | parameters | iterations / evaluations | time (ms) "
        "| final RMS (mm) | Δ to trical's optimum | time ratio |"
    )
    print("|---|---|---|---|---:|---:|---|---:|")
    print(
        f"| trical `identify` (Rust GN + SVD, analytic Jacobian) | {args.n} tracker points, "
        f"no β / compliance | {n_par} | {res.iterations} iterations "
        f"| {t_pts * 1e3:.2f} | {res.rms_mm:.6f} | – | 1 |"
    )
    for label, out in (
        ("pybotics `OptimizationHandler` + scipy `least_squares` defaults (its recipe)", pb),
        ("pybotics, the same with `x_scale='jac'`", pb_opt),
    ):
        if out is None:
            continue
        print(
            f"| {label} | same points | {n_par} | {evaluations(out)} "
            f"| {out['best'] * 1e3:.1f} | {out['rms_mm']:.6f} "
            f"| {out['diff_mm']:.1e} mm, {out['diff_deg']:.1e} deg "
            f"| {out['best'] / t_pts:,.0f} |"
        )
    print(
        f"| trical `identify`, TriCal (issue 3 goal ≤ 2 ms) | 80 ball measurements, thesis "
        f"robot | 31 (incl. β2, c2..c6) | {res_balls.iterations} iterations "
        f"| {t_balls * 1e3:.2f} | {res_balls.rms_mm:.6f} | – | – |"
    )
    print(
        f"\nΔ: the largest difference of an identified length / angle from trical's. "
        f"trical's identified lengths are within {err_mm:.3f} mm of the truth (noise: "
        f"encoders 1e-3 deg, tracker 0.01 mm). pybotics stops on: {pb['message']} "
        f"trical medians: {MEDIANS[0] * 1e3:.2f} ms (points), {MEDIANS[1] * 1e3:.2f} ms "
        f"(balls)."
    )


if __name__ == "__main__":
    main()
