#!/usr/bin/env python3
"""Benchmark forward kinematics from Python: `trical.Robot.fk_many` against
roboticstoolbox-python on the same random joint sets of the nominal KR6 R700 sixx.

rtb is timed on three paths, fastest first:

* `ETS.eval(q)`: rtb's C extension (fknm) over the elementary transform sequence, an
  (N, 4, 4) ndarray out: the fastest rtb has;
* `ERobot.fkine(q)`: the same C kernel, each pose then wrapped in an `SE3` object;
* `DHRobot.fkine(q)`: the MDH robot of `RevoluteMDH` links, pure Python per pose.

Every result is checked against trical's (the model has no compliance, so both compute
the same rigid chain): positions to 1e-9 mm, rotations to 1e-12. The calls run one
after the other in --repeat rounds (scripts/bench_timing.py), so that all of them see
the same machine; best and median of the rounds. Prints a Markdown table.

Usage (in the venv of tests/python/requirements.txt with trical installed):

    python scripts/bench_fk_python.py [--n 100000] [--seed 1] [--repeat 10] [--skip-dh]
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

import roboticstoolbox as rtb
from spatialmath import SE3

import trical
from bench_timing import interleaved

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "data" / "robots" / "kr6-r700-sixx.toml"
THESIS = MODEL.parent / "kr6-r700-sixx-thesis.toml"


def frame(spec: dict[str, Any]) -> np.ndarray:
    """Tr(x, y, z) Rz(alpha) Ry(beta) Rx(gamma), mm and degrees."""
    a, b, g = (math.radians(v) for v in spec["zyx_deg"])
    t = SE3.Trans(*spec["xyz_mm"]) * SE3.Rz(a) * SE3.Ry(b) * SE3.Rx(g)
    return t.A


def rtb_dh(model: dict[str, Any]) -> Any:
    links = []
    for j in model["joints"]:
        assert j.get("beta_deg", 0.0) == 0.0 and j.get("compliance_deg_per_nm", 0.0) == 0.0
        links.append(
            rtb.RevoluteMDH(
                a=j["a_mm"],
                alpha=math.radians(j["alpha_deg"]),
                d=j["d_mm"],
                offset=math.radians(j.get("theta_offset_deg", 0.0)),
            )
        )
    return rtb.DHRobot(
        links,
        name=model["name"],
        base=SE3(frame(model["base"]), check=False),
        tool=SE3(frame(model["tool"]), check=False),
    )


def check(name: str, ours: np.ndarray, ref: np.ndarray) -> None:
    dp = np.abs(ours[:, :3, 3] - ref[:, :3, 3]).max()
    dr = np.abs(ours[:, :3, :3] - ref[:, :3, :3]).max()
    if not (dp < 1e-9 and dr < 1e-12):
        sys.exit(f"{name} disagrees with trical: {dp:.3e} mm, {dr:.3e} in rotation")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=100_000, help="joint sets (default 100000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--repeat", type=int, default=10, help="runs of each, one a round (not for DHRobot)"
    )
    ap.add_argument("--skip-dh", action="store_true", help="skip the slow pure-Python DHRobot")
    args = ap.parse_args()

    with open(MODEL, "rb") as f:
        model = tomllib.load(f)
    robot = trical.Robot.from_toml(MODEL)
    lim = robot.joint_limits_deg()
    rng = np.random.default_rng(args.seed)
    q_deg = rng.uniform(lim[:, 0], lim[:, 1], size=(args.n, 6))
    q_rad = np.radians(q_deg)

    dh = rtb_dh(model)
    er = rtb.ERobot(dh)  # the DH robot as an elementary transform sequence (C kernel)
    ets = er.ets()  # the links only: base and tool are given to eval
    base_a, tool_a = er.base.A, er.tool.A

    # Warm up (first-call costs: imports, caches of the C kernel).
    robot.fk_many(q_deg[:100])
    ets.eval(q_rad[:100], base_a, tool_a)
    er.fkine(q_rad[:100])

    # The thesis model with joint compliance (rtb has none to compare with): each pose
    # then needs the holding torques and a second chain pass. Checked against the scalar
    # single-pose `Robot.fk` on a sample.
    stiff = trical.Robot.from_toml(THESIS)
    stiff.fk_many(q_deg[:100])
    # One run of each a round, the rounds interleaved: the VM's speed drifts, and a
    # call's first runs pay for page faults on its 12.8 MB result and the threads' start.
    timed = interleaved(
        [
            lambda: robot.fk_many(q_deg),
            lambda: stiff.fk_many(q_deg),
            lambda: ets.eval(q_rad, base_a, tool_a),
            lambda: er.fkine(q_rad),
        ],
        args.repeat,
        rounds=args.repeat,
    )
    (t, med, ours), (t_c, med_c, comp), (t_e, med_e, ets_ref), (t_f, med_f, fk_ref) = timed
    sample = range(0, args.n, max(1, args.n // 500))
    check("Robot.fk (thesis model)", comp[list(sample)], np.stack([stiff.fk(q_deg[k]) for k in sample]))
    check("rtb ETS.eval", ours, np.asarray(ets_ref).reshape(-1, 4, 4))
    check("rtb ERobot.fkine", ours, np.asarray(fk_ref.A).reshape(-1, 4, 4))
    rows: list[tuple[str, float, float]] = [
        ("trical `Robot.fk_many` (Rust, GIL released)", t, med),
        ("trical `Robot.fk_many`, thesis model **with compliance**", t_c, med_c),
        ("rtb 1.5.0 `ETS.eval` (C fknm, ndarray out)", t_e, med_e),
        ("rtb 1.5.0 `ERobot.fkine` (C fknm, SE3 out)", t_f, med_f),
    ]

    if not args.skip_dh:
        t0 = time.perf_counter()
        ref = dh.fkine(q_rad)
        t_dh = time.perf_counter() - t0
        check("rtb DHRobot.fkine", ours, np.asarray(ref.A).reshape(-1, 4, 4))
        rows.append(("rtb 1.5.0 `DHRobot.fkine` (Python, SE3 out; one run)", t_dh, t_dh))

    base = rows[0][1]
    print(
        f"FK of {args.n} random joint sets, {model['name']}, all results agree to 1e-9 mm / 1e-12; "
        f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
        f"trical kernels on {trical.SIMD}"
    )
    print()
    print(f"Best (median) of {args.repeat} interleaved runs each.")
    print()
    print("| implementation | total s | ns per pose | median ns per pose | ratio to trical |")
    print("|---|---:|---:|---:|---:|")
    for name, t, med in rows:
        ns, med_ns = t / args.n * 1e9, med / args.n * 1e9
        print(f"| {name} | {t:.4f} | {ns:.0f} | {med_ns:.0f} | {t / base:.1f}× |")
    ets_t = rows[2][1]
    print()
    print(f"rtb `ETS.eval` (rigid) per pose / trical `fk_many` with compliance per pose: {ets_t / t_c:.1f}×")


if __name__ == "__main__":
    main()
