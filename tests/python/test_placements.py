"""Placements of the artifact from Python: ball b of placement k is ball k*1000 + b, its
centre the home centre turned about z and shifted (numpy closed form), and bad
placements are refused by field."""

import numpy as np
import pytest

import trical

PLACEMENTS = """
[[placements]]
name = "left"
rz_deg = 30.0
xyz_mm = [-100.0, 25.0, 0.0]

[[placements]]
name = "right"
rz_deg = -45.0
xyz_mm = [10.0, -5.0, 2.0]
"""


def turned(p, deg, t):
    a = np.radians(deg)
    r = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return r @ np.asarray(p) + np.asarray(t)


def test_placed_ball_ids_and_centres_follow_the_closed_form(data_dir):
    text = (data_dir / "artifacts" / "thesis-4ball.toml").read_text()
    home = trical.Artifact.from_toml_str(text)
    art = trical.Artifact.from_toml_str(text + PLACEMENTS)
    assert art.ids == [1, 2, 3, 4, 1001, 1002, 1003, 1004, 2001, 2002, 2003, 2004]
    assert len(art) == 12
    for b in home.ids:
        c = home.centre(b)
        np.testing.assert_allclose(art.centre(b), c, atol=1e-12)
        np.testing.assert_allclose(art.centre(1000 + b), turned(c, 30.0, [-100, 25, 0]), atol=1e-9)
        np.testing.assert_allclose(art.centre(2000 + b), turned(c, -45.0, [10, -5, 2]), atol=1e-9)
    np.testing.assert_allclose(art.centres()[4:8], [art.centre(1000 + b) for b in home.ids])
    with pytest.raises(trical.MeasurementError, match="unknown ball 3001"):
        art.centre(3001)
    # The file form round-trips.
    again = trical.Artifact.from_toml_str(art.to_toml())
    assert again.ids == art.ids


def test_bad_placements_are_refused_by_field(data_dir):
    text = (data_dir / "artifacts" / "thesis-4ball.toml").read_text()
    with pytest.raises(trical.ModelError, match=r"placements\[0\]\.rz_deg"):
        trical.Artifact.from_toml_str(text + PLACEMENTS.replace("30.0", "nan", 1))
    with pytest.raises(trical.ModelError, match=r"placements\[1\]\.name"):
        trical.Artifact.from_toml_str(text + PLACEMENTS.replace('"right"', '"left"'))
    no_nests = "\n".join(l for l in text.splitlines() if not l.startswith("nests_xyz_mm"))
    with pytest.raises(trical.ModelError, match="nests"):
        trical.Artifact.from_toml_str(no_nests + PLACEMENTS)
