"""trical.compensate, compensate_joints, compensate_krl: fake targets.

What is checked is the closed-form property of a fake target, with FK computed on the
numpy side: the calibrated robot at the returned joints stands on the desired pose, and
the nominal model (the controller) maps those joints to the fake pose; a fake joint
target puts the calibrated robot where the nominal one would have stood.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import trical


@pytest.fixture(scope="module")
def calibrated(thesis_path: Path) -> trical.Robot:
    return trical.Robot.from_toml(thesis_path)


def working_poses(nominal: trical.Robot) -> np.ndarray:
    """Joint sets well inside the limits and away from the wrist and elbow singularities."""
    return np.array(
        [
            [0, -90, 90, 0, 45, 0],
            [25, -70, 100, 15, 35, -30],
            [-40, -100, 110, -20, 60, 45],
            [60, -60, 80, 30, -50, 90],
            [-15, -110, 120, 0, 30, -10],
        ],
        dtype=float,
    )


def test_fake_targets_land_the_real_robot_on_the_target(
    nominal: trical.Robot, calibrated: trical.Robot
) -> None:
    desired = nominal.fk_many(working_poses(nominal))
    fake, q = trical.compensate(nominal, calibrated, desired)
    assert fake.shape == (5, 4, 4) and q.shape == (5, 6)
    # The real robot at q is on the desired pose ...
    np.testing.assert_allclose(calibrated.fk_many(q), desired, atol=1e-6)
    # ... and q is what the controller's nominal model reaches for the fake pose.
    np.testing.assert_allclose(nominal.fk_many(q), fake, atol=1e-9)
    # The thesis' calibrated model differs from the nominal one by millimetres.
    shift = np.linalg.norm(fake[:, :3, 3] - desired[:, :3, 3], axis=1)
    assert shift.min() > 0.1
    # The six-number form and a single pose give the same result.
    xyzabc = np.array(
        [[*d[:3, 3], *np.degrees(_zyx(d[:3, :3]))] for d in desired]
    )
    fake2, q2 = trical.compensate(nominal, calibrated, xyzabc)
    np.testing.assert_allclose(fake2, fake, atol=1e-9)
    one, q_one = trical.compensate(nominal, calibrated, desired[1])
    np.testing.assert_allclose(one[0], fake[1], atol=1e-9)
    np.testing.assert_allclose(q_one[0], q[1], atol=1e-9)


def _zyx(r: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (alpha about z, beta about y, gamma about x) of a rotation, rad."""
    return np.array(
        [np.arctan2(r[1, 0], r[0, 0]), -np.arcsin(r[2, 0]), np.arctan2(r[2, 1], r[2, 2])]
    )


def test_the_configuration_follows_the_reference(
    nominal: trical.Robot, calibrated: trical.Robot
) -> None:
    q0 = working_poses(nominal)[1]
    desired = nominal.fk(q0)
    sols = nominal.ik_solutions(desired)
    flipped = next(s for s in sols if s["wrist"] != nominal.configuration(q0)["wrist"])
    _, q = trical.compensate(
        nominal, calibrated, desired[None], reference_deg=np.array([flipped["q_deg"]])
    )
    assert calibrated.configuration(q[0])["wrist"] == flipped["wrist"]
    np.testing.assert_allclose(calibrated.fk(q[0]), desired, atol=1e-6)


def test_unreachable_targets_raise_or_give_nan(
    nominal: trical.Robot, calibrated: trical.Robot
) -> None:
    desired = nominal.fk_many(working_poses(nominal))
    far = np.eye(4)
    far[:3, 3] = [5000.0, 0, 0]
    targets = np.concatenate([desired[:2], far[None], desired[2:]])
    with pytest.raises(trical.KinematicsError, match=r"target 2 \(of 1"):
        trical.compensate(nominal, calibrated, targets)
    fake, q = trical.compensate(nominal, calibrated, targets, on_unreachable="nan")
    assert np.isnan(fake[2]).all() and np.isnan(q[2]).all()
    assert np.isfinite(np.delete(q, 2, axis=0)).all()
    with pytest.raises(ValueError, match="on_unreachable"):
        trical.compensate(nominal, calibrated, targets, on_unreachable="skip")
    with pytest.raises(ValueError, match="reference_deg: 1 rows, but there are 6 targets"):
        trical.compensate(nominal, calibrated, targets, reference_deg=np.zeros((1, 6)))
    with pytest.raises(ValueError, match="targets"):
        trical.compensate(nominal, calibrated, np.zeros((3, 5)))
    bad = desired.copy()
    bad[0, 0, 0] = 2.0
    with pytest.raises(ValueError, match=r"targets\[0\].*rotation"):
        trical.compensate(nominal, calibrated, bad)


def test_fake_joints_put_the_real_robot_where_the_nominal_one_would_stand(
    nominal: trical.Robot, calibrated: trical.Robot
) -> None:
    q = working_poses(nominal)
    fake = trical.compensate_joints(nominal, calibrated, q)
    np.testing.assert_allclose(calibrated.fk_many(fake), nominal.fk_many(q), atol=1e-6)
    # The same branch: the configuration is kept and the corrections are small (the
    # thesis' base frame is turned by a few tenths of a degree; the wrist takes up to
    # ~1.5° of it).
    for a, b in zip(fake, q):
        assert calibrated.configuration(a) == nominal.configuration(b)
    assert np.abs(fake - q).max() < 2.0
    with pytest.raises(ValueError, match=r"q_deg\[0, 2\].*not finite"):
        trical.compensate_joints(nominal, calibrated, [[0, 0, np.nan, 0, 0, 0]])


