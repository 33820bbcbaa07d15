"""Simulation: a "true" robot that differs from the nominal one, and TriCal ball
measurements and laser-tracker points taken on it. Seeded and deterministic, so tests,
benchmarks and demos repeat exactly.

The measurement model follows the cell: the robot stands at actual joints ``q_act``; the
encoders report ``q = q_act - e`` (``e``: the repeatability, ``noise["joint_deg"]`` per
joint); the indicators read the ball centre in the actual TCP frame plus their noise
(``noise["indicator_mm"]``); a tracker reads the actual TCP plus its noise
(``noise["tracker_mm"]``). Units: mm and degrees.

* :func:`true_robot` (nominal, seed, *, parameters=None, magnitudes=None) -> Robot
* :func:`ball_measurements` (truth, artifact, per_ball=20, *, seed=0, cone_deg=60.0,
  max_offset_mm=0.0, margin_deg=5.0, noise=None, noise_free=False) -> Measurements
* :func:`tracker_points` (truth, n, *, seed=0, margin_deg=10.0, noise=None,
  noise_free=False) -> Points

>>> import trical
>>> nominal = trical.Robot.from_toml("data/robots/kr6-r700-sixx.toml")  # doctest: +SKIP
>>> truth = trical.simulate.true_robot(nominal, seed=1)  # doctest: +SKIP
>>> pts = trical.simulate.tracker_points(truth, 80, seed=2)  # doctest: +SKIP
>>> trical.identify(nominal, points=pts).rms_mm  # doctest: +SKIP
"""

from ._trical import simulate_ball_measurements as ball_measurements
from ._trical import simulate_tracker_points as tracker_points
from ._trical import simulate_true_robot as true_robot

__all__ = ["ball_measurements", "tracker_points", "true_robot"]
