"""Holding torques against pinocchio's generalized gravity.

The pinocchio model is built by hand from the model TOML (crosscheck.pin_model): one
revolute-z joint per MDH row, the θ offsets and d's in the placements, the link and payload
point masses at their centres of mass, gravity −9.81·world_up, metres. pinocchio's q is
the joint variable q (θ = q + offset is in the placements). Convention (docs/formats.md):
τ is what the joint must exert to hold the arm still, i.e. computeGeneralizedGravity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import trical
from crosscheck import load_toml, pin_gravity, pin_model, random_q_deg

N = 200
TOL_NM = 1e-9


def test_holding_torques_match_pinocchio(model_path: Path, rng: np.random.Generator) -> None:
    model = load_toml(model_path)
    robot = trical.Robot.from_toml(model_path)
    q = random_q_deg(model, rng, N)
    ref = pin_gravity(pin_model(model), np.radians(q))
    assert np.abs(ref).max() > 10.0  # the test means something: tens of N·m
    ours = np.stack([robot.holding_torques(qi) for qi in q])
    err = np.abs(ours - ref).max()
    assert err < TOL_NM, f"holding torques differ from pinocchio by {err:.3e} N·m"
    # The batch runs on SIMD lanes (trical.SIMD) with its own sin/cos: the scalar path's
    # numbers to rounding, not to the bit.
    np.testing.assert_allclose(robot.holding_torques_many(q), ours, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "up",
    [
        [0.0, 0.0, -1.0],  # ceiling mount
        [1.0, 0.0, 0.0],  # wall mount
        [0.3, -0.4, 0.866],  # tilted, not normalised: the model normalises it
    ],
)
def test_holding_torques_other_gravity_directions(
    nominal_path: Path, rng: np.random.Generator, up: list[float]
) -> None:
    text = nominal_path.read_text()
    assert "world_up = [0.0, 0.0, 1.0]" in text
    text = text.replace("world_up = [0.0, 0.0, 1.0]", f"world_up = {up!r}")
    robot = trical.Robot.from_toml_str(text)
    model = load_toml(nominal_path)
    model["gravity"]["world_up"] = up
    q = random_q_deg(model, rng, 50)
    ref = pin_gravity(pin_model(model), np.radians(q))
    err = np.abs(robot.holding_torques_many(q) - ref).max()
    assert err < TOL_NM, f"{err:.3e} N·m"


def test_holding_torques_without_payload(thesis_path: Path, rng: np.random.Generator) -> None:
    text = thesis_path.read_text().replace("mass_kg = 6.0\ncom_mm = [20.0, 0.0, -70.0]", "mass_kg = 0.0\ncom_mm = [0.0, 0.0, 0.0]")
    robot = trical.Robot.from_toml_str(text)
    model = load_toml(thesis_path)
    model["payload"] = {"mass_kg": 0.0, "com_mm": [0.0, 0.0, 0.0]}
    q = random_q_deg(model, rng, 50)
    ref = pin_gravity(pin_model(model), np.radians(q))
    err = np.abs(robot.holding_torques_many(q) - ref).max()
    assert err < TOL_NM, f"{err:.3e} N·m"
    with_payload = trical.Robot.from_toml(thesis_path).holding_torques_many(q)
    assert np.abs(with_payload - ref).max() > 1.0


def test_holding_torques_ignore_compliance(thesis_path: Path, rng: np.random.Generator) -> None:
    """τ is evaluated on the undeflected chain: the compliances do not change it."""
    robot = trical.Robot.from_toml(thesis_path)
    stiff = robot.with_parameters({f"c{i}": 0.0 for i in range(1, 7)})
    q = random_q_deg(load_toml(thesis_path), rng, 50)
    np.testing.assert_array_equal(robot.holding_torques_many(q), stiff.holding_torques_many(q))
