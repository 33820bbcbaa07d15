#!/usr/bin/env python3
"""Benchmark identification (issue 17): `trical.identify` against a plain numpy
Gauss–Newton with an analytic Jacobian, on the same laser-tracker problem; prints a
Markdown table.

The problem is the one of scripts/bench_identify_pybotics.py: the "true" robot is the
thesis' calibrated KR6 R700 sixx (Table 5.1) with every β and compliance set to 0; 80
tracker points (TCP positions, seeded, default encoder and tracker noise) are simulated on
it with `trical.simulate.tracker_points`; both start from the nominal model and identify
the same 25 parameters (the base frame, α1..α5, a1..a5, d3..d6, θ2..θ6).

The baseline is what a careful engineer writes in numpy in an afternoon, and no less:
the chain's frames for all poses at once (batched 4×4 products), the analytic position
Jacobian from those frames (a rotation about a frame's axis moves the TCP by axis ×
lever arm, a translation by the axis), and each step by `numpy.linalg.lstsq` (SVD) of
the 240×25 Jacobian, stopping when no point moves by more than 0.1 µm (trical's
`point_tolerance_mm`). It never calls trical: it reads the nominal model's parameters,
checks its own FK against `Robot.fk` (1e-9 mm) before timing, and checks at the end that
it reached trical's optimum.

trical's time is the whole Python call `trical.identify(...)` (observations,
Gauss–Newton, covariance, observability indices and the report), best of --repeat; the
two sides' runs are interleaved in ten rounds, so that both see the same machine.

Usage (in the venv of tests/python/requirements.txt with trical installed):
    .venv/bin/python scripts/bench_identify_numpy.py [--repeat 200] [--seed 3] [--n 80]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
from pathlib import Path

# One BLAS thread: a 240 × 25 lstsq gains nothing from more, and OpenBLAS's idle threads
# spin after each call, taking the second core from the trical rounds interleaved with
# them (measured on one build: trical's best 0.77 ms with them spinning, 0.71 ms without).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402  (after the thread setting, which numpy reads on import)

import trical
from bench_timing import interleaved

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "data" / "robots" / "kr6-r700-sixx.toml"
THESIS = ROOT / "data" / "robots" / "kr6-r700-sixx-thesis.toml"

BASE = ["base_x", "base_y", "base_z", "base_alpha", "base_beta", "base_gamma"]
PARAMS = BASE + [
    *(f"alpha{i}" for i in range(1, 6)),
    *(f"a{i}" for i in range(1, 6)),
    *(f"d{i}" for i in range(3, 7)),
    *(f"theta{i}" for i in range(2, 7)),
]
NO_BETA_NO_COMPLIANCE = {f"beta{i}": 0.0 for i in range(6)} | {f"c{i}": 0.0 for i in range(1, 7)}
DEG = math.pi / 180.0
POINT_TOLERANCE_MM = 1e-4


def rot_x(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    m = np.zeros(t.shape + (4, 4))
    m[..., 0, 0] = 1.0
    m[..., 1, 1], m[..., 1, 2], m[..., 2, 1], m[..., 2, 2] = c, -s, s, c
    m[..., 3, 3] = 1.0
    return m


def rot_y(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    m = np.zeros(t.shape + (4, 4))
    m[..., 1, 1] = 1.0
    m[..., 0, 0], m[..., 0, 2], m[..., 2, 0], m[..., 2, 2] = c, s, -s, c
    m[..., 3, 3] = 1.0
    return m


def rot_z(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    m = np.zeros(t.shape + (4, 4))
    m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1] = c, -s, s, c
    m[..., 2, 2] = 1.0
    m[..., 3, 3] = 1.0
    return m


def trans(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def frame(p: dict[str, float], prefix: str) -> np.ndarray:
    """Tr(x, y, z) Rz(α) Ry(β) Rx(γ) of the base or tool frame, mm and degrees."""
    t = trans(p[f"{prefix}_x"], p[f"{prefix}_y"], p[f"{prefix}_z"])
    angles = [np.array(p[f"{prefix}_{k}"] * DEG) for k in ("alpha", "beta", "gamma")]
    return t @ rot_z(angles[0]) @ rot_y(angles[1]) @ rot_x(angles[2])


def chain(p: dict[str, float], q_rad: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """TCP positions (N, 3) and, per joint i, the world frame before its Rx(α_{i-1})
    (F_{i-1}) and after its Rz(θ_i) (F_i), each (N, 4, 4)."""
    n = q_rad.shape[0]
    f = np.broadcast_to(frame(p, "base"), (n, 4, 4))
    before, after = [], []
    for i in range(6):
        before.append(f)
        link = rot_x(np.array(p[f"alpha{i}"] * DEG)) @ trans(p[f"a{i}"], 0.0, 0.0)
        joint = rot_z(q_rad[:, i] + p[f"theta{i + 1}"] * DEG) @ trans(0.0, 0.0, p[f"d{i + 1}"])
        f = f @ link @ joint
        after.append(f)
    tcp = f @ frame(p, "tool")
    return tcp[:, :3, 3], before, after


def jacobian(p: dict[str, float], q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TCP positions (N, 3) and ∂position/∂parameter (N, 3, 25), per mm and per degree."""
    pos, before, after = chain(p, q_rad)
    b = frame(p, "base")
    cols: dict[str, np.ndarray] = {}
    for k, axis in zip(("x", "y", "z"), np.eye(3)):
        cols[f"base_{k}"] = np.broadcast_to(axis, pos.shape)
    # Rz(α) Ry(β) Rx(γ) about the base origin: the axes z, Rz(α)·y and Rz(α)Ry(β)·x.
    rz = rot_z(np.array(p["base_alpha"] * DEG))[:3, :3]
    ry = rot_y(np.array(p["base_beta"] * DEG))[:3, :3]
    lever = pos - b[:3, 3]
    for k, axis in (("alpha", np.array([0.0, 0.0, 1.0])), ("beta", rz[:, 1]), ("gamma", (rz @ ry)[:, 0])):
        cols[f"base_{k}"] = np.cross(axis, lever) * DEG
    for i in range(6):
        x_axis, origin = before[i][:, :3, 0], before[i][:, :3, 3]
        z_axis, joint_origin = after[i][:, :3, 2], after[i][:, :3, 3]
        cols[f"alpha{i}"] = np.cross(x_axis, pos - origin) * DEG
        # After Rx(α) the x axis is unchanged: a moves along it.
        cols[f"a{i}"] = x_axis
        cols[f"theta{i + 1}"] = np.cross(z_axis, pos - joint_origin) * DEG
        cols[f"d{i + 1}"] = z_axis
    return pos, np.stack([cols[n] for n in PARAMS], axis=2)


