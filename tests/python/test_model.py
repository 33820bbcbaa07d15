"""The model API: files, TOML round trip, the parameter vector, validation and errors."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import load_toml

def expected_names() -> list[str]:
    """The 72 names of docs/formats.md in vector order: joint blocks, base, tool, then
    each joint's transmission-error terms."""
    out = []
    for i in range(6):
        out += [f"alpha{i}", f"a{i}", f"beta{i}", f"theta{i + 1}", f"d{i + 1}", f"c{i + 1}"]
    for frame in ("base", "tool"):
        out += [f"{frame}_{k}" for k in ("x", "y", "z", "alpha", "beta", "gamma")]
    for i in range(1, 7):
        out += [f"theta{i}_{t}" for t in ("sin1", "cos1", "sin2", "cos2")]
    return out


def test_exceptions_hierarchy() -> None:
    assert issubclass(trical.TricalError, Exception)
    for e in (
        trical.ModelError,
        trical.KinematicsError,
        trical.MeasurementError,
        trical.IdentificationError,
        trical.TricalIOError,
    ):
        assert issubclass(e, trical.TricalError)
        assert e.__module__ == "trical"
    assert trical.ModelError is trical._trical.ModelError
    assert isinstance(trical.__version__, str)


def test_from_toml_accepts_str_and_pathlike(nominal_path: Path) -> None:
    a = trical.Robot.from_toml(nominal_path)
    b = trical.Robot.from_toml(str(nominal_path))
    assert a.parameters() == b.parameters()
    assert a.name == "KUKA KR6 R700 sixx"
    assert repr(a) == 'Robot(name="KUKA KR6 R700 sixx")'


def test_toml_round_trip(model_path: Path) -> None:
    robot = trical.Robot.from_toml(model_path)
    text = robot.to_toml()
    again = trical.Robot.from_toml_str(text)
    assert again.parameters() == robot.parameters()
    assert again.to_toml() == text
    assert again.name == robot.name
    np.testing.assert_array_equal(again.joint_limits_deg(), robot.joint_limits_deg())
    q = [10.0, -80.0, 70.0, 20.0, 30.0, 40.0]
    np.testing.assert_array_equal(again.fk(q), robot.fk(q))


def test_pickle_and_copy(model_path: Path) -> None:
    import copy
    import pickle

    robot = trical.Robot.from_toml(model_path)
    for other in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot), copy.copy(robot)):
        assert isinstance(other, trical.Robot)
        assert other.to_toml() == robot.to_toml()
        q = [10.0, -80.0, 70.0, 20.0, 30.0, 40.0]
        np.testing.assert_array_equal(other.fk(q), robot.fk(q))


def test_save_toml(model_path: Path, tmp_path: Path) -> None:
    robot = trical.Robot.from_toml(model_path)
    out = tmp_path / "saved.toml"
    robot.save_toml(out)
    assert trical.Robot.from_toml(out).to_toml() == robot.to_toml()
    assert os.listdir(tmp_path) == ["saved.toml"]
    with pytest.raises(trical.TricalIOError, match="missing-dir"):
        robot.save_toml(tmp_path / "missing-dir" / "m.toml")


def test_parameters_match_the_file(model_path: Path) -> None:
    """parameters() holds the file's numbers under the names of docs/formats.md."""
    robot = trical.Robot.from_toml(model_path)
    params = robot.parameters()
    assert list(params) == expected_names()
    assert len(params) == 72
    assert list(trical.PARAMETER_NAMES) == expected_names()
    f = load_toml(model_path)
    for i, j in enumerate(f["joints"]):
        assert params[f"alpha{i}"] == j["alpha_deg"]
        assert params[f"a{i}"] == j["a_mm"]
        assert params[f"beta{i}"] == j.get("beta_deg", 0.0)
        assert params[f"theta{i + 1}"] == j.get("theta_offset_deg", 0.0)
        assert params[f"d{i + 1}"] == j["d_mm"]
        assert params[f"c{i + 1}"] == j.get("compliance_deg_per_nm", 0.0)
    for frame in ("base", "tool"):
        xyz, zyx = f[frame]["xyz_mm"], f[frame]["zyx_deg"]
        for k, v in zip(("x", "y", "z"), xyz):
            assert params[f"{frame}_{k}"] == v
        for k, v in zip(("alpha", "beta", "gamma"), zyx):
            assert params[f"{frame}_{k}"] == v
    for name, v in params.items():
        assert robot.get(name) == v
    np.testing.assert_array_equal(robot.joint_limits_deg(), [j["limits_deg"] for j in f["joints"]])


def test_parameter_units() -> None:
    units = trical.Robot.parameter_units()
    assert list(units) == expected_names()
    for name, unit in units.items():
        length = name.rstrip("0123456789") in ("a", "d") or name.endswith(("_x", "_y", "_z"))
        if name.rstrip("0123456789") == "c":
            assert unit == "deg/Nm", name
        elif length:
            assert unit == "mm", name
        else:
            assert unit == "deg", name