KRL = (
    "&ACCESS RVP\r\n"
    "DEF probe_path( )\r\n"
    "; taught on the nominal controller\r\n"
    "DECL E6POS XP1={X 500.0,Y 0.0,Z 430.0,A 0.0,B -10.0,C 0.0,S 2,T 10,E1 0.0}\r\n"
    "DECL E6AXIS XH={A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 30.0,A6 0.0}\r\n"
    "DECL E6POS XFAR={X 5000.0,Y 0.0,Z 430.0,A 0.0,B 0.0,C 0.0,S 2,T 10}\r\n"
    "PTP XH\r\n"
    "LIN XP1\r\n"
    "END\r\n"
)


def _values(text: str, name: str) -> list[float]:
    line = next(line for line in text.splitlines() if f" {name}=" in line)
    inner = line[line.index("{") + 1 : line.index("}")]
    return [float(m) for m in re.findall(r"[XYZABC]\d? (-?[0-9.]+)", inner)][:6]


def test_compensate_krl_rewrites_the_literals_only(
    nominal: trical.Robot, calibrated: trical.Robot
) -> None:
    text, report = trical.compensate_krl(nominal, calibrated, KRL)
    by_name = {r["name"]: r for r in report}
    assert set(by_name) == {"XP1", "XH", "XFAR"}
    assert by_name["XFAR"]["error"] and by_name["XFAR"]["new"] is None
    assert by_name["XP1"]["kind"] == "pose" and by_name["XH"]["kind"] == "axis"
    assert by_name["XP1"]["line"] == 4 and by_name["XH"]["line"] == 5
    # Every line but the two compensated literals is byte-identical, CRLF included.
    old_lines, new_lines = KRL.split("\r\n"), text.split("\r\n")
    assert len(old_lines) == len(new_lines)
    changed = [k for k, (a, b) in enumerate(zip(old_lines, new_lines)) if a != b]
    assert changed == [3, 4]
    assert ",S 2,T 10,E1 0.0}" in new_lines[3]
    # The pose literal (relative to F0 = the nominal base) now holds the fake target of
    # the desired pose: check it against the array API and FK.
    p = _values(text, "XP1")
    assert p == pytest.approx(by_name["XP1"]["new"], abs=1e-6)
    base = nominal.link_frames([0, 0, 0, 0, 0, 0])[0]
    desired = base @ _pose([500.0, 0.0, 430.0, 0.0, -10.0, 0.0])
    fake, q = trical.compensate(nominal, calibrated, desired)
    np.testing.assert_allclose(base @ _pose(p), fake[0], atol=1e-5)
    np.testing.assert_allclose(calibrated.fk(q[0]), desired, atol=1e-5)
    # The joint literal is the fake joint target.
    qh = _values(text, "XH")
    expected = trical.compensate_joints(nominal, calibrated, [[0.0, -90.0, 90.0, 0.0, 30.0, 0.0]])
    assert qh == pytest.approx(list(expected[0]), abs=1e-5)


def _pose(v: list[float]) -> np.ndarray:
    """Tr(x, y, z) Rz(a) Ry(b) Rx(c), mm and degrees."""
    a, b, c = np.radians(v[3:])
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rx
    t[:3, 3] = v[:3]
    return t


def test_joint_targets_outside_the_limits_are_never_wrapped_into_them(
    nominal: trical.Robot, calibrated: trical.Robot
) -> None:
    # The KR 6 R700 sixx data sheet limits A1 to ±170°: 500° is the turn-equivalent of
    # the legal 140°, and must not come back as 140° (or anything else).
    q = np.array([[0, -90, 90, 0, 45, 0], [500, -90, 90, 0, 45, 0]], dtype=float)
    with pytest.raises(trical.KinematicsError, match=r"target 1 .*A1 = 500"):
        trical.compensate_joints(nominal, calibrated, q)
    fake = trical.compensate_joints(nominal, calibrated, q, on_unreachable="nan")
    assert np.isnan(fake[1]).all()
    assert np.isfinite(fake[0]).all()
    # Reference joints outside the limits: the same rule for pose targets.
    desired = nominal.fk_many(q[:1])
    with pytest.raises(trical.KinematicsError, match=r"A1 = 380"):
        trical.compensate(
            nominal, calibrated, desired, reference_deg=np.array([[380, -90, 90, 0, 45, 0]])
        )
    fake, qc = trical.compensate(
        nominal,
        calibrated,
        desired,
        reference_deg=np.array([[380, -90, 90, 0, 45, 0]]),
        on_unreachable="nan",
    )
    assert np.isnan(fake[0]).all() and np.isnan(qc[0]).all()
    # In a KRL program: reported, the literal kept as it was.
    program = "DECL E6AXIS XBAD={A1 500,A2 -90,A3 90,A4 0,A5 45,A6 0}\r\n"
    text, report = trical.compensate_krl(nominal, calibrated, program)
    assert text == program
    assert report[0]["new"] is None and "A1 = 500" in report[0]["error"]
