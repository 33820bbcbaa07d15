"""The joints' transmission-error terms (``harmonics_deg``, ``theta<i>_sin1..cos2``).

FK: a model whose joints carry ``h(q) = s1 sin q + c1 cos q + s2 sin 2q + c2 cos 2q`` is
the same arm read at ``q + h(q)``: pinocchio's FK of the exported rigid URDF (which has
no form for them) at ``q + h(q)``, computed here with numpy, must equal trical's FK of
the model at ``q``. Identification: tracker points of a truth with known harmonics give
them back through ``trical.identify(harmonics=True)``, and the cross-validation accepts
nothing on data of a truth without them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import trical

from test_urdf import pin_fk

H_DEG = {  # [s1, c1, s2, c2] per joint, a reducer's arcminute class
    1: [0.020, -0.012, 0.008, 0.005],
    2: [-0.015, 0.018, -0.006, 0.009],
    3: [0.010, 0.014, 0.007, -0.008],
    4: [0.022, -0.010, 0.009, 0.006],
    5: [-0.018, 0.012, -0.007, 0.010],
    6: [0.016, 0.011, 0.006, -0.009],
}
TERMS = ["sin1", "cos1", "sin2", "cos2"]


def with_harmonics(robot: trical.Robot) -> trical.Robot:
    return robot.with_parameters(
        {f"theta{j}_{t}": v for j, hs in H_DEG.items() for t, v in zip(TERMS, hs)}
    )


def h_rad(q_rad: np.ndarray) -> np.ndarray:
    """h(q) of every joint (closed form), rad."""
    out = np.zeros_like(q_rad)
    for j, (s1, c1, s2, c2) in H_DEG.items():
        q = q_rad[..., j - 1]
        out[..., j - 1] = np.radians(
            s1 * np.sin(q) + c1 * np.cos(q) + s2 * np.sin(2 * q) + c2 * np.cos(2 * q)
        )
    return out


def test_fk_is_the_rigid_arm_read_at_q_plus_h(nominal: trical.Robot, tmp_path: Path, rng) -> None:
    robot = with_harmonics(nominal.with_parameters({f"c{i}": 0.0 for i in range(1, 7)}))
    f = tmp_path / "rigid.urdf"
    f.write_text(robot.to_urdf())
    assert "transmission errors harmonics_deg" in f.read_text()
    model = pin.buildModelFromUrdf(str(f))
    names = [f"joint_{i}" for i in range(1, 7)]
    lim = np.array([[-170, 170], [-190, 45], [-119, 156], [-190, 190], [-120, 120], [-358, 358]], float)
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(100, 6))
    worst = 0.0
    for qi, t in zip(q, robot.fk_many(q)):
        qr = np.radians(qi)
        ref = pin_fk(model, "tcp", names, qr + h_rad(qr))
        worst = max(worst, np.abs(t[:3, 3] - ref[:3, 3]).max())
    assert worst < 1e-9, worst
    # and the harmonics matter: at q itself the URDF is off by tenths of a millimetre
    ref0 = pin_fk(model, "tcp", names, np.radians(q[0]))
    assert np.abs(robot.fk(q[0])[:3, 3] - ref0[:3, 3]).max() > 0.01


def points_of(truth: trical.Robot, q: np.ndarray, rng, sigma: float = 0.005) -> trical.Points:
    xyz = np.array([t[:3, 3] for t in truth.fk_many(q)]) + rng.normal(0.0, sigma, (len(q), 3))
    return trical.Points.from_arrays(q, xyz)


def random_q(rng, n: int) -> np.ndarray:
    lim = np.array([[-160, 160], [-180, 30], [-110, 145], [-180, 180], [-110, 110], [-340, 340]], float)
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, 6))


def test_identify_gives_the_harmonics_back(nominal: trical.Robot, truth: trical.Robot, rng) -> None:
    true = with_harmonics(truth)
    q = random_q(rng, 150)
    res = trical.identify(nominal, points=points_of(true, q, rng), harmonics=True)
    rep = res.report
    accepted = rep["harmonics"]["accepted"]
    assert len(accepted) >= 16, rep["harmonics"]
    got = res.robot.parameters()
    want = true.parameters()
    for name in accepted:
        assert abs(got[name] - want[name]) < 0.004, (name, got[name], want[name])
    # Held out, the harmonics lower the error of the calibrated model on fresh poses.
    qv = random_q(rng, 200)
    ref = np.array([t[:3, 3] for t in true.fk_many(qv)])
    plain = trical.identify(nominal, points=points_of(true, q, np.random.default_rng(7)))
    err = lambda r: np.linalg.norm(np.array([t[:3, 3] for t in r.robot.fk_many(qv)]) - ref, axis=1).mean()
    assert err(res) < 0.5 * err(plain), (err(res), err(plain))


def test_cross_validation_accepts_nothing_without_harmonics(nominal: trical.Robot, truth: trical.Robot, rng) -> None:
    q = random_q(rng, 150)
    res = trical.identify(nominal, points=points_of(truth, q, rng), harmonics=True)
    assert res.report["harmonics"]["accepted"] == [], res.report["harmonics"]


def test_bad_folds_are_refused(nominal: trical.Robot, truth: trical.Robot, rng) -> None:
    pts = points_of(truth, random_q(rng, 60), rng)
    with pytest.raises(trical.IdentificationError, match="folds"):
        trical.identify(nominal, points=pts, harmonics=True, cv_folds=1)


def test_plan_for_harmonics_maximises_o1_over_them(nominal: trical.Robot, data_dir: Path) -> None:
    """DETMAX maximises O1 of the parameters it plans for: the plan made for the
    transmission terms has the higher O1 when both are judged over all 55 (O1 recomputed
    here with numpy from trical's Jacobian, the geometric mean of the singular values
    of the column-scaled stacked Jacobian over √n; the Jacobian by central differences)."""
    art = trical.Artifact.from_toml(data_dir / "artifacts" / "thesis-4ball.toml")
    cell = data_dir / "cells" / "thesis-cell.toml"
    kw = dict(per_ball=20, pool=2000, seed=3)
    plain = trical.plan(nominal, art, cell, **kw)
    harm = trical.plan(nominal, art, cell, harmonics=True, **kw)
    names = list(nominal.identified_parameter_names()) + [
        f"theta{j}_{t}" for j in range(1, 7) for t in TERMS
    ]

    base = nominal.parameters()

    def o1(p) -> float:
        q = p.probe_deg
        cols = []
        for n in names:  # central differences of the TCP position (independent of trical's Jacobian)
            h = 1e-4
            up = nominal.with_parameters({n: base[n] + h}).fk_many(q)[:, :3, 3]
            dn = nominal.with_parameters({n: base[n] - h}).fk_many(q)[:, :3, 3]
            cols.append(((up - dn) / (2 * h)).reshape(-1))
        J = np.array(cols).T
        J = J / np.sqrt((J**2).mean(axis=0))
        s = np.linalg.svd(J, compute_uv=False)
        return float(np.exp(np.log(s).mean()) / np.sqrt(len(q)))

    assert o1(harm) > o1(plain), (o1(harm), o1(plain))
