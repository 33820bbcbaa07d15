"""Artifact, Measurements and Points: construction from arrays, CSV files both ways
(checked against Python's csv module and hand-written files), errors."""

from __future__ import annotations

import copy
import csv
import io
import math
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import load_toml

HEADER = "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg"


@pytest.fixture
def meas(rng: np.random.Generator) -> trical.Measurements:
    n = 7
    payload = rng.uniform(0.0, 7.0, n)
    payload[[1, 4]] = np.nan
    return trical.Measurements.from_arrays(
        rng.integers(1, 5, n), rng.uniform(-170, 170, (n, 6)), rng.normal(0, 1, (n, 3)), payload
    )


@pytest.fixture
def points(rng: np.random.Generator) -> trical.Points:
    n = 9
    return trical.Points.from_arrays(rng.uniform(-170, 170, (n, 6)), rng.normal(0, 500, (n, 3)))


# --- Artifact ---------------------------------------------------------------------------


def test_artifact_matches_the_file(artifact_path: Path) -> None:
    art = trical.Artifact.from_toml(artifact_path)
    ref = load_toml(artifact_path)
    assert art.name == ref["name"] == "thesis 4-ball artifact"
    assert art.ball_diameter_mm == ref["ball_diameter_mm"] == 25.4
    assert art.ids == [b["id"] for b in ref["balls"]] == [1, 2, 3, 4]
    assert len(art) == 4
    want = np.array([b["xyz_mm"] for b in ref["balls"]])
    np.testing.assert_array_equal(art.centres(), want)
    assert art.centres().shape == (4, 3)
    for k, i in enumerate(art.ids):
        c = art.centre(i)
        assert c.shape == (3,) and c.dtype == np.float64
        np.testing.assert_array_equal(c, want[k])
    assert repr(art) == 'Artifact(name="thesis 4-ball artifact", balls=[1, 2, 3, 4])'


def test_artifact_toml_round_trip_and_pickle(artifact_path: Path) -> None:
    art = trical.Artifact.from_toml(str(artifact_path))
    again = trical.Artifact.from_toml_str(art.to_toml())
    assert again.to_toml() == art.to_toml()
    np.testing.assert_array_equal(again.centres(), art.centres())
    for other in (pickle.loads(pickle.dumps(art)), copy.deepcopy(art)):
        assert other.ids == art.ids
        np.testing.assert_array_equal(other.centres(), art.centres())


def test_artifact_errors(artifact_path: Path, tmp_path: Path) -> None:
    art = trical.Artifact.from_toml(artifact_path)
    for bad in (9, 0, -1, 2**40):
        with pytest.raises(trical.MeasurementError, match=f"unknown ball {bad}"):
            art.centre(bad)
    with pytest.raises(trical.TricalIOError, match="nope.toml"):
        trical.Artifact.from_toml(tmp_path / "nope.toml")
    twice = artifact_path.read_text().replace("id = 2", "id = 1")
    with pytest.raises(trical.ModelError, match="used twice"):
        trical.Artifact.from_toml_str(twice)
    f = tmp_path / "twice.toml"
    f.write_text(twice)
    with pytest.raises(trical.ModelError, match="twice.toml"):
        trical.Artifact.from_toml(f)
    with pytest.raises(trical.ModelError):
        trical.Artifact.from_toml_str("name = 'x'\nball_diameter_mm = 25.4\nballs = []\n")


# --- Measurements -----------------------------------------------------------------------


def test_measurements_from_arrays(rng: np.random.Generator) -> None:
    q = rng.uniform(-170, 170, (5, 6))
    m = trical.Measurements.from_arrays([1, 2, 3, 4, 1], q)
    assert len(m) == 5
    assert m.ball.dtype == np.int64
    np.testing.assert_array_equal(m.ball, [1, 2, 3, 4, 1])
    np.testing.assert_allclose(m.q_deg, q, rtol=1e-15, atol=1e-12)
    np.testing.assert_array_equal(m.r_mm, np.zeros((5, 3)))
    assert m.payload_kg.shape == (5,) and np.isnan(m.payload_kg).all()
    assert repr(m) == "Measurements(n=5, balls=[1, 2, 3, 4])"
    # Float ids that are whole numbers are ids; numpy integer arrays too.
    m2 = trical.Measurements.from_arrays(np.array([1.0, 2, 3, 4, 1]), q, payload_kg=[6, 0, 1, 2, 3])
    np.testing.assert_array_equal(m2.payload_kg, [6, 0, 1, 2, 3])
    m3 = trical.Measurements.from_arrays(np.array([1, 2, 3, 4, 1], dtype=np.uint8), q)
    np.testing.assert_array_equal(m3.ball, m.ball)
    empty = trical.Measurements.from_arrays(np.zeros(0), np.zeros((0, 6)))
    assert len(empty) == 0 and empty.q_deg.shape == (0, 6) and empty.r_mm.shape == (0, 3)


