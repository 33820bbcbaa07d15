#!/usr/bin/env python3
"""The pybotics half of scripts/bench_identify_pybotics.py: identify a robot's MDH and
world-frame parameters from 3-D TCP positions with pybotics' own calibration recipe, and
time it.

Runs in pybotics' virtual environment (numpy < 2, pybotics 3.1.2, scipy), not in trical's:
it imports neither trical nor anything of this repository. The problem comes as JSON on
stdin, the result goes as JSON to stdout:

    in:  {"links": [[alpha_deg, a_mm, theta_offset_deg, d_mm], x6],
          "world": [x, y, z, alpha_deg, beta_deg, gamma_deg],   # Tr Rz Ry Rx
          "tool": [x, y, z, alpha_deg, beta_deg, gamma_deg],
          "link_mask": [[bool x4], x6], "world_mask": [bool x6],
          "q_deg": [[..6], xN], "xyz_mm": [[..3], xN], "repeat": R}
    out: {"seconds": [..R], "nfev": .., "njev": .., "status": .., "message": ..,
          "links": .., "world": .. (identified, same units), "rms_mm": ..,
          "versions": {...}}

pybotics' recipe (its calibration example and tests): an `OptimizationHandler` with masks
on the kinematic chain / tool / world frame vectors, and `scipy.optimize.least_squares`
with its defaults (trust-region reflective, 2-point finite-difference Jacobian, tolerances
1e-8) on `optimize_accuracy`, whose residual is the position error norm of each pose.
"""

from __future__ import annotations

import json
import math
from importlib.metadata import version
import sys
import time
from typing import Any

import numpy as np
import scipy
import scipy.optimize
from pybotics.geometry import matrix_2_vector, vector_2_matrix
from pybotics.kinematic_chain import MDHKinematicChain
from pybotics.optimization import OptimizationHandler, compute_absolute_errors, optimize_accuracy
from pybotics.robot import Robot
from pybotics.tool import Tool


def frame(v: list[float]) -> np.ndarray:
    """Tr(x, y, z) Rz(alpha) Ry(beta) Rx(gamma): pybotics' EULER_ZYX vector (rad)."""
    return vector_2_matrix(np.array(v[:3] + [math.radians(a) for a in v[3:]]))


def robot(problem: dict[str, Any]) -> Robot:
    # pybotics' MDH link vector is [alpha, a, theta, d], angles in rad, lengths in any unit.
    links = np.array(
        [[math.radians(al), a, math.radians(th), d] for al, a, th, d in problem["links"]]
    )
    r = Robot(MDHKinematicChain(links), tool=Tool(matrix=frame(problem["tool"])))
    r.world_frame = frame(problem["world"])
    return r


def main() -> None:
    problem = json.load(sys.stdin)
    q = np.radians(np.array(problem["q_deg"], dtype=float))
    xyz = np.array(problem["xyz_mm"], dtype=float)
    link_mask = [bool(b) for row in problem["link_mask"] for b in row]
    seconds = []
    result = handler = None
    for _ in range(int(problem["repeat"])):
        handler = OptimizationHandler(
            robot=robot(problem), kinematic_chain_mask=link_mask, world_mask=problem["world_mask"]
        )
        t0 = time.perf_counter()
        result = scipy.optimize.least_squares(
            fun=optimize_accuracy,
            x0=handler.generate_optimization_vector(),
            args=(handler, q, xyz),
            **problem.get("least_squares", {}),
        )
        handler.apply_optimization_vector(result.x)
        seconds.append(time.perf_counter() - t0)
    assert result is not None and handler is not None
    calibrated = handler.robot
    errors = compute_absolute_errors(qs=q, positions=xyz, robot=calibrated)
    links = calibrated.kinematic_chain.matrix
    world = matrix_2_vector(calibrated.world_frame)
    json.dump(
        {
            "seconds": seconds,
            "nfev": int(result.nfev),
            "njev": int(result.njev) if result.njev is not None else None,
            "status": int(result.status),
            "message": str(result.message),
            "links": [
                [math.degrees(al), a, math.degrees(th), d] for al, a, th, d in links.tolist()
            ],
            "world": list(world[:3]) + [math.degrees(v) for v in world[3:]],
            "rms_mm": float(np.sqrt(np.mean(errors**2))),
            "versions": {
                "pybotics": version("pybotics"),
                "numpy": np.__version__,
                "scipy": scipy.__version__,
                "python": sys.version.split()[0],
            },
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main()
