"""trical: TriCal robot calibration.

A six-axis robot is described by an MDH+β model (``data/robots/*.toml``): six rows
``T = Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d)`` with ``theta = q + theta_offset +
compliance * tau``, a base frame (world -> F0) and a tool frame (F6 -> TCP), link masses
and a payload for the gravity model. :class:`Robot` loads such a model and computes

* forward kinematics with joint compliance (:meth:`Robot.fk`, :meth:`Robot.fk_many`),
* static holding torques (:meth:`Robot.holding_torques`),
* inverse kinematics, analytic or numerical (:meth:`Robot.ik`),
* the 48-parameter vector by stable name (:meth:`Robot.parameters`).

Calibration: :func:`identify` identifies the model's parameters from TriCal ball
measurements (:class:`Measurements`) on a ball :class:`Artifact` and/or 3-D tracker
:class:`Points`, and returns an :class:`IdentifyResult` (the calibrated robot, the
parameters with their standard deviations, residuals, the report). :mod:`trical.simulate`
draws true robots and measurements taken on them.

Planning: :func:`plan` chooses safe, reachable, collision-free probe poses at every ball
(a pool checked against a :class:`Cell`'s collision model, DETMAX on O1) and returns a
:class:`Plan` (the ``plan.json`` of ``trical plan``); :func:`plan_validation` and
:func:`plan_tracker` give the laser tracker's validation and calibration poses (thesis
§5.2, §5.4). :func:`observability` gives the
observability indices O1..O5 of a robot's identification Jacobian at joint sets, and
:func:`observability_indices` those of any matrix.

Measuring: :class:`SimCell` is the simulated cell as a context manager: its
:meth:`SimCell.measure` runs a plan through the campaign runner of ``trical measure``
(approach, probe, centre, record) and returns a :class:`Campaign` with the
:class:`Measurements`; ``serve=True`` puts it on the real protocols (KUKAVARPROXY and
Sylvac serial lines) for outside clients.

Validation and compensation: :func:`validate` gives the position errors of a model on
independent tracker :class:`Points` (optionally registered via nests, :func:`register`)
with ISO 9283 AP/RP (:func:`iso9283`); :func:`compensate`, :func:`compensate_joints` and
:func:`compensate_krl` turn desired targets into "fake targets" for an unmodified
controller.

Units: millimetres and degrees in every argument and result, N·m for torques, degrees per
N·m for compliances, kg for masses. Errors are :class:`TricalError` subclasses
(:class:`ModelError`, :class:`KinematicsError`, :class:`MeasurementError`,
:class:`IdentificationError`, :class:`PlanningError`, :class:`DeviceError`,
:class:`TricalIOError`); malformed arguments (wrong shapes,
NaN) raise :class:`ValueError`.

>>> import trical
>>> robot = trical.Robot.from_toml("data/robots/kr6-r700-sixx.toml")  # doctest: +SKIP
>>> robot.fk([0, -90, 90, 0, 45, 0])[:3, 3]  # doctest: +SKIP
>>> artifact = trical.Artifact.from_toml("data/artifacts/thesis-4ball.toml")  # doctest: +SKIP
>>> meas = trical.Measurements.from_csv("measurements.csv")  # doctest: +SKIP
>>> result = trical.identify(robot, artifact, meas)  # doctest: +SKIP
>>> result.robot.save_toml("calibrated.toml")  # doctest: +SKIP
>>> cell = trical.Cell.from_toml("data/cells/thesis-cell.toml")  # doctest: +SKIP
>>> p = trical.plan(robot, artifact, cell, per_ball=20)  # doctest: +SKIP
>>> p.write("plan.json"); p.observability["O1"]  # doctest: +SKIP
"""

from . import simulate
from ._trical import (
    DEFAULT_SIGMA_BALL_MM,
    DEFAULT_SIGMA_POINT_MM,
    PARAMETER_NAMES,
    SIMD,
    Artifact,
    Campaign,
    Cell,
    DeviceError,
    IdentificationError,
    IdentifyResult,
    KinematicsError,
    MeasurementError,
    Measurements,
    ModelError,
    Plan,
    PlanningError,
    Points,
    Robot,
    SimCell,
    TricalError,
    TricalIOError,
    Validation,
    __version__,
    compensate,
    compensate_joints,
    compensate_krl,
    error_stats,
    identify,
    iso9283,
    observability,
    observability_indices,
    plan,
    plan_tracker,
    plan_validation,
    position_errors,
    predict_accuracy,
    predict_plan,
    register,
    transform_points,
    validate,
)

__all__ = [
    "DEFAULT_SIGMA_BALL_MM",
    "DEFAULT_SIGMA_POINT_MM",
    "PARAMETER_NAMES",
    "SIMD",
    "Artifact",
    "Campaign",
    "Cell",
    "DeviceError",
    "IdentificationError",
    "IdentifyResult",
    "KinematicsError",
    "MeasurementError",
    "Measurements",
    "ModelError",
    "Plan",
    "PlanningError",
    "Points",
    "Robot",
    "SimCell",
    "TricalError",
    "TricalIOError",
    "Validation",
    "__version__",
    "compensate",
    "compensate_joints",
    "compensate_krl",
    "error_stats",
    "identify",
    "iso9283",
    "observability",
    "observability_indices",
    "plan",
    "plan_tracker",
    "plan_validation",
    "position_errors",
    "predict_accuracy",
    "predict_plan",
    "register",
    "simulate",
    "transform_points",
    "validate",
]