def test_measurements_from_arrays_errors(rng: np.random.Generator) -> None:
    q = rng.uniform(-170, 170, (3, 6))
    ok = [1, 2, 3]
    with pytest.raises(ValueError, match=r"q_deg: expected an \(N, 6\)"):
        trical.Measurements.from_arrays(ok, q[:, :5])
    with pytest.raises(ValueError, match="ball: 2 rows, but q_deg has 3"):
        trical.Measurements.from_arrays([1, 2], q)
    with pytest.raises(ValueError, match="ball: expected a 1-D array"):
        trical.Measurements.from_arrays([[1, 2, 3]], q)
    for bad in (1.5, -1, math.nan, 2.0**33):
        with pytest.raises(ValueError, match=r"ball\[1\]"):
            trical.Measurements.from_arrays([1, bad, 3], q)
    with pytest.raises(ValueError, match=r"r_mm: expected an \(N, 3\)"):
        trical.Measurements.from_arrays(ok, q, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="r_mm: 2 rows"):
        trical.Measurements.from_arrays(ok, q, np.zeros((2, 3)))
    r = np.zeros((3, 3))
    r[2, 1] = np.inf
    with pytest.raises(ValueError, match=r"r_mm\[2, 1\]: value inf is not finite"):
        trical.Measurements.from_arrays(ok, q, r)
    qn = q.copy()
    qn[0, 3] = np.nan
    with pytest.raises(ValueError, match=r"q_deg\[0, 3\]"):
        trical.Measurements.from_arrays(ok, qn)
    for bad_p in (-1.0, math.inf):
        with pytest.raises(ValueError, match=r"payload_kg\[0\]"):
            trical.Measurements.from_arrays(ok, q, payload_kg=[bad_p, 1.0, 1.0])
    with pytest.raises(ValueError, match="payload_kg: 1 rows"):
        trical.Measurements.from_arrays(ok, q, payload_kg=[1.0])


def test_measurements_csv_round_trip(meas: trical.Measurements, tmp_path: Path) -> None:
    path = tmp_path / "measurements.csv"
    meas.to_csv(path)
    assert os.listdir(tmp_path) == ["measurements.csv"]  # no temporary file left
    assert path.read_text() == meas.to_csv_str()
    back = trical.Measurements.from_csv(path)
    assert len(back) == len(meas)
    np.testing.assert_array_equal(back.ball, meas.ball)
    np.testing.assert_allclose(back.q_deg, meas.q_deg, rtol=1e-15, atol=1e-12)
    np.testing.assert_array_equal(back.r_mm, meas.r_mm)
    np.testing.assert_array_equal(back.payload_kg, meas.payload_kg)  # NaN where NaN
    assert back.to_csv_str() == trical.Measurements.from_csv(str(path)).to_csv_str()
    for other in (pickle.loads(pickle.dumps(meas)), copy.deepcopy(meas)):
        np.testing.assert_array_equal(other.ball, meas.ball)
        np.testing.assert_allclose(other.q_deg, meas.q_deg, rtol=1e-15, atol=1e-12)


def test_measurements_csv_is_degrees_and_mm(meas: trical.Measurements) -> None:
    """The text, read with Python's csv module: the header of docs/formats.md, joints in
    degrees, an empty payload cell where the model's payload applies."""
    rows = list(csv.reader(io.StringIO(meas.to_csv_str())))
    assert ",".join(rows[0]) == HEADER
    assert len(rows) == len(meas) + 1
    for k, row in enumerate(rows[1:]):
        assert int(row[0]) == meas.ball[k]
        np.testing.assert_allclose([float(v) for v in row[1:7]], meas.q_deg[k], rtol=1e-15)
        np.testing.assert_array_equal([float(v) for v in row[7:10]], meas.r_mm[k])
        if np.isnan(meas.payload_kg[k]):
            assert row[10] == ""
        else:
            assert float(row[10]) == meas.payload_kg[k]


