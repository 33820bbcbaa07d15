"""Independent reference models for the cross-checks: roboticstoolbox-python and pinocchio
robots built straight from the model TOML (read with ``tomllib``, not through trical).

Nothing here calls trical: the numbers the tests compare trical against come from these
third-party implementations and from this file's own reading of the TOML.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

G = 9.81  # m/s², docs/formats.md

Model = dict[str, Any]


def load_toml(path: Path) -> Model:
    with open(path, "rb") as f:
        return tomllib.load(f)


def rigid(model: Model, *, beta: bool = False, compliance: bool = False) -> Model:
    """A copy of the model dict with every beta and/or compliance set to 0."""
    m = copy.deepcopy(model)
    for j in m["joints"]:
        if not beta:
            j["beta_deg"] = 0.0
        if not compliance:
            j["compliance_deg_per_nm"] = 0.0
    return m


def zeroing_dict(*, beta: bool = True, compliance: bool = True) -> dict[str, float]:
    """The `with_parameters` argument that zeroes every beta and/or compliance."""
    out: dict[str, float] = {}
    if beta:
        out.update({f"beta{i}": 0.0 for i in range(6)})
    if compliance:
        out.update({f"c{i}": 0.0 for i in range(1, 7)})
    return out


# --- plain numpy homogeneous transforms -----------------------------------------------


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def tr(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = [x, y, z]
    return t


def frame_spec(spec: dict[str, Any], scale: float = 1.0) -> np.ndarray:
    """`Tr(x,y,z) Rz(alpha) Ry(beta) Rx(gamma)` of a `[base]`/`[tool]` table (mm × scale)."""
    x, y, z = (v * scale for v in spec["xyz_mm"])
    a, b, g = (math.radians(v) for v in spec["zyx_deg"])
    return tr(x, y, z) @ rz(a) @ ry(b) @ rx(g)


def rotation_error(r1: np.ndarray, r2: np.ndarray) -> float:
    """Angle (rad) of r1ᵀ r2, robust near 0."""
    m = r1.T @ r2
    skew = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    return float(math.atan2(0.5 * np.linalg.norm(skew), 0.5 * (np.trace(m) - 1.0)))


def random_q_deg(model: Model, rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
    """n joint vectors (degrees) uniformly inside the limits (shrunk by `margin` degrees)."""
    lim = np.array([j["limits_deg"] for j in model["joints"]], dtype=float)
    return rng.uniform(lim[:, 0] + margin, lim[:, 1] - margin, size=(n, 6))


# --- roboticstoolbox-python -----------------------------------------------------------


def rtb_dh_robot(model: Model) -> Any:
    """An rtb `DHRobot` of `RevoluteMDH` links (mm, rad). Requires every beta to be 0:
    rtb's MDH link is Rx(alpha) Tx(a) Rz(theta) Tz(d)."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    links = []
    for i, j in enumerate(model["joints"]):
        if j.get("beta_deg", 0.0) != 0.0:
            raise ValueError(f"joint {i + 1}: rtb's MDH links have no beta")
        links.append(
            rtb.RevoluteMDH(
                a=j["a_mm"],
                alpha=math.radians(j["alpha_deg"]),
                d=j["d_mm"],
                offset=math.radians(j.get("theta_offset_deg", 0.0)),
                qlim=np.radians(j["limits_deg"]),
            )
        )
    return rtb.DHRobot(
        links,
        name=model["name"],
        base=SE3(frame_spec(model["base"]), check=False),
        tool=SE3(frame_spec(model["tool"]), check=False),
    )


def rtb_ets_robot(model: Model) -> Any:
    """An rtb `Robot` from an elementary transform sequence, with beta: per joint
    Rx(alpha) tx(a) Ry(beta) Rz(offset) Rz(q) tz(d) (mm, rad); C-accelerated fkine."""
    import roboticstoolbox as rtb
    from roboticstoolbox import ET
    from spatialmath import SE3

    ets = ET.SE3(SE3(frame_spec(model["base"]), check=False))
    for j in model["joints"]:
        ets = ets * ET.Rx(math.radians(j["alpha_deg"])) * ET.tx(j["a_mm"])
        beta = j.get("beta_deg", 0.0)
        if beta != 0.0:
            ets = ets * ET.Ry(math.radians(beta))
        off = j.get("theta_offset_deg", 0.0)
        if off != 0.0:
            ets = ets * ET.Rz(math.radians(off))
        ets = ets * ET.Rz() * ET.tz(j["d_mm"])
    ets = ets * ET.SE3(SE3(frame_spec(model["tool"]), check=False))
    return rtb.Robot(ets, name=model["name"])