def test_identified_parameter_names(nominal_path: Path) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    names = robot.identified_parameter_names()
    assert len(names) == 31 and len(set(names)) == 31
    assert set(names) <= set(robot.parameters())
    assert "beta2" in names and "c1" not in names and "d1" not in names
    text = nominal_path.read_text() + '\n[identify]\nparameters = ["a2", "theta3", "c2"]\n'
    assert trical.Robot.from_toml_str(text).identified_parameter_names() == ["a2", "theta3", "c2"]


def test_with_parameters(nominal_path: Path) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    before = robot.parameters()
    changed = robot.with_parameters({"a2": 316.0, "theta3": -89.5, "base_gamma": 0.25, "c2": np.float64(0.003)})
    assert robot.parameters() == before, "the original is unchanged"
    after = changed.parameters()
    assert after["a2"] == 316.0 and after["theta3"] == -89.5 and after["base_gamma"] == 0.25
    assert after["c2"] == 0.003
    assert {k for k in after if after[k] != before[k]} == {"a2", "theta3", "base_gamma", "c2"}
    # a2 moves the elbow along x2: the TCP moves by ~1 mm.
    q = [0.0, -90.0, 90.0, 0.0, 45.0, 0.0]
    assert 0.5 < np.linalg.norm(changed.fk(q)[:3, 3] - robot.fk(q)[:3, 3]) < 10.0
    assert not changed.is_analytic()  # compliance: numerical IK
    assert robot.with_parameters({}).to_toml() == robot.to_toml()
    assert robot.with_parameters({"d1": 7}).get("d1") == 7.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_with_parameters_refuses_non_finite(nominal_path: Path, bad: float) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    with pytest.raises(trical.ModelError, match="a2"):
        robot.with_parameters({"a2": bad})


def test_unknown_parameter_is_named(nominal_path: Path) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    with pytest.raises(trical.ModelError, match="frobnicate"):
        robot.with_parameters({"frobnicate": 1.0})
    with pytest.raises(trical.ModelError, match="beta6"):
        robot.get("beta6")
    with pytest.raises(TypeError):
        robot.with_parameters({"a2": "long"})  # type: ignore[dict-item]
    with pytest.raises(TypeError):
        robot.with_parameters([("a2", 1.0)])  # type: ignore[arg-type]


def drop_last_joint(text: str) -> str:
    head, _, tail = text.rpartition("[[joints]]")
    return head + tail[tail.index("[base]") :]


def test_malformed_models(nominal_path: Path, tmp_path: Path) -> None:
    text = nominal_path.read_text()
    five = drop_last_joint(text)
    assert five.count("[[joints]]") == 5
    with pytest.raises(trical.ModelError, match="exactly 6"):
        trical.Robot.from_toml_str(five)
    path = tmp_path / "five.toml"
    path.write_text(five)
    with pytest.raises(trical.ModelError, match="five.toml"):
        trical.Robot.from_toml(path)
    with pytest.raises(trical.ModelError, match="wheels"):
        trical.Robot.from_toml_str(text + "\nwheels = 4\n")
    with pytest.raises(trical.ModelError, match="limits"):
        trical.Robot.from_toml_str(text.replace("limits_deg = [-170.0, 170.0]", "limits_deg = [170.0, -170.0]"))
    with pytest.raises(trical.ModelError):
        trical.Robot.from_toml_str("this is [not toml")
    with pytest.raises(trical.ModelError, match="nope"):
        trical.Robot.from_toml_str(text + '\n[identify]\nparameters = ["a2", "nope"]\n')