def test_measurements_read_a_hand_written_file(tmp_path: Path) -> None:
    path = tmp_path / "hand.csv"
    path.write_text(
        "# TriCal campaign, operator notes allowed\n"
        "time,ball,q1,q2,q3,q4,q5,q6,rx,ry,rz,payload_kg,note\n"
        "0.0,3,10,-90,90,0,45,180,0.0012,-0.0008,0.0021,6.5,first\n"
        "\n"
        "# a comment between rows\n"
        "1.5,1,-10.5,-80,70.25,5,30,-90,0,0,0,,second\n"
    )
    m = trical.Measurements.from_csv(path)
    np.testing.assert_array_equal(m.ball, [3, 1])
    np.testing.assert_allclose(
        m.q_deg, [[10, -90, 90, 0, 45, 180], [-10.5, -80, 70.25, 5, 30, -90]], rtol=1e-15
    )
    np.testing.assert_array_equal(m.r_mm, [[0.0012, -0.0008, 0.0021], [0, 0, 0]])
    np.testing.assert_array_equal(m.payload_kg, [6.5, np.nan])
    # No payload column at all: the model's everywhere.
    m2 = trical.Measurements.from_csv_str("ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n2,0,0,0,0,0,0,1,2,3\n")
    assert np.isnan(m2.payload_kg).all()
    np.testing.assert_array_equal(m2.r_mm, [[1, 2, 3]])


def test_a_nan_in_a_csv_names_the_file_and_line(meas: trical.Measurements, tmp_path: Path) -> None:
    lines = meas.to_csv_str().splitlines()
    cells = lines[3].split(",")
    cells[8] = "NaN"  # ry of the third measurement, line 4 of the file
    lines[3] = ",".join(cells)
    path = tmp_path / "broken-meas.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(trical.MeasurementError, match="line 4") as e:
        trical.Measurements.from_csv(path)
    msg = str(e.value)
    assert "broken-meas.csv" in msg and "ry" in msg and "finite" in msg
    assert isinstance(e.value, trical.TricalError)
    with pytest.raises(trical.MeasurementError, match="line 4"):
        trical.Measurements.from_csv_str("\n".join(lines))


def test_csv_errors(tmp_path: Path) -> None:
    with pytest.raises(trical.TricalIOError, match="missing.csv"):
        trical.Measurements.from_csv(tmp_path / "missing.csv")
    with pytest.raises(trical.MeasurementError, match="line 2.*`ball` = `x`"):
        trical.Measurements.from_csv_str("ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\nx,0,0,0,0,0,0,0,0,0\n")
    with pytest.raises(trical.MeasurementError, match="no column `rx`"):
        trical.Measurements.from_csv_str("ball,q1,q2,q3,q4,q5,q6\n")
    with pytest.raises(trical.MeasurementError, match="line 1.*empty"):
        trical.Measurements.from_csv_str("")
    with pytest.raises(trical.MeasurementError, match="negative"):
        trical.Measurements.from_csv_str(HEADER + "\n1,0,0,0,0,0,0,0,0,0,-2\n")
    with pytest.raises(trical.TricalIOError, match="no-dir"):
        trical.Measurements.from_arrays([1], np.zeros((1, 6))).to_csv(tmp_path / "no-dir" / "m.csv")


# --- Points -----------------------------------------------------------------------------


def test_points_from_arrays_and_csv_round_trip(points: trical.Points, tmp_path: Path) -> None:
    assert len(points) == 9 and repr(points) == "Points(n=9)"
    path = tmp_path / "points.csv"
    points.to_csv(path)
    assert path.read_text() == points.to_csv_str()
    rows = list(csv.reader(io.StringIO(points.to_csv_str())))
    assert rows[0] == ["q1", "q2", "q3", "q4", "q5", "q6", "x", "y", "z"]
    np.testing.assert_allclose([[float(v) for v in r[:6]] for r in rows[1:]], points.q_deg, rtol=1e-15)
    np.testing.assert_array_equal([[float(v) for v in r[6:]] for r in rows[1:]], points.xyz_mm)
    back = trical.Points.from_csv(path)
    np.testing.assert_allclose(back.q_deg, points.q_deg, rtol=1e-15, atol=1e-12)
    np.testing.assert_array_equal(back.xyz_mm, points.xyz_mm)
    again = pickle.loads(pickle.dumps(points))
    np.testing.assert_array_equal(again.xyz_mm, points.xyz_mm)