def fkine_many(robot: Any, q_rad: np.ndarray) -> np.ndarray:
    """rtb fkine of an (N, 6) array as an (N, 4, 4) array."""
    t = robot.fkine(q_rad)
    a = np.asarray(t.A)
    return a.reshape(-1, 4, 4)


# --- pinocchio ------------------------------------------------------------------------


def pin_model(model: Model) -> Any:
    """A pinocchio model of the chain (metres): joint i a revolute-z joint placed at
    [Rz(offset_{i-1}) Tz(d_{i-1})] · Rx(alpha) Tx(a) Ry(beta) of row i (the bracket from
    joint 2 on; the base frame before joint 1); the point masses of the links and the
    payload (no rotational inertia) appended to their joints; gravity −g·world_up."""
    import pinocchio as pin

    mm = 1e-3
    m = pin.Model()
    m.name = model["name"]
    parent = 0
    prev = frame_spec(model["base"], mm)
    joints = model["joints"]
    for i, j in enumerate(joints):
        placement = (
            prev
            @ rx(math.radians(j["alpha_deg"]))
            @ tr(j["a_mm"] * mm, 0, 0)
            @ ry(math.radians(j.get("beta_deg", 0.0)))
        )
        jid = m.addJoint(parent, pin.JointModelRZ(), pin.SE3(placement), f"joint{i + 1}")
        # Frame i = joint frame · Rz(offset_i) Tz(d_i).
        to_fi = rz(math.radians(j.get("theta_offset_deg", 0.0))) @ tr(0, 0, j["d_mm"] * mm)
        masses = [(j.get("mass_kg", 0.0), j.get("com_mm", [0.0, 0.0, 0.0]))]
        if i == 5 and "payload" in model:
            masses.append((model["payload"]["mass_kg"], model["payload"]["com_mm"]))
        for mass, com in masses:
            if mass == 0.0:
                continue
            c = to_fi @ np.array([com[0] * mm, com[1] * mm, com[2] * mm, 1.0])
            m.appendBodyToJoint(jid, pin.Inertia(mass, c[:3], np.zeros((3, 3))), pin.SE3.Identity())
        parent = jid
        prev = to_fi
    up = np.array(model.get("gravity", {}).get("world_up", [0.0, 0.0, 1.0]), dtype=float)
    m.gravity.linear = -G * up / np.linalg.norm(up)
    return m


def pin_gravity(pmodel: Any, q_rad: np.ndarray) -> np.ndarray:
    """pinocchio's generalized gravity (N·m) of each row of an (N, 6) array (rad)."""
    import pinocchio as pin

    data = pmodel.createData()
    return np.array([pin.computeGeneralizedGravity(pmodel, data, q).copy() for q in q_rad])


# --- a pure-numpy MDH+β chain by parameter name ----------------------------------------


def joint_param_names(i: int) -> tuple[str, str, str, str, str, str]:
    """The names of row i (0-based) of the chain: alpha_i, a_i, beta_i, theta_{i+1},
    d_{i+1}, c_{i+1} (docs/formats.md)."""
    return (f"alpha{i}", f"a{i}", f"beta{i}", f"theta{i + 1}", f"d{i + 1}", f"c{i + 1}")


FRAME_KEYS = ("x", "y", "z", "alpha", "beta", "gamma")