def gauss_newton(start: dict[str, float], q_deg: np.ndarray, xyz: np.ndarray) -> tuple[dict[str, float], int]:
    p = dict(start)
    q = q_deg * DEG
    for it in range(1, 51):
        pos, j = jacobian(p, q)
        r = (xyz - pos).reshape(-1)
        step, *_ = np.linalg.lstsq(j.reshape(-1, len(PARAMS)), r, rcond=None)
        for name, d in zip(PARAMS, step):
            p[name] += d
        if np.abs(j @ step).max() <= POINT_TOLERANCE_MM:
            return p, it
    raise RuntimeError("numpy Gauss–Newton did not converge in 50 iterations")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=200, help="runs of each (best of)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--n", type=int, default=80, help="tracker points")
    args = ap.parse_args()

    nominal = trical.Robot.from_toml(NOMINAL)
    truth = trical.Robot.from_toml(THESIS).with_parameters(NO_BETA_NO_COMPLIANCE)
    pts = trical.simulate.tracker_points(truth, args.n, seed=args.seed)
    q_deg, xyz = np.asarray(pts.q_deg), np.asarray(pts.xyz_mm)
    start = nominal.parameters()

    # The baseline's FK is trical's (no β, no compliance in the nominal model).
    mine, _, _ = chain(start, q_deg * DEG)
    theirs = np.array([nominal.fk(q)[:3, 3] for q in q_deg])
    assert np.abs(mine - theirs).max() < 1e-9, np.abs(mine - theirs).max()

    (t_tri, med_tri, res), (t_np, med_np, (got, iterations)) = interleaved(
        [
            lambda: trical.identify(nominal, points=pts, parameters=PARAMS),
            lambda: gauss_newton(start, q_deg, xyz),
        ],
        args.repeat,
    )
    assert res.converged, res

    ours = dict(zip(res.names, res.identified))
    units = trical.Robot.parameter_units()
    diff = {u: max(abs(got[n] - ours[n]) for n in PARAMS if units[n] == u) for u in ("mm", "deg")}
    assert diff["mm"] < 1e-6 and diff["deg"] < 1e-8, diff

    print(
        f"Identification, {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}, numpy {np.__version__}, trical "
        f"{trical.__version__}: {args.n} tracker points × {len(PARAMS)} parameters from the "
        f"nominal model; best (median) of {args.repeat} runs each, in ten interleaved "
        f"rounds.\n"
    )
    print("| implementation | iterations | time (ms) | median (ms) | ratio to trical |")
    print("|---|---:|---:|---:|---:|")
    print(
        f"| trical `identify` (Rust; covariance, O1..O5 and report included) "
        f"| {res.iterations} | {t_tri * 1e3:.3f} | {med_tri * 1e3:.3f} | 1 |"
    )
    print(
        f"| numpy Gauss–Newton, analytic Jacobian, `lstsq` steps (nothing else) "
        f"| {iterations} | {t_np * 1e3:.3f} | {med_np * 1e3:.3f} | {t_np / t_tri:.1f}× |"
    )
    print(
        f"\nBoth reach the same optimum: identified lengths within {diff['mm']:.1e} mm and "
        f"angles within {diff['deg']:.1e}° of each other."
    )


if __name__ == "__main__":
    main()