def test_points_errors(points: trical.Points, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="xyz_mm: 2 rows, but q_deg has 3"):
        trical.Points.from_arrays(np.zeros((3, 6)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"xyz_mm: expected an \(N, 3\)"):
        trical.Points.from_arrays(np.zeros((3, 6)), np.zeros(9))
    lines = points.to_csv_str().splitlines()
    lines[6] = lines[6].rsplit(",", 1)[0] + ",nan"
    path = tmp_path / "pts.csv"
    path.write_text("\n".join(lines))
    with pytest.raises(trical.MeasurementError, match=r"pts\.csv: line 7: `z`"):
        trical.Points.from_csv(path)


# --- leniency and structured errors ------------------------------------------------------


def test_excel_exports_read_like_plain_files(tmp_path: Path) -> None:
    plain = "ball,q1,q2,q3,q4,q5,q6,rx,ry,rz\n1,10,20,30,40,50,60,0.1,0.2,0.3\n"
    excel = (
        "\ufeffball,q1,q2,q3,q4,q5,q6,rx,ry,rz,notes\r\n"
        '"1","10",20,30,40,50,60,0.1,0.2,0.3,"moved, then centred"\r\n'
    )
    path = tmp_path / "excel.csv"
    path.write_bytes(excel.encode("utf-8"))
    a = trical.Measurements.from_csv(path)
    b = trical.Measurements.from_csv_str(plain)
    assert a.ball.tolist() == b.ball.tolist() == [1]
    assert np.array_equal(a.q_deg, b.q_deg) and np.array_equal(a.r_mm, b.r_mm)
    np.testing.assert_allclose(a.q_deg[0], [10, 20, 30, 40, 50, 60], rtol=0, atol=1e-12)


def test_csv_errors_carry_path_line_and_field(tmp_path: Path) -> None:
    path = tmp_path / "far.csv"
    path.write_text("# exported\nq1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2,3\n0,0,0,0,0,0,1e308,2,3\n")
    with pytest.raises(trical.MeasurementError, match="physical range") as e:
        trical.Points.from_csv(path)
    assert (e.value.path, e.value.line, e.value.field) == (str(path), 4, "x")
    assert e.value.parameters is None
    with pytest.raises(trical.MeasurementError) as e:
        trical.Measurements.from_csv_str(HEADER + "\n1,0,0,abc,0,0,0,0,0,0,\n")
    assert (e.value.path, e.value.line, e.value.field) == (None, 2, "q3")
    # A file that cannot be read: a TricalIOError is an OSError with the path.
    with pytest.raises(OSError) as o:
        trical.Measurements.from_csv(tmp_path / "missing.csv")
    assert isinstance(o.value, trical.TricalIOError)
    assert o.value.path == o.value.filename == str(tmp_path / "missing.csv")
    assert o.value.line is None and o.value.field is None
    assert issubclass(trical.TricalIOError, trical.TricalError)
    assert issubclass(trical.TricalIOError, OSError)
    assert trical.TricalIOError.__module__ == "trical"


def test_points_beyond_the_joint_limits_are_refused_by_validate(nominal: trical.Robot) -> None:
    hi = float(nominal.joint_limits_deg()[0, 1])
    q = np.array([[hi + 6.0, -90.0, 90.0, 0.0, 0.0, 0.0]])
    far = trical.Points.from_arrays(q, np.zeros((1, 3)))
    with pytest.raises(trical.MeasurementError, match=r"points\[0\].*q1") as e:
        trical.validate(nominal, far)
    assert e.value.field == "q1"
    q[0, 0] = hi + 4.0  # inside the 5° margin
    trical.validate(nominal, trical.Points.from_arrays(q, np.zeros((1, 3))))