def test_missing_file_names_the_path(tmp_path: Path) -> None:
    path = tmp_path / "no-such-robot.toml"
    with pytest.raises(trical.TricalIOError, match="no-such-robot.toml") as info:
        trical.Robot.from_toml(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("method", ["fk", "link_frames", "holding_torques", "configuration"])
def test_single_joint_vector_input_is_checked(nominal_path: Path, method: str) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    f = getattr(robot, method)
    for bad in ([0.0, 0.0, math.nan, 0.0, 0.0, 0.0], [0.0, math.inf, 0.0, 0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match=r"q_deg\[\d\].*not finite"):
            f(bad)
    for shape in [(5,), (7,), (1, 6), (6, 1), ()]:
        with pytest.raises(ValueError, match="shape"):
            f(np.zeros(shape))
    with pytest.raises((ValueError, TypeError)):
        f("abc")
    with pytest.raises((ValueError, TypeError)):
        f([[1, 2], [3]])


@pytest.mark.parametrize("method", ["fk_many", "holding_torques_many"])
def test_many_joint_vectors_input_is_checked(nominal_path: Path, method: str) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    f = getattr(robot, method)
    q = np.zeros((4, 6))
    q[2, 3] = math.nan
    with pytest.raises(ValueError, match=r"q_deg\[2, 3\].*not finite"):
        f(q)
    for shape in [(6,), (4, 5), (4, 7), (2, 3, 6)]:
        with pytest.raises(ValueError, match="shape"):
            f(np.zeros(shape))


def test_results_are_fresh_float_arrays(nominal_path: Path) -> None:
    robot = trical.Robot.from_toml(nominal_path)
    q = np.array([0.0, -90.0, 90.0, 0.0, 45.0, 0.0])
    t = robot.fk(q)
    assert t.dtype == np.float64 and t.shape == (4, 4) and t.flags.writeable
    t[0, 0] = 99.0
    assert robot.fk(q)[0, 0] != 99.0
    assert robot.holding_torques(q).shape == (6,)
    assert robot.holding_torques_many(np.tile(q, (3, 1))).shape == (3, 6)
    assert robot.joint_limits_deg().shape == (6, 2)


def test_everything_native_is_exported() -> None:
    """Every public name of the native module is in trical.__all__ (the simulation
    functions in trical.simulate), and every name in __all__ exists."""
    for name in trical.__all__:
        assert hasattr(trical, name), name
    for name in trical.simulate.__all__:
        assert hasattr(trical.simulate, name), name
    native = {n for n in dir(trical._trical) if not n.startswith("_")}
    simulated = {n for n in native if n.startswith("simulate_")}
    assert simulated == {f"simulate_{n}" for n in trical.simulate.__all__}
    assert native - simulated <= set(trical.__all__), native - simulated - set(trical.__all__)


def test_model_errors_carry_the_field_and_the_path(nominal_path: Path, tmp_path: Path) -> None:
    good = nominal_path.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(good.replace("world_up = [0.0, 0.0, 1.0]", "world_up = [0.0, 0.0, 1e300]", 1))
    with pytest.raises(trical.ModelError, match=r"robot model: `gravity.world_up`") as e:
        trical.Robot.from_toml(bad)
    assert (e.value.path, e.value.field, e.value.line) == (str(bad), "gravity.world_up", None)
    text = good.replace("limits_deg = [-190.0, 45.0]", "limits_deg = [-190.0, 45.0, 10.0]", 1)
    with pytest.raises(trical.ModelError, match="found 3") as e:
        trical.Robot.from_toml_str(text)
    assert e.value.field == "joints[2].limits_deg" and e.value.path is None


def test_artifact_errors_name_the_artifact(artifact_path: Path) -> None:
    text = artifact_path.read_text().replace("[-79.539, -330.141, 17.531]", "[1e308, -330.141, 17.531]", 1)
    with pytest.raises(trical.ModelError, match=r"^artifact: `artifact.balls\[0\].xyz_mm`") as e:
        trical.Artifact.from_toml_str(text)
    assert e.value.field == "artifact.balls[0].xyz_mm"


@pytest.mark.parametrize("method,row", [("fk_many", (4, 4)), ("holding_torques_many", (6,))])
def test_many_writes_into_a_callers_array(thesis_path: Path, method: str, row: tuple) -> None:
    """`out=`: the caller's array is filled and returned, with the values of a fresh
    call; another shape, a read-only, non-contiguous or float32 array is refused."""
    robot = trical.Robot.from_toml(thesis_path)
    f = getattr(robot, method)
    q = np.random.default_rng(3).uniform(-90.0, 90.0, (7, 6))
    out = np.full((7, *row), np.nan)
    got = f(q, out=out)
    assert got is out
    np.testing.assert_array_equal(out, f(q))
    with pytest.raises(ValueError, match=r"out: expected shape"):
        f(q, out=np.zeros((6, *row)))
    ro = np.zeros((7, *row))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="out"):
        f(q, out=ro)
    strided = np.zeros((14, *row))[::2]
    with pytest.raises(ValueError, match="C-contiguous"):
        f(q, out=strided)
    with pytest.raises(TypeError):
        f(q, out=np.zeros((7, *row), dtype=np.float32))


@pytest.mark.parametrize("method,single", [("fk_many", "fk"), ("holding_torques_many", "holding_torques")])
def test_a_batch_large_enough_to_split_over_the_cores_equals_pose_by_pose(
    thesis_path: Path, method: str, single: str
) -> None:
    """Large batches run on every core (trical-core `batch`) and on SIMD lanes
    (trical.SIMD): each row is still the single-pose call's, the scalar reference, to
    rounding (1e-9 mm, 1e-9 N·m, 1e-12 in rotations), the first and the last pose of
    every part included."""
    robot = trical.Robot.from_toml(thesis_path)
    q = np.random.default_rng(5).uniform(-150.0, 150.0, (3 * 4096 + 11, 6))
    many = getattr(robot, method)(q)
    one = getattr(robot, single)
    rows = sorted({0, 1, len(q) - 1, *range(4095, len(q), 4096), *range(4096, len(q), 4096), *range(0, len(q), 997)})
    for k in rows:
        np.testing.assert_allclose(many[k], one(q[k]), rtol=0, atol=1e-9, err_msg=f"row {k}")
        if method == "fk_many":
            np.testing.assert_allclose(many[k][:3, :3], one(q[k])[:3, :3], rtol=0, atol=1e-12)
