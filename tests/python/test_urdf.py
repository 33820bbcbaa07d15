"""URDF import and export against pinocchio's own URDF parser.

Every description in ../shared/reference/urdf (ROS-Industrial, see its README; skipped
where that folder is absent, as in a user's clone) is imported with
``trical.Robot.from_urdf`` and its FK compared with pinocchio's FK of the same file at
random joint values, the tip frame ``tool0``: position to 1e-9 mm, rotation to 1e-12.
Exported URDFs (``Robot.to_urdf``) are loaded by pinocchio and compared with trical's
rigid FK of the model, frame ``tcp``. pinocchio's q of a continuous joint is (cos, sin);
the passive levers of the IRB 2400/12 are set as their mimic says (they carry nothing of
the chain).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import trical

URDF_DIR = Path(__file__).resolve().parents[3] / "shared" / "reference" / "urdf"
N = 200
TOL_MM = 1e-9
TOL_ROT = 1e-12

if URDF_DIR.is_dir():
    FILES = sorted(URDF_DIR.glob("*.urdf"))
else:  # a user's clone: no shared/
    FILES = []

SIX = [p for p in FILES if p.stem != "lrmate200ic5h"]
requires_shared = pytest.mark.skipif(not FILES, reason=f"{URDF_DIR} is absent (no shared/ in this clone)")


def pin_fk(model: pin.Model, frame: str, names: list[str], q_rad: np.ndarray) -> np.ndarray:
    """The 4x4 pose (mm) of `frame` by pinocchio, the six joints `names` at `q_rad`."""
    data = model.createData()
    q = pin.neutral(model)
    values = dict(zip(names, q_rad))
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        name = model.names[jid]
        v = values.get(name, 0.0)
        if j.nq == 2:  # continuous: (cos, sin)
            q[j.idx_q], q[j.idx_q + 1] = np.cos(v), np.sin(v)
        else:
            q[j.idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    m = data.oMf[model.getFrameId(frame)].homogeneous.copy()
    m[:3, 3] *= 1000.0
    return m


def joint_names(path: Path) -> list[str]:
    """The six actuated joints, base first, as trical's import reports them."""
    out = []
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    parent = {j.find("child").get("link"): j for j in root.iter("joint")}
    link = "tool0"
    while link in parent:
        j = parent[link]
        if j.get("type") in ("revolute", "continuous") and j.find("mimic") is None:
            out.append(j.get("name"))
        link = j.find("parent").get("link")
    return out[::-1]


def random_q_deg(robot: trical.Robot, rng: np.random.Generator, n: int) -> np.ndarray:
    lim = robot.joint_limits_deg()
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, 6))


@requires_shared
@pytest.mark.parametrize("path", SIX, ids=[p.stem for p in SIX])
def test_import_matches_pinocchio(path: Path, rng: np.random.Generator) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = trical.Robot.from_urdf(path)
    model = pin.buildModelFromUrdf(str(path))
    names = joint_names(path)
    assert len(names) == 6
    q = random_q_deg(robot, rng, N)
    ours = robot.fk_many(q)
    dp = dr = 0.0
    for qi, t in zip(q, ours):
        ref = pin_fk(model, "tool0", names, np.radians(qi))
        dp = max(dp, np.abs(t[:3, 3] - ref[:3, 3]).max())
        dr = max(dr, np.abs(t[:3, :3] - ref[:3, :3]).max())
    # The test means something: the poses span the robot's reach (hundreds of mm).
    assert np.ptp(ours[:, :3, 3], axis=0).max() > 300.0
    assert dp < TOL_MM, f"{path.stem}: position differs from pinocchio by {dp:.3e} mm"
    assert dr < TOL_ROT, f"{path.stem}: rotation differs from pinocchio by {dr:.3e}"


@requires_shared
def test_five_axis_is_refused_naming_what_it_found() -> None:
    with pytest.raises(trical.ModelError, match=r"5 actuated joint.*joint_5"):
        trical.Robot.from_urdf(URDF_DIR / "lrmate200ic5h.urdf")


def export_gap(robot: trical.Robot, tmp: Path, rng: np.random.Generator) -> tuple[float, float]:
    """pinocchio's FK of `robot.to_urdf()` (frame tcp) against trical's rigid FK."""
    rigid = robot.with_parameters({f"c{i}": 0.0 for i in range(1, 7)})
    f = tmp / "exported.urdf"
    f.write_text(robot.to_urdf())
    model = pin.buildModelFromUrdf(str(f))
    names = [f"joint_{i}" for i in range(1, 7)]
    q = random_q_deg(robot, rng, N)
    dp = dr = 0.0
    for qi, t in zip(q, rigid.fk_many(q)):
        ref = pin_fk(model, "tcp", names, np.radians(qi))
        dp = max(dp, np.abs(t[:3, 3] - ref[:3, 3]).max())
        dr = max(dr, np.abs(t[:3, :3] - ref[:3, :3]).max())
    return dp, dr


def test_export_of_the_calibrated_kr6_matches_pinocchio(thesis_path: Path, tmp_path: Path, rng) -> None:
    # The thesis' identified model: β2, perturbed α and a, a base frame, compliance.
    robot = trical.Robot.from_toml(thesis_path)
    dp, dr = export_gap(robot, tmp_path, rng)
    assert dp < TOL_MM and dr < TOL_ROT, (dp, dr)
    text = robot.to_urdf()
    assert "compliances c1..c6" in text and "NOT IN THIS FILE" in text


@requires_shared
@pytest.mark.parametrize("stem", ["ur5e", "irb2400_12_155", "kr16_2"])
def test_export_round_trip(stem: str, tmp_path: Path, rng: np.random.Generator) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = trical.Robot.from_urdf(URDF_DIR / f"{stem}.urdf")
        dp, dr = export_gap(robot, tmp_path, rng)
        assert dp < TOL_MM and dr < TOL_ROT, (dp, dr)
        back = trical.Robot.from_urdf(tmp_path / "exported.urdf")
    a, b = robot.parameters(), back.parameters()
    assert max(abs(a[k] - b[k]) for k in a) < 1e-9


@requires_shared
def test_missing_inertials_are_a_warning(tmp_path: Path) -> None:
    with pytest.warns(UserWarning) as record:
        trical.Robot.from_urdf(URDF_DIR / "kr6r700sixx.urdf")
    assert any("no <inertial>" in str(w.message) for w in record), [str(w.message) for w in record]


def test_a_malformed_urdf_names_the_file_and_line(tmp_path: Path) -> None:
    f = tmp_path / "bad.urdf"
    f.write_text('<robot name="x">\n<link name="a"/>\n<joint name="j" type="fixed">\n'
                 '<parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(trical.ModelError, match=r"bad.urdf: line 3: joint `j` names link `b`"):
        trical.Robot.from_urdf(f)
    with pytest.raises(trical.TricalIOError, match="missing.urdf"):
        trical.Robot.from_urdf(tmp_path / "missing.urdf")