def model_parameters(model: Model) -> dict[str, float]:
    """The 72 parameters of a model dict (read with tomllib) by trical's names: mm, deg,
    deg/Nm as in the file (a joint without `harmonics_deg` has zero transmission terms)."""
    out: dict[str, float] = {}
    for i, j in enumerate(model["joints"]):
        alpha, a, beta, theta, d, c = joint_param_names(i)
        out[alpha] = float(j["alpha_deg"])
        out[a] = float(j["a_mm"])
        out[beta] = float(j.get("beta_deg", 0.0))
        out[theta] = float(j.get("theta_offset_deg", 0.0))
        out[d] = float(j["d_mm"])
        out[c] = float(j.get("compliance_deg_per_nm", 0.0))
    for frame in ("base", "tool"):
        vals = list(model[frame]["xyz_mm"]) + list(model[frame]["zyx_deg"])
        for k, v in zip(FRAME_KEYS, vals):
            out[f"{frame}_{k}"] = float(v)
    for i, j in enumerate(model["joints"]):
        for t, v in zip(("sin1", "cos1", "sin2", "cos2"), j.get("harmonics_deg", [0.0] * 4)):
            out[f"theta{i + 1}_{t}"] = float(v)
    return out


def _batch(n: int, m: np.ndarray) -> np.ndarray:
    return np.broadcast_to(m, (n, 4, 4))


def _rz_many(theta: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((theta.size, 4, 4))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, -s, s, c
    out[:, 2, 2] = out[:, 3, 3] = 1.0
    return out


def _frame(p: dict[str, float], frame: str) -> np.ndarray:
    x, y, z, a, b, g = (p[f"{frame}_{k}"] for k in FRAME_KEYS)
    return tr(x, y, z) @ rz(math.radians(a)) @ ry(math.radians(b)) @ rx(math.radians(g))


def mdh_points(
    p: dict[str, float],
    q_deg: np.ndarray,
    r_mm: np.ndarray | None = None,
    tau_nm: np.ndarray | None = None,
) -> np.ndarray:
    """World positions (N, 3), mm, of the points r_mm (N, 3; default the TCP) in the TCP
    frame at joints q_deg (N, 6): the chain of thesis eq. 3.9,
    base · Π [Rx(alpha) Tx(a) Ry(beta) Rz(q + theta + c·tau) Tz(d)] · tool, written here
    from the parameters by name (no trical). tau_nm (N, 6): joint torques for the
    compliance term (None: no compliance)."""
    q = np.radians(np.asarray(q_deg, dtype=float))
    n = q.shape[0]
    t = _batch(n, _frame(p, "base")).copy()
    for i in range(6):
        alpha, a, beta, theta, d, c = joint_param_names(i)
        fixed = rx(math.radians(p[alpha])) @ tr(p[a], 0, 0) @ ry(math.radians(p[beta]))
        th = q[:, i] + math.radians(p[theta])
        if tau_nm is not None:
            th = th + np.radians(p[c] * tau_nm[:, i])
        t = t @ fixed @ _rz_many(th) @ tr(0, 0, p[d])
    t = t @ _frame(p, "tool")
    r = np.zeros((n, 3)) if r_mm is None else np.asarray(r_mm, dtype=float)
    return np.einsum("nij,nj->ni", t[:, :3, :3], r) + t[:, :3, 3]


# --- the thesis' Table 5.1, read straight from data/reference/thesis-tables.toml ---------


def table_5_1(tables: Path) -> dict[str, float]:
    """Table 5.1's "Identified" column by trical's parameter names (mm, deg, deg/Nm),
    read with tomllib from the transcribed thesis tables (not from a model file)."""
    t = load_toml(tables)
    mdh, base = t["identified_mdh"], t["identified_base"]
    out: dict[str, float] = {}
    for i in range(6):
        out[f"alpha{i}"] = float(mdh["alpha_deg"][i])
        out[f"a{i}"] = float(mdh["a_mm"][i])
        out[f"d{i + 1}"] = float(mdh["d_mm"][i])
        out[f"theta{i + 1}"] = float(mdh["theta_offset_deg"][i])
        out[f"beta{i}"] = float(mdh["beta_deg"][i])
        out[f"c{i + 1}"] = float(mdh["compliance_deg_per_nm"][i])
    for k, v in zip(("x", "y", "z"), base["xyz_mm"]):
        out[f"base_{k}"] = float(v)
    for k, v in zip(("alpha", "beta", "gamma"), base["zyx_deg"]):
        out[f"base_{k}"] = float(v)
    return out
