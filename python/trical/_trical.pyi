"""Type stubs of ``trical._trical``, the native module of the ``trical`` package.

Units everywhere: millimetres (lengths, positions), degrees (joint values, angles),
N·m (torques), degrees per N·m (compliances). The Rust core works in radians inside; the
conversion happens at this boundary.
"""

import os
import pathlib
from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np
import numpy.typing as npt
from typing import Any, ClassVar, final

from typing_extensions import TypeAlias

__all__ = [
    "__version__",
    "PARAMETER_NAMES",
    "SIMD",
    "DEFAULT_SIGMA_BALL_MM",
    "DEFAULT_SIGMA_POINT_MM",
    "Robot",
    "Artifact",
    "Measurements",
    "Points",
    "IdentifyResult",
    "Cell",
    "Plan",
    "identify",
    "plan",
    "plan_validation",
    "plan_tracker",
    "observability",
    "observability_indices",
    "simulate_true_robot",
    "simulate_ball_measurements",
    "simulate_tracker_points",
    "TricalError",
    "ModelError",
    "KinematicsError",
    "MeasurementError",
    "IdentificationError",
    "TricalIOError",
    "PlanningError",
    "DeviceError",
    "Validation",
    "validate",
    "position_errors",
    "predict_accuracy",
    "predict_plan",
    "error_stats",
    "register",
    "transform_points",
    "iso9283",
    "compensate",
    "compensate_joints",
    "compensate_krl",
    "SimCell",
    "Campaign",
]

_Float64Array: TypeAlias = npt.NDArray[np.float64]
_Int64Array: TypeAlias = npt.NDArray[np.int64]
_Path: TypeAlias = str | os.PathLike[str]

__version__: str
"""The version of the native module (the workspace's crate version)."""

SIMD: str
"""The instruction set the batch kernels (:meth:`Robot.fk_many`,
:meth:`Robot.holding_torques_many`) run on, chosen at import from this CPU:
``"avx2+fma (4 lanes)"``, ``"sse4.2 (2 lanes)"`` or ``"scalar"``."""

PARAMETER_NAMES: tuple[str, ...]
"""The 72 parameter names in vector order (see :meth:`Robot.parameters`)."""

DEFAULT_SIGMA_BALL_MM: float
"""Default σ of a TriCal ball equation, mm (0.01: the indicators' 1.8 µm and the robot's
repeatability together); the default of ``identify(sigma_ball_mm=...)``."""

DEFAULT_SIGMA_POINT_MM: float
"""Default σ of a tracker point, mm (0.015); the default of
``identify(sigma_point_mm=...)``."""

class TricalError(Exception):
    """Base class of every error trical raises (besides ValueError for bad arguments).

    The structure of the Rust error, ``None`` where it has none: ``path`` (the file),
    ``line`` (1-based, header and comments counted), ``field`` (a model-file field such
    as ``joints[3].limits_deg`` or a CSV column such as ``q1``), ``parameters`` (the
    undetermined parameters of a rank-deficient identification)."""

    path: str | None
    line: int | None
    field: str | None
    parameters: list[str] | None

class ModelError(TricalError):
    """The robot model (or artifact) is malformed or invalid, or a parameter name is
    unknown."""

class KinematicsError(TricalError):
    """Inverse kinematics failed: target unreachable or singular, every solution outside
    the joint limits, no convergence, or the model is not of the analytic family."""

class MeasurementError(TricalError):
    """Measurements are malformed (a bad CSV row: the message names the file and the
    line) or name a ball the artifact does not have."""

class IdentificationError(TricalError):
    """Identification failed: the measurements leave parameters undetermined (the
    message names them), there are too few measurements, an option is invalid, or the
    linear algebra failed."""

class TricalIOError(TricalError, OSError):
    """A file could not be read or written; the message names the path. Also an
    OSError, so ``except OSError`` catches it."""

class PlanningError(TricalError):
    """Pose planning cannot meet its quota: a ball has too few safe, reachable,
    collision-free candidate poses (the message names it); enlarge the pool or lower the
    per-ball quota."""

class DeviceError(TricalError):
    """A campaign stopped on the cell: the robot refused a command, a device timed out,
    dropped the connection or answered garbage, or centring gave up. The message names
    the pose and the ball; every pose measured before it is on disk (``resume=True``)."""

@final
class Robot:
    """A six-axis robot model (MDH+β chain, base and tool frames, masses, payload, joint
    compliances) with forward and inverse kinematics and static holding torques.

    Units: millimetres and degrees in every argument and result; torques in N·m;
    compliances in degrees per N·m. A Robot is immutable: :meth:`with_parameters`
    returns a new one. Create one with :meth:`from_toml` or :meth:`from_toml_str`.
    """

    @staticmethod
    def from_toml(path: _Path) -> Robot:
        """Read a robot model TOML file (see docs/formats.md).

        :param path: the file (str or path-like).
        :raises TricalIOError: the file cannot be read (the message names the path).
        :raises ModelError: its content is malformed or invalid (the message names the path).
        """

    @staticmethod
    def from_toml_str(text: str) -> Robot:
        """Parse a robot model from TOML text (lengths in mm, angles in degrees,
        compliances in deg/Nm, masses in kg, as in the files).

        :raises ModelError: the text is malformed or a value is invalid.
        """

    @staticmethod
    def from_urdf(
        path: _Path, tip: str | None = None, base: str | None = None, name: str | None = None
    ) -> Robot:
        """Import the six-axis chain of a URDF (plain XML, xacro expanded) exactly: the
        model's rigid FK equals the description's. ``q_i`` is the URDF joint position.

        :param path: the URDF file.
        :param tip: the chain's last link (default ``tool0``, else the end of the longest chain).
        :param base: its first link (default the root link).
        :param name: the model's name (default the URDF's robot name).
        :raises TricalIOError: the file cannot be read.
        :raises ModelError: it is not a chain of six revolute joints (message: path, XML line).

        Missing inertials and ignored passive joints are issued as :class:`UserWarning`.
        """

    def to_urdf(self) -> str:
        """The model as URDF text (root ``world``, ``base_link`` = frame 0,
        ``link_1..link_6``, ``flange`` = frame 6, ``tcp`` = the tool frame): exact for the
        rigid FK. Joint compliance has no URDF form; the header comment gives the values."""

    def to_toml(self) -> str:
        """The model as TOML text (the file format: mm, degrees, deg/Nm, kg; comments
        are not kept). ``Robot.from_toml_str(r.to_toml())`` reproduces ``r`` exactly."""

    def save_toml(self, path: _Path) -> None:
        """Write the model as a TOML file, whole or not at all (temporary file, then rename).

        :param path: the file to write (str or path-like).
        :raises TricalIOError: the file cannot be written (the message names the path).
        """

    @property
    def name(self) -> str:
        """The model's human-readable name."""

    def __reduce__(self) -> tuple[Callable[[str], Robot], tuple[str]]:
        """Pickle support: a Robot pickles as its TOML text (exact round trip)."""

    def fk(self, q_deg: npt.ArrayLike) -> _Float64Array:
        """Forward kinematics, joint compliance applied.

        :param q_deg: the six joint values q1..q6, degrees, shape (6,).
        :returns: the world → TCP transform, a (4, 4) homogeneous matrix, translation in mm.
        :raises ValueError: wrong shape or a non-finite value.
        """

    def fk_many(self, q_deg: npt.ArrayLike, *, out: _Float64Array | None = None) -> _Float64Array:
        """Forward kinematics of many joint vectors, compliance applied; runs without the GIL.
        A model without compliance skips the torque pass.

        :param q_deg: joint values, degrees, shape (N, 6).
        :param out: a C-contiguous, writeable float64 array of shape (N, 4, 4) to write
            into (and return) instead of a new one.
        :returns: world → TCP transforms, shape (N, 4, 4), translations in mm.
        :raises ValueError: wrong shape or a non-finite value; ``out`` of another shape,
            not C-contiguous or read-only.
        :raises TypeError: ``out`` is not a float64 array.
        """

    def link_frames(self, q_deg: npt.ArrayLike) -> _Float64Array:
        """The world frames F0 (base) .. F6 (flange), compliance applied.

        :param q_deg: the six joint values, degrees, shape (6,).
        :returns: shape (7, 4, 4) homogeneous matrices, translations in mm.
        :raises ValueError: wrong shape or a non-finite value.
        """

    def holding_torques(self, q_deg: npt.ArrayLike) -> _Float64Array:
        """The torque each joint must exert to hold the arm and payload still against
        gravity, evaluated on the undeflected chain (pinocchio's generalized gravity).

        :param q_deg: the six joint values, degrees, shape (6,).
        :returns: τ1..τ6 in N·m, shape (6,).
        :raises ValueError: wrong shape or a non-finite value.
        """

    def holding_torques_many(
        self, q_deg: npt.ArrayLike, *, out: _Float64Array | None = None
    ) -> _Float64Array:
        """Holding torques of many joint vectors; runs without the GIL.

        :param q_deg: joint values, degrees, shape (N, 6).
        :param out: a C-contiguous, writeable float64 array of shape (N, 6) to write into
            (and return) instead of a new one.
        :returns: torques in N·m, shape (N, 6).
        :raises ValueError: wrong shape or a non-finite value; ``out`` of another shape,
            not C-contiguous or read-only.
        :raises TypeError: ``out`` is not a float64 array.
        """

    def ik(self, pose: npt.ArrayLike) -> list[_Float64Array]:
        """Inverse kinematics: every joint solution inside the joint limits (at most one
        per configuration) whose TCP is at ``pose``.

        Analytic for models of the KR AGILUS family without compliance, numerical (seeded
        analytically) otherwise; joints with more than ±180° of range get the
        turn-equivalent in (−180°, 180°] when it is inside the limits.

        :param pose: the world → TCP pose: a (4, 4) homogeneous matrix with translation
            in mm, or ``[x, y, z, alpha, beta, gamma]`` in mm and degrees meaning
            ``Tr(x, y, z) Rz(alpha) Ry(beta) Rx(gamma)``.
        :returns: joint vectors in degrees, each of shape (6,).
        :raises KinematicsError: unreachable, singular, outside the limits, no convergence.
        :raises ValueError: wrong shape, a non-finite value, or a non-rigid matrix.
        """

    def ik_solutions(self, pose: npt.ArrayLike) -> list[dict[str, object]]:
        """Like :meth:`ik`, with the configuration of each solution.

        :param pose: as for :meth:`ik` (mm and degrees).
        :returns: dicts ``{"q_deg": ndarray (6,) in degrees, "shoulder": "front" | "back",
            "elbow": "up" | "down", "wrist": "noflip" | "flip"}``; the flags are ``None``
            for a chain in no analytic family (see docs/formats.md, ``trical ik``).
        :raises KinematicsError: as :meth:`ik`.
        """

    def configuration(self, q_deg: npt.ArrayLike) -> dict[str, str]:
        """The configuration flags of a joint vector.

        :param q_deg: the six joint values, degrees, shape (6,).
        :returns: ``{"shoulder": "front" | "back", "elbow": "up" | "down",
            "wrist": "noflip" | "flip"}``.
        :raises KinematicsError: the model is too far from the analytic family to say.
        """

    def is_analytic(self) -> bool:
        """Whether :meth:`ik` is solved analytically (a KR AGILUS family member without
        compliance); otherwise it runs the numerical solver."""

    def parameters(self) -> dict[str, float]:
        """All 72 parameters by stable name, in vector order (``alpha0, a0, beta0,
        theta1, d1, c1, …, base_x … base_gamma, tool_x … tool_gamma``, then each joint's
        transmission-error terms ``theta1_sin1 … theta6_cos2``), in their units:
        mm for lengths and positions, degrees for angles, deg/Nm for compliances (see
        :meth:`parameter_units`)."""

    @staticmethod
    def parameter_units() -> dict[str, str]:
        """The unit of each parameter: ``"mm"``, ``"deg"`` or ``"deg/Nm"``."""

    def get(self, name: str) -> float:
        """The value of one parameter in its unit (mm, deg or deg/Nm).

        :param name: a stable parameter name, e.g. ``"a2"`` or ``"base_gamma"``.
        :raises ModelError: unknown name.
        """

    def with_parameters(self, values: Mapping[str, float]) -> Robot:
        """A new Robot with some parameters changed; this one is left unchanged.

        :param values: parameter name → value in its unit (mm, deg or deg/Nm).
        :raises ModelError: an unknown name or a non-finite value.
        :raises TypeError: not a mapping of str to float.
        """

    def identified_parameter_names(self) -> list[str]:
        """The parameters to identify: the model's ``[identify]`` list, or the thesis'
        31 by default."""

    def joint_limits_deg(self) -> _Float64Array:
        """The joint limits in degrees, shape (6, 2): rows [min, max] of joints 1..6."""


@final
class Artifact:
    """The ball artifact of a TriCal calibration: datum balls with integer ids and their
    centres in the world (artifact) frame, mm, as a CMM measured them. Immutable; create
    one with :meth:`from_toml` or :meth:`from_toml_str`."""

    @staticmethod
    def from_toml(path: _Path) -> Artifact:
        """Read an artifact TOML file (see docs/formats.md).

        :raises TricalIOError: the file cannot be read (the message names the path).
        :raises ModelError: its content is malformed or invalid (the message names the path).
        """

    @staticmethod
    def from_toml_str(text: str) -> Artifact:
        """Parse an artifact from TOML text (mm).

        :raises ModelError: the text is malformed or a value is invalid.
        """

    def to_toml(self) -> str:
        """The artifact as TOML text (the file format, mm; comments are not kept)."""

    @property
    def name(self) -> str:
        """The artifact's human-readable name."""

    @property
    def ball_diameter_mm(self) -> float:
        """The diameter of the datum balls, mm."""

    @property
    def ids(self) -> list[int]:
        """The ball ids, in file order."""

    def centre(self, id: int) -> _Float64Array:
        """The centre of one ball in the world frame, mm, shape (3,).

        :raises MeasurementError: the artifact has no ball ``id``.
        """

    def centres(self) -> _Float64Array:
        """Every ball centre in the world frame, mm, shape (K, 3), rows in :attr:`ids`
        order."""

    def __len__(self) -> int:
        """The number of balls."""

    def __reduce__(self) -> tuple[Callable[[str], Artifact], tuple[str]]:
        """Pickle support: an Artifact pickles as its TOML text."""

@final
class Measurements:
    """TriCal ball measurements: per centred pose the ball id, the joint readings q1..q6
    (degrees) and the ball centre in the TCP frame ``r`` (mm, from the indicators; ≈ 0
    after full centring), optionally the payload (kg). Measurement equation:
    ``artifact.centre(ball) = T_world_tcp(q) @ [r, 1]``. Immutable; create them with
    :meth:`from_csv`, :meth:`from_arrays` or :func:`trical.simulate.ball_measurements`.
    """

    @staticmethod
    def from_csv(path: _Path) -> Measurements:
        """Read a ball measurement CSV: header ``ball,q1..q6,rx,ry,rz[,payload_kg]``
        (columns found by name, extra columns allowed, ``#`` comment lines), joints in
        degrees, r in mm, payload in kg (empty: the model's).

        :raises TricalIOError: the file cannot be read (the message names the path).
        :raises MeasurementError: a row is malformed or holds a non-finite value (the
            message names the file and the line).
        """

    @staticmethod
    def from_csv_str(text: str) -> Measurements:
        """Parse ball measurements from CSV text (the file format).

        :raises MeasurementError: a row is malformed (the message names the line).
        """

    @staticmethod
    def from_arrays(
        ball: npt.ArrayLike,
        q_deg: npt.ArrayLike,
        r_mm: npt.ArrayLike | None = None,
        payload_kg: npt.ArrayLike | None = None,
    ) -> Measurements:
        """Ball measurements from arrays.

        :param ball: ball ids, whole numbers ≥ 0, shape (N,).
        :param q_deg: joint readings, degrees, shape (N, 6).
        :param r_mm: ball centres in the TCP frame, mm, shape (N, 3); default zeros.
        :param payload_kg: payload mass during each measurement, kg, shape (N,); NaN
            means the model's payload; default: the model's for every row.
        :raises ValueError: wrong shapes, non-finite values, ids that are not whole
            numbers ≥ 0, negative payloads.
        """

    def to_csv(self, path: _Path) -> None:
        """Write the measurements as a CSV file (degrees, mm, kg), whole or not at all
        (temporary file, then rename).

        :raises TricalIOError: the file cannot be written (the message names the path).
        """

    def to_csv_str(self) -> str:
        """The measurements as CSV text (the file format)."""

    @property
    def ball(self) -> _Int64Array:
        """The ball ids, shape (N,), int64."""

    @property
    def q_deg(self) -> _Float64Array:
        """The joint readings, degrees, shape (N, 6)."""

    @property
    def r_mm(self) -> _Float64Array:
        """The ball centres in the TCP frame (indicator readings), mm, shape (N, 3)."""

    @property
    def payload_kg(self) -> _Float64Array:
        """The payload of each measurement, kg, shape (N,); NaN where the model's
        payload applies."""

    def __len__(self) -> int:
        """The number of measurements N."""

    def __reduce__(self) -> tuple[Callable[[str], Measurements], tuple[str]]:
        """Pickle support: Measurements pickle as their CSV text."""

@final
class Points:
    """3-D point measurements (a laser tracker's): per pose the joint readings q1..q6
    (degrees) and the TCP position measured in the world frame (mm). Measurement
    equation: ``xyz = T_world_tcp(q) @ [0, 0, 0, 1]``. Immutable; create them with
    :meth:`from_csv`, :meth:`from_arrays` or :func:`trical.simulate.tracker_points`."""

    @staticmethod
    def from_csv(path: _Path) -> Points:
        """Read a point measurement CSV: header ``q1..q6,x,y,z`` (columns found by name),
        joints in degrees, positions in mm.

        :raises TricalIOError: the file cannot be read (the message names the path).
        :raises MeasurementError: a row is malformed or holds a non-finite value (the
            message names the file and the line).
        """

    @staticmethod
    def from_csv_str(text: str) -> Points:
        """Parse point measurements from CSV text (the file format).

        :raises MeasurementError: a row is malformed (the message names the line).
        """

    @staticmethod
    def from_arrays(q_deg: npt.ArrayLike, xyz_mm: npt.ArrayLike) -> Points:
        """Point measurements from arrays.

        :param q_deg: joint readings, degrees, shape (N, 6).
        :param xyz_mm: TCP positions in the world frame, mm, shape (N, 3).
        :raises ValueError: wrong shapes or non-finite values.
        """

    def to_csv(self, path: _Path) -> None:
        """Write the points as a CSV file (degrees, mm), whole or not at all.

        :raises TricalIOError: the file cannot be written (the message names the path).
        """

    def to_csv_str(self) -> str:
        """The points as CSV text (the file format)."""

    @property
    def q_deg(self) -> _Float64Array:
        """The joint readings, degrees, shape (N, 6)."""

    @property
    def xyz_mm(self) -> _Float64Array:
        """The measured TCP positions in the world frame, mm, shape (N, 3)."""

    def __len__(self) -> int:
        """The number of points N."""

    def __reduce__(self) -> tuple[Callable[[str], Points], tuple[str]]:
        """Pickle support: Points pickle as their CSV text."""

@final
class IdentifyResult:
    """The result of :func:`identify`. Immutable.

    Units: parameter values and standard deviations in each parameter's unit (``mm``,
    ``deg`` or ``deg/Nm``; see :attr:`units`); residuals and their statistics in mm.
    """

    @property
    def robot(self) -> Robot:
        """The calibrated robot: the starting model with the identified parameters
        replaced, every other parameter unchanged."""

    @property
    def names(self) -> list[str]:
        """The identified parameters' names, in the order of :attr:`nominal`,
        :attr:`identified` and :attr:`std`."""

    @property
    def units(self) -> list[str]:
        """The unit of each identified parameter: ``"mm"``, ``"deg"`` or ``"deg/Nm"``."""

    @property
    def nominal(self) -> _Float64Array:
        """The parameters' values in the starting model, shape (m,), their units."""

    @property
    def identified(self) -> _Float64Array:
        """The identified values, shape (m,), their units."""

    @property
    def std(self) -> _Float64Array:
        """The standard deviations of the identified values, shape (m,), their units
        (covariance scaled by the a-posteriori σ factor)."""

    @property
    def residuals_mm(self) -> _Float64Array:
        """Residual ``target - predicted`` of every measurement at the solution, mm,
        shape (N, 3): the ball measurements first (in their order), then the points."""

    @property
    def iterations(self) -> int:
        """Gauss–Newton iterations done."""

    @property
    def converged(self) -> bool:
        """Whether a stopping rule (step or cost) was met before ``max_iterations``."""

    @property
    def rms_mm(self) -> float:
        """RMS of the residual norms at the solution, mm."""

    @property
    def max_mm(self) -> float:
        """The largest residual norm at the solution, mm."""

    @property
    def sigma_factor(self) -> float:
        """The a-posteriori σ factor √(SSR_w / (3N − m)): ≈ 1 when the σ's are right."""

    @property
    def singular_values(self) -> _Float64Array:
        """Scaled singular values of the identification Jacobian at the solution,
        largest first (dimensionless)."""

    @property
    def observability(self) -> dict[str, float]:
        """The observability indices at the solution: ``{"O1": …, …, "O5": …}``."""

    @property
    def correlations(self) -> list[tuple[str, str, float]]:
        """Parameter pairs whose correlation exceeds 0.95 in magnitude: ``(a, b, r)``."""

    @property
    def truncated(self) -> list[list[str]]:
        """The directions a truncated SVD dropped, each as the parameters it involves
        (largest share first); empty for a full-rank solution."""

    @property
    def report(self) -> dict[str, Any]:
        """The identification report as a dict: the content of :meth:`report_json`
        (``iterations``, ``converged``, ``residual_mm``, ``observability``,
        ``parameters``, ``sigma_factor``, ``n_ball``, ``n_point``, ``truncated``,
        ``correlations``, ``residuals_per_group``, ``singular_values``). A new dict on
        each access."""

    def report_json(self) -> str:
        """The identification report as JSON text (the ``report.json`` format of
        ``trical identify``; docs/formats.md)."""

    def parameter_table(self) -> list[dict[str, Any]]:
        """One dict per identified parameter: ``{"name": str, "unit": str, "nominal":
        float, "identified": float, "change": float, "std": float}``, values in the
        parameter's unit, ``change = identified - nominal``."""

def identify(
    robot: Robot,
    artifact: Artifact | None = None,
    measurements: Measurements | None = None,
    points: Points | None = None,
    *,
    parameters: Iterable[str] | None = None,
    sigma_ball_mm: float = 0.01,
    sigma_point_mm: float = 0.015,
    truncate: bool = False,
    max_iterations: int = 50,
    rank_tolerance: float = 1e-8,
    max_std_mm: float = 1.0,
    harmonics: bool = False,
    cv_folds: int = 5,
    cv_backward: bool = False,
    robust: float | None = None,
    prior_mm: float | None = None,
    joint_sigma_deg: Sequence[float] | None = None,
) -> IdentifyResult:
    """Identify the parameters of ``robot`` (the starting model, e.g. the nominal one)
    from TriCal ball ``measurements`` on ``artifact`` and/or tracker ``points``:
    Gauss–Newton with SVD on scaled columns and Levenberg–Marquardt damping, without
    the GIL.

    Each measurement gives three equations ``target = T_world_tcp(q) @ [r, 1]``
    weighted by 1/σ.

    :param robot: the starting model; the result's robot is it with the identified
        parameters replaced.
    :param artifact: the artifact the ball measurements were taken on.
    :param measurements: TriCal ball measurements (need ``artifact``).
    :param points: 3-D tracker points (target = the measured TCP).
    :param parameters: names to identify (default: the model's ``[identify]`` list, the
        thesis' 31).
    :param sigma_ball_mm: σ of each coordinate of a ball equation, mm.
    :param sigma_point_mm: σ of each coordinate of a point equation, mm.
    :param truncate: drop undetermined directions (minimum-norm, truncated-SVD
        solution; see :attr:`IdentifyResult.truncated`) instead of raising.
    :param max_iterations: the most Gauss–Newton iterations.
    :param rank_tolerance: physically scaled singular values below this × the largest
        are undetermined directions.
    :param max_std_mm: a direction whose a-priori σ exceeds this (mm at the arm's
        reach: lengths in mm, angles × the arm's length, compliances × the arm's length
        × the joint's typical torque) is undetermined too.
    :param harmonics: also identify the joints' transmission-error terms
        (``theta<i>_sin1`` … ``theta<i>_cos2``) that cross-validation on held-out
        measurements accepts; the report's ``harmonics`` gives the choice.
    :param cv_folds: folds of that cross-validation (at least 2).
    :param cv_backward: then drop single (joint, order) pairs while that lowers the
        cross-validated error (off by default: on ball data it validated worse).
    :param robust: a robust loss against the odd bad centring: Huber weights beyond this
        many robust σ's of the residual norms (e.g. ``3.0``), iteratively reweighted
        (``trical identify --robust``); ``None``: least squares.
    :param prior_mm: regularise toward the nominal model with this prior σ, mm at the
        arm's reach, for weakly determined parameters (``trical identify --prior-mm``);
        the report's parameters then carry each one's ``bias`` (regularised minus
        least-squares value); ``None``: no prior.
    :param joint_sigma_deg: weighted least squares: six σ's (degrees) of the joint-angle
        errors the model leaves out; each equation's σ grows by them as seen at its pose
        (``trical identify --joint-sigma-deg``); ``None``: equal weights.
    :raises TypeError: no measurements at all, or ball measurements without an artifact.
    :raises ValueError: a parameter listed twice.
    :raises ModelError: an unknown parameter name.
    :raises MeasurementError: a measurement names a ball the artifact does not have.
    :raises IdentificationError: an invalid option (a non-positive σ,
        ``max_iterations=0``, a tolerance out of range), too few measurements (3
        equations each) for the parameters, or parameters the data do not determine
        (named in the message).
    """

def simulate_true_robot(
    nominal: Robot,
    seed: int,
    *,
    parameters: Iterable[str] | None = None,
    magnitudes: dict[str, float] | None = None,
) -> Robot:
    """A simulated "true" robot: ``nominal`` with uniform errors on ``parameters``,
    seeded. Exported as :func:`trical.simulate.true_robot`.

    :param nominal: the robot to perturb.
    :param seed: the random seed (≥ 0).
    :param parameters: names to perturb (default: the nominal's ``[identify]`` list).
    :param magnitudes: half-ranges of the uniform errors by name, overriding the
        defaults: ``length_mm`` (a, d; 0.5), ``angle_deg`` (α, θ; 0.05), ``beta_deg``
        (0.02), ``base_mm`` (2.0), ``base_deg`` (0.3), ``tool_mm`` (0.2), ``tool_deg``
        (0.05), ``compliance_deg_per_nm`` (0.03).
    :raises ValueError: an unknown key or a negative or non-finite magnitude.
    :raises ModelError: an unknown parameter name.
    """

def simulate_ball_measurements(
    truth: Robot,
    artifact: Artifact,
    per_ball: int = 20,
    *,
    seed: int = 0,
    cone_deg: float = 60.0,
    max_offset_mm: float = 0.0,
    margin_deg: float = 5.0,
    noise: dict[str, float] | None = None,
    noise_free: bool = False,
) -> Measurements:
    """``per_ball`` simulated TriCal measurements at every ball of ``artifact`` on the
    robot ``truth``, seeded. Exported as :func:`trical.simulate.ball_measurements`.

    :param truth: the robot the measurements are taken on.
    :param artifact: the balls, measured in file order, ``per_ball`` each.
    :param per_ball: measurements per ball.
    :param seed: the random seed (≥ 0).
    :param cone_deg: the probe axis is within this angle of straight down, degrees.
    :param max_offset_mm: the largest reading ``|r|``, mm (0: fully centred poses).
    :param margin_deg: joints stay this far inside their limits, degrees.
    :param noise: standard deviations overriding the defaults: ``joint_deg``
        (encoders/repeatability, 1e-3), ``indicator_mm`` (0.0018); ``tracker_mm`` is
        not used here.
    :param noise_free: no noise at all (do not combine with ``noise``).
    :raises KinematicsError: too few reachable poses at a ball.
    :raises ValueError: a negative or non-finite option or noise; an unknown noise key.
    :raises TypeError: ``noise`` together with ``noise_free=True``.
    """

def simulate_tracker_points(
    truth: Robot,
    n: int,
    *,
    seed: int = 0,
    margin_deg: float = 10.0,
    noise: dict[str, float] | None = None,
    noise_free: bool = False,
) -> Points:
    """``n`` simulated laser-tracker points on the robot ``truth`` at joint sets uniform
    within the limits shrunk by ``margin_deg``, seeded. Exported as
    :func:`trical.simulate.tracker_points`.

    :param truth: the robot the points are measured on.
    :param n: the number of points.
    :param seed: the random seed (≥ 0).
    :param margin_deg: joint-limit margin, degrees.
    :param noise: standard deviations overriding the defaults: ``joint_deg`` (1e-3),
        ``tracker_mm`` (0.01); ``indicator_mm`` is not used here.
    :param noise_free: no noise at all (do not combine with ``noise``).
    :raises ValueError: a negative or non-finite option or noise, an unknown noise key,
        a margin that leaves nothing of a joint's range.
    :raises TypeError: ``noise`` together with ``noise_free=True``.
    """

@final
class Cell:
    """A cell file (``cell.toml``, docs/formats.md): the robot model and artifact files a
    campaign uses, the controller and the indicators, and the collision model
    :func:`plan` checks poses against. Relative paths in the file are resolved against
    its folder. Immutable; create one with :meth:`from_toml`.

    Units: mm.
    """

    @staticmethod
    def from_toml(path: _Path) -> Cell:
        """Read and validate a cell TOML file.

        :param path: the file (str or path-like).
        :raises TricalIOError: the file cannot be read (the message names the path).
        :raises ModelError: its content is malformed or invalid, e.g. a negative
            clearance or a box with ``min_mm > max_mm`` (the message names the path).
        """

    @property
    def path(self) -> pathlib.Path:
        """The cell file this was read from, as given."""

    @property
    def driver(self) -> str:
        """The robot driver: ``"kukavarproxy"`` or ``"sim"``."""

    @property
    def address(self) -> str:
        """The controller address (``host:port``), empty if the file gives none."""

    @property
    def robot_model_path(self) -> pathlib.Path:
        """The robot model file (``[robot] model``), resolved against the cell file's
        folder."""

    @property
    def truth_model_path(self) -> pathlib.Path | None:
        """``driver = "sim"`` only: the true robot model file the simulated cell moves
        (``[robot] truth``, resolved against the cell file's folder), or None: the
        simulated robot is the model itself."""

    @property
    def artifact_path(self) -> pathlib.Path:
        """The artifact file (``[artifact] file``), resolved against the cell file's
        folder."""

    @property
    def table_z_mm(self) -> float:
        """Height of the table top in the world frame, mm: robot parts must stay above
        it."""

    @property
    def clearance_mm(self) -> float:
        """The distance every collision check keeps in addition to the shapes, mm."""

    @property
    def boxes(self) -> list[dict[str, Any]]:
        """The collision boxes (axis-aligned, world frame, e.g. riser blocks): dicts
        ``{"name": str, "min_mm": [x, y, z], "max_mm": [x, y, z]}``, mm."""

    @property
    def capsules(self) -> list[dict[str, Any]]:
        """The collision capsules (the points within ``radius_mm`` of a segment): dicts
        ``{"name": str, "frame": int, "from_mm": [x, y, z], "to_mm": [x, y, z],
        "radius_mm": float}``, mm, in frame -1 (the world: cell parts such as ball
        stems), 0 (robot base), 1..6 (link frames) or 7 (the probe, in F6)."""

    @property
    def tracker(self) -> dict[str, Any] | None:
        """The laser tracker of the validation step (the ``[tracker]`` section), or None:
        ``{"xyz_mm": [x, y, z], "smr_direction_tool": [x, y, z],
        "acceptance_half_angle_deg": float, "nests_xyz_mm": [[x, y, z], ...] or None}``,
        world frame, mm and degrees."""

    def load_robot(self) -> Robot:
        """Read the cell's robot model (:attr:`robot_model_path`).

        :raises TricalIOError: the file cannot be read.
        :raises ModelError: its content is malformed or invalid.
        """

    def load_artifact(self) -> Artifact:
        """Read the cell's artifact (:attr:`artifact_path`).

        :raises TricalIOError: the file cannot be read.
        :raises ModelError: its content is malformed or invalid.
        """

@final
class Plan:
    """A probe-pose plan, the content of ``plan.json`` (docs/formats.md): the poses
    ``trical measure`` runs, in execution order, how the pool was filtered, and the
    observability of the chosen set. Joint values in degrees. Immutable; plans compare
    equal when every field is equal. Create one with :func:`plan` or :meth:`from_json`.
    """

    @staticmethod
    def from_json(path: _Path) -> Plan:
        """Read a plan file (``plan.json``, as :meth:`write` and ``trical plan`` write it).

        :param path: the file (str or path-like).
        :raises TricalIOError: the file cannot be read (the message names the path).
        :raises MeasurementError: it is not a plan file or holds a non-finite joint value
            (the message names the file and the line).
        """

    def to_json(self) -> str:
        """The plan as JSON text (the ``plan.json`` format: ``robot``, ``pool_size``,
        ``rejected``, ``observability``, ``travel_s``, ``poses`` with ``ball``,
        ``probe_deg``, ``approach_deg``)."""

    def write(self, path: _Path) -> None:
        """Write the plan as ``plan.json``, whole or not at all (temporary file, then
        rename).

        :raises TricalIOError: the file cannot be written (the message names the path).
        """

    @property
    def robot(self) -> str:
        """The name of the robot model the plan was made for."""

    @property
    def ball(self) -> _Int64Array:
        """The ball id of each pose, shape (N,), int64."""

    @property
    def probe_deg(self) -> _Float64Array:
        """The probe poses: joints putting the nominal TCP on the ball centre, degrees,
        shape (N, 6)."""

    @property
    def approach_deg(self) -> _Float64Array:
        """The approach poses: the probe orientation backed off along the approach axis
        (the TCP frame's diagonal (1, 1, 1)/√3) by the plan's ``clearance_mm``,
        degrees, shape (N, 6)."""

    @property
    def pool_size(self) -> int:
        """The number of candidate poses that passed every check."""

    @property
    def rejected(self) -> dict[str, int]:
        """The candidates dropped, by reason: ``{"joint_limits", "collision",
        "singular", "contact", "unreachable"}`` → count."""

    @property
    def observability(self) -> dict[str, float] | None:
        """O1…O5 of the chosen set, ``{"O1": …, …, "O5": …}``, the Jacobian's columns
        scaled by their RMS over the whole pool (the scaling DETMAX compared subsets
        with; :func:`observability` of :attr:`probe_deg` scales by these poses only and
        so differs slightly). None for a plan file from another tool, which need carry
        only ``poses``."""

    @property
    def travel_s(self) -> float:
        """Estimated travel time through the probe poses in order at full axis speed, s."""

    @property
    def cell_time_s(self) -> float | None:
        """The estimated time the campaign keeps the cell busy, s (robot motions,
        settling, centring, the operator's placement trips), or None for a plan read
        from a file that has none."""

    def __len__(self) -> int:
        """The number of poses N."""

    def __eq__(self, value: object, /) -> bool:
        """Whether every field (poses, pool counts, observability, travel) is equal."""

    __hash__: ClassVar[None]  # type: ignore[assignment]
    """Plans are not hashable (they compare by value)."""

def plan(
    robot: Robot,
    artifact: Artifact,
    cell: Cell | _Path,
    *,
    per_ball: int = 20,
    pool: int = 4000,
    seed: int = 0,
    starts: int = 4,
    clearance_mm: float = 30.0,
    harmonics: bool = False,
    objective: str = "o1",
    validation_q_deg: npt.ArrayLike | None = None,
    budget_min: float | None = None,
    payloads_kg: Sequence[float] | None = None,
) -> Plan:
    """Plan ``per_ball`` probe poses at every ball of ``artifact`` for the nominal
    ``robot`` (thesis §4.1, §4.4; what ``trical plan`` does), without the GIL.

    ``pool`` probe orientations are sampled over all balls (the TCP frame's diagonal
    within 40° of straight up, a random spin about it), each giving up to 8 IK
    branches; a candidate is kept when it is 5° inside the joint limits, away from the
    wrist, elbow and shoulder singularities, clear of the ball's stem, and neither its
    probe nor its approach pose collides with the cell or the robot itself. DETMAX
    then picks ``per_ball`` poses per ball maximising O1 of the model's ``[identify]``
    parameters, and the poses are ordered for short travel. Deterministic for a seed.

    :param robot: the nominal robot model (IK, collision and Jacobians use it).
    :param artifact: the balls (world frame, mm).
    :param cell: a :class:`Cell` or the path of a cell file; its ``[collision]`` model
        is used (its robot and artifact files are not read).
    :param per_ball: poses per ball.
    :param pool: probe orientations sampled, over all balls.
    :param seed: the random seed of the pool and the DETMAX starts (≥ 0).
    :param starts: DETMAX starts (the first greedy, the others random).
    :param clearance_mm: how far approach poses are backed off the ball along the
        approach axis, mm (not the cell's collision clearance).
    :param harmonics: plan for :func:`identify` with ``harmonics=True``: O1 over the
        model's parameters and every joint's transmission terms (``trical plan
        --harmonics``).
    :param objective: ``"o1"`` (DETMAX, the thesis') or ``"accuracy"``: after O1, the
        poses exchanged to minimise the mean predicted position variance over
        ``validation_q_deg`` (``trical plan --objective accuracy``).
    :param validation_q_deg: (N, 6) joint sets, degrees, where the plan should be
        accurate (e.g. :func:`plan_validation`); required with ``"accuracy"``.
    :param budget_min: instead of ``per_ball`` (then the first guess), as many poses per
        ball as this much cell time holds, minutes: the estimated cell time
        (:attr:`Plan.cell_time_s`) plus two σ of the centring moves (``trical plan
        --budget-min``).
    :param payloads_kg: payloads the probe may carry, kg (e.g. ``[1.3, 6.0]``: TriCal
        without and with its weight disks): every candidate enters the pool once per
        payload and DETMAX chooses each pose's, so compliance is told from geometry;
        each pose's is ``payload_kg`` in :meth:`Plan.to_json` (``trical plan --payloads``).
    :raises ValueError: ``per_ball``, ``pool`` or ``starts`` of 0, a negative or
        non-finite ``clearance_mm``, an unknown ``objective``, ``"accuracy"`` without
        validation poses, a non-finite joint, a ``budget_min`` that is not a positive
        finite time or cannot hold one pose per ball.
    :raises TypeError: ``cell`` is neither a Cell nor a path.
    :raises TricalIOError: the cell file cannot be read.
    :raises ModelError: the cell file is malformed or invalid.
    :raises IdentificationError: a ball has fewer candidate poses than ``per_ball``
        (sample a larger ``pool``), too few poses for the parameters, or the linear
        algebra failed.
    """

def plan_validation(
    robot: Robot,
    cell: Cell | _Path,
    *,
    count: int = 500,
    seed: int = 0,
) -> npt.NDArray[np.float64]:
    """``count`` validation poses for the laser tracker of ``cell`` (thesis §4.1, §5.2;
    what ``trical plan validation`` writes), without the GIL.

    Random joint sets drawn uniformly 5° inside the limits of the nominal ``robot``,
    kept when the SMR on the TCP faces the tracker within the cell's acceptance
    half-angle, the beam from the SMR's surface to the tracker head passes outside every
    robot and probe capsule, and no robot part, probe part or the SMR comes within the
    clearance of the table or the robot itself. The artifact is removed for validation:
    its boxes and stems are not obstacles. Deterministic for a seed.

    :param robot: the nominal robot model.
    :param cell: a :class:`Cell` or the path of a cell file with ``[tracker]`` and
        ``[collision]``.
    :param count: how many poses (1 to 1 000 000; the thesis: 500).
    :param seed: the random seed (≥ 0).
    :returns: the joints, degrees, shape (count, 6), in the order drawn.
    :raises ValueError: ``count`` of 0 or beyond 1 000 000.
    :raises TypeError: ``cell`` is neither a Cell nor a path.
    :raises TricalIOError: the cell file cannot be read.
    :raises ModelError: the cell file is invalid or has no ``[tracker]`` or
        ``[collision]`` section.
    :raises PlanningError: the tracker sees too few poses (the message gives the
        rejections per reason).
    """

def plan_tracker(
    robot: Robot,
    cell: Cell | _Path,
    *,
    count: int = 80,
    pool: int = 4000,
    seed: int = 0,
    starts: int = 4,
) -> dict[str, Any]:
    """The laser-tracker calibration's ``count`` poses (thesis §5.4; what ``trical plan
    tracker`` writes), without the GIL.

    A pool of ``pool`` poses drawn as in :func:`plan_validation` (another random stream
    of the same seed), DETMAX on O1 of the TCP point's Jacobian over the model's
    ``[identify]`` parameters (``starts`` starts), then an order with short travel.

    :returns: ``{"poses_deg": (count, 6) array, "observability": {"O1": ..., "O5": ...},
        "pool_size": int, "rejected": {"limits", "smr_angle", "line_of_sight",
        "collision"} → count}``.
    :raises ValueError: ``count`` or ``pool`` of 0 or beyond 1 000 000, a pool smaller
        than ``count``, ``starts`` of 0.
    :raises TypeError: ``cell`` is neither a Cell nor a path.
    :raises TricalIOError: the cell file cannot be read.
    :raises ModelError: the cell file is invalid or has no ``[tracker]`` or
        ``[collision]`` section.
    :raises PlanningError: the tracker sees too few poses for the pool.
    :raises IdentificationError: too few poses for the parameters.
    """

def observability(
    robot: Robot,
    q_deg: npt.ArrayLike,
    *,
    parameters: Iterable[str] | None = None,
) -> dict[str, float]:
    """The observability indices O1…O5 of the identification Jacobian of ``robot`` at
    the joint sets ``q_deg``.

    The Jacobian holds, for every pose, the derivatives of the TCP position (3 rows)
    with respect to the parameters (one column each), in internal units: mm per mm,
    mm per rad for angles, mm per rad/N·m for compliances (holding torques included).
    Each column is divided by its RMS over the poses, ``‖column‖ / √N``, so that every
    parameter counts alike whatever its unit; the indices are then those of
    :func:`observability_indices` with ``n_poses = N``. With fewer equations than
    parameters (3N < m) some direction is undetermined and every index is 0.

    :param robot: the model the Jacobian is evaluated on.
    :param q_deg: the joint sets, degrees, shape (N, 6).
    :param parameters: parameter names (default: the model's ``[identify]`` list, the
        thesis' 31).
    :returns: ``{"O1": …, "O2": …, "O3": …, "O4": …, "O5": …}`` (dimensionless).
    :raises ValueError: wrong shape, a non-finite value, no poses, no parameters, a
        parameter listed twice.
    :raises ModelError: an unknown parameter name.
    :raises IdentificationError: the SVD failed.
    """

def observability_indices(
    matrix: npt.ArrayLike, n_poses: int | None = None
) -> dict[str, float]:
    """The observability indices of a matrix (an identification Jacobian: 3 rows per
    pose, one column per parameter), from its singular values σ1 ≥ … ≥ σm; no scaling
    is applied (scale the columns first for a unit-free comparison):

    * O1 = (σ1⋯σm)^(1/m) / √n (Borm and Meng),
    * O2 = σmin / σmax (inverse condition number, Driels and Pathre),
    * O3 = σmin (Nahvi et al.),
    * O4 = σmin² / σmax (noise amplification index, Nahvi and Hollerbach),
    * O5 = 1 / Σ 1/σi (Sun and Hollerbach).

    A matrix with fewer rows than columns has σmin = 0: every index is 0.

    :param matrix: shape (rows, m), finite.
    :param n_poses: the n of O1 (default ``rows // 3``, at least 1).
    :returns: ``{"O1": …, "O2": …, "O3": …, "O4": …, "O5": …}``, in the matrix's units
        (O1, O3, O5), its units squared over its units (O4), dimensionless (O2).
    :raises ValueError: not 2-D, empty, a non-finite value, ``n_poses`` < 1.
    :raises IdentificationError: the SVD failed.
    """

_Prediction: TypeAlias = dict[str, Any]
"""``{"mean_mm", "max_mm", "std_mm", "rms_mm", "predicted_rms_mm", "band": {"mean_lo",
"mean_hi", "max_lo", "max_hi"}, "n_validation", "n_design", "parameter_std": [{"name",
"unit", "std"}], "sigma_measurement_mm", "sigma_unmodelled_mm", "sigma_floor_mm", "draws",
"seed", "method"}`` of :func:`predict_accuracy` (mm; docs/prediction.md)."""

def predict_plan(
    robot: Robot,
    plan: Plan,
    artifact: Artifact,
    *,
    errors: str | os.PathLike[str] | None = None,
    validation_q_deg: npt.ArrayLike | None = None,
    tracker_xyz_mm: tuple[float, float, float] | Sequence[float] | None = None,
    seed: int = 0,
) -> _Prediction:
    """Predict the accuracy ``plan`` will give before the robot moves, from an error model
    (what ``trical plan`` prints; docs/prediction.md): the error model's equivalent noise
    (instruments, the unmodelled errors as the design aliases them, the floor at the
    validation poses, over 16 seeded realisations) propagated to the TCP.

    :param robot: the nominal model the plan was made on.
    :param plan: the plan.
    :param artifact: the artifact of the plan's balls.
    :param errors: path of an error model TOML (docs/formats.md); default the shipped
        thesis cell's (fitted on a KR6 R700 sixx).
    :param validation_q_deg: validation joint sets, shape (N, 6), degrees; default the
        plan's own poses.
    :param tracker_xyz_mm: the validation tracker's head (world frame, mm), to add its
        noise to the floor.
    :param seed: seed of the realisations and draws.
    :returns: the dict of :func:`predict_accuracy` plus ``"noise"`` (``{"ball_mm",
        "tracker_mm", "design_mm", "floor_mm", "realisations"}``) and ``"pool"``
        (``"plan"`` or ``"validation"``).
    :raises TricalIOError: the error model file cannot be read.
    :raises ModelError: the error model is invalid.
    :raises ValueError: bad validation poses.
    :raises IdentificationError: the plan leaves parameters undetermined.
    """

def predict_accuracy(
    robot: Robot,
    design: Measurements | Points | Plan,
    validation_q_deg: npt.ArrayLike,
    sigma_measurement_mm: float,
    sigma_unmodelled_mm: float = 0.0,
    *,
    sigma_floor_mm: float | None = None,
    artifact: Artifact | None = None,
    parameters: Iterable[str] | None = None,
    draws: int = 400,
    seed: int = 0,
) -> _Prediction:
    """Predict the accuracy a calibration of ``robot`` from the poses of ``design`` will
    reach on the validation joint sets ``validation_q_deg``: the covariance of the
    identified parameters (every coordinate of every design row with σ_eq² =
    ``sigma_measurement_mm``² + ``sigma_unmodelled_mm``²) propagated to the TCP, plus the
    unmodelled error at each validation pose; Monte Carlo medians and the 5–95 % band
    over ``draws`` seeded draws. Runs without the GIL.

    :param robot: the model the identification is linearised at (the nominal one before
        measuring).
    :param design: ball measurements (with ``artifact``), tracker points, or a plan (its
        probe poses at the balls of ``artifact``).
    :param validation_q_deg: (N, 6) joint sets, degrees.
    :param sigma_measurement_mm: σ per coordinate of a design row from the instruments
        and the repeatability, mm.
    :param sigma_unmodelled_mm: the errors the model cannot represent, as an equivalent
        noise per coordinate at the TCP, mm (also added at every validation pose unless
        ``sigma_floor_mm`` is given).
    :param sigma_floor_mm: σ per coordinate of the error left at each validation pose
        (what no parameter set removes, and the validation instrument's noise), mm.
    :param artifact: the artifact of a ball design.
    :param parameters: names (default: the model's ``[identify]`` list).
    :param draws: Monte Carlo draws, 10..100000.
    :param seed: seed of the draws (the result is deterministic for a seed).
    :raises ValueError: a σ that is not a finite number ≥ 0, ``draws`` out of range, no
        validation pose, bad shapes, a non-finite joint.
    :raises TypeError: a design of another type, a ball design without ``artifact``.
    :raises IdentificationError: the design leaves parameters undetermined (named) or
        has too few poses.
    """

_ErrorStats: TypeAlias = dict[str, float]
"""``{"n", "mean", "max", "std", "rms"}`` of position errors, mm (``n`` is an int)."""

@final
class Validation:
    """The result of :func:`validate`. Immutable; lengths in mm."""

    @property
    def errors_mm(self) -> _Float64Array:
        """The position error of each point on the validated robot, mm, shape (N,)."""
    @property
    def stats(self) -> _ErrorStats:
        """``{"n", "mean", "max", "std", "rms"}`` of :attr:`errors_mm`, mm (``std``: divisor
        n − 1)."""
    @property
    def nominal_errors_mm(self) -> _Float64Array | None:
        """The errors of the same points on the ``nominal`` robot, mm, or None."""
    @property
    def nominal_stats(self) -> _ErrorStats | None:
        """Statistics of :attr:`nominal_errors_mm`, or None."""
    @property
    def registration(self) -> dict[str, Any] | None:
        """With ``nests``: ``{"transform": (4, 4) tracker → world, "residuals_mm": (K,),
        "residual": stats}``; else None."""
    @property
    def iso9283(self) -> list[dict[str, Any]]:
        """ISO 9283 AP/RP of the repeated poses (see :func:`iso9283`)."""
    @property
    def points(self) -> Points:
        """The points compared, in the world frame (registered if ``nests`` were given)."""

def validate(
    robot: Robot,
    points: Points,
    *,
    nominal: Robot | None = None,
    nests: _Path | tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
) -> Validation:
    """Validate ``robot`` (typically the calibrated model) on independent 3-D points
    (laser tracker): the position error of every point (FK with compliance, mm), its
    statistics and ISO 9283 AP/RP of repeated poses; the same computation as
    ``trical validate``. Runs FK without the GIL.

    :param robot: the model to validate.
    :param points: the measured points (joints in degrees, positions in mm).
    :param nominal: a second model (the nominal one) whose errors on the same points are
        reported alongside.
    :param nests: the points are in the tracker's frame: register them into the world
        frame first by the best-fit rigid transform of these nests — the path of a nests
        CSV (``x_world,y_world,z_world,x_tracker,y_tracker,z_tracker``, mm) or a tuple
        ``(world_xyz_mm, tracker_xyz_mm)`` of (K, 3) arrays.
    :raises MeasurementError: unusable nests (fewer than 3, collinear, a bad CSV row).
    :raises ValueError: no points, bad shapes.
    """

def position_errors(robot: Robot, points: Points) -> _Float64Array:
    """``|FK(q) − xyz|`` of every point on ``robot`` (compliance applied), mm, shape (N,).
    Runs without the GIL."""

def error_stats(errors_mm: npt.ArrayLike) -> _ErrorStats:
    """``{"n", "mean", "max", "std", "rms"}`` of position errors (1-D, mm); ``std`` is the
    sample standard deviation (divisor n − 1, 0 for n < 2); empty input: n = 0 and zeros.

    :raises ValueError: not 1-D or a non-finite value.
    """

def register(
    world_xyz_mm: npt.ArrayLike, tracker_xyz_mm: npt.ArrayLike
) -> tuple[_Float64Array, _Float64Array]:
    """Rigid registration of an instrument's frame onto the world frame from points
    measured in both (≥ 3, not collinear), least squares (SVD of the cross-covariance,
    det +1).

    :param world_xyz_mm: (N, 3) positions in the world frame, mm.
    :param tracker_xyz_mm: (N, 3) the same points in the instrument's frame, mm.
    :returns: ``(T, residuals_mm)``: T (4, 4, mm) with ``world ≈ T · tracker`` and the
        residual distance of each point after the fit, mm, shape (N,).
    :raises MeasurementError: the points do not fix a transform (fewer than 3, collinear).
    :raises ValueError: bad shapes, non-finite values.
    """

def transform_points(points: Points, transform: npt.ArrayLike) -> Points:
    """The points with every measured position mapped through ``transform`` ((4, 4)
    homogeneous matrix or ``[x, y, z, alpha, beta, gamma]``, mm and degrees); joints
    unchanged.

    :raises ValueError: not a rigid transform.
    """

def iso9283(robot: Robot, points: Points) -> list[dict[str, Any]]:
    """ISO 9283 pose accuracy and repeatability of every pose measured more than once in
    ``points`` (joint sets equal within 1e-9 rad): dicts ``{"q_deg": (6,), "n": int,
    "commanded_mm": (3,), "mean_mm": (3,), "ap_mm": float, "rp_mm": float}`` with
    AP = |mean attained − commanded| (commanded = ``robot``'s FK) and
    RP = mean(l) + 3·S_l. Empty if no pose repeats."""

def compensate(
    nominal: Robot,
    calibrated: Robot,
    targets: npt.ArrayLike,
    *,
    reference_deg: npt.ArrayLike | None = None,
    on_unreachable: str = "raise",
) -> tuple[_Float64Array, _Float64Array]:
    """Fake targets for a controller that runs ``nominal`` so that the real robot
    (``calibrated``) lands on each desired world TCP pose: ``q = IK_calibrated(target)``,
    fake = ``FK_nominal(q)``; the calibrated solution with the configuration of the
    nominal IK of the target (or of ``reference_deg``), nearest to it. Runs without the
    GIL.

    :param targets: (N, 4, 4) world → TCP matrices (mm) or (N, 6) rows ``[x, y, z, alpha,
        beta, gamma]`` (mm, ZYX degrees), or one pose.
    :param reference_deg: (N, 6) reference joints, degrees (e.g. the taught joints).
    :param on_unreachable: ``"raise"`` (default) or ``"nan"`` (NaN rows instead).
    :returns: ``(fake, q_deg)``: fake poses (N, 4, 4), mm, and calibrated joints (N, 6),
        degrees.
    :raises KinematicsError: a target the calibrated robot cannot reach (the message
        names the first one).
    :raises ValueError: bad shapes, non-finite values, a non-rigid pose.
    """

def compensate_joints(
    nominal: Robot, calibrated: Robot, q_deg: npt.ArrayLike, *, on_unreachable: str = "raise"
) -> _Float64Array:
    """Fake joint targets: ``IK_calibrated(FK_nominal(q))`` nearest ``q``.

    :param q_deg: (N, 6) joint targets, degrees.
    :returns: (N, 6) fake joint targets, degrees.
    :raises KinematicsError: as :func:`compensate`.
    """

def compensate_krl(
    nominal: Robot, calibrated: Robot, text: str
) -> tuple[str, list[dict[str, Any]]]:
    """Compensate a KRL program text (``.src``/``.dat``): E6POS/POS literals (X Y Z A B C
    relative to the nominal base F0, ``$TOOL`` = the model's tool) get their fake targets,
    E6AXIS/AXIS literals their fake joints; every other character is kept. The rewrite of
    ``trical compensate --krl``.

    :returns: ``(text, report)``: the rewritten text and per literal ``{"line", "name",
        "kind": "pose" | "axis", "old", "new", "error"}``; a literal that cannot be
        compensated is left unchanged with ``error`` set (nothing raises).
    """

@final
class Campaign:
    """What one :meth:`SimCell.measure` run recorded. Immutable."""

    @property
    def measurements(self) -> Measurements:
        """Every measurement in ``measurements.csv`` (with resume, earlier runs' too)."""
    @property
    def measured(self) -> int:
        """Poses measured in this run."""
    @property
    def skipped(self) -> int:
        """Poses skipped because an earlier run recorded them."""
    @property
    def centering_moves(self) -> int:
        """Centring moves in this run."""
    @property
    def csv(self) -> pathlib.Path:
        """The measurements file."""
    @property
    def mcap(self) -> pathlib.Path:
        """The session trace (MCAP)."""
    @property
    def motion_s(self) -> float | None:
        """Simulated motion time of the in-process cell so far, s (None when served)."""

@final
class SimCell:
    """The simulated TriCal cell: a true robot carrying the probe, the balls of an
    artifact, motion and reading noise, optional unmodelled cyclic joint errors. A
    context manager; :meth:`measure` runs a plan as ``trical measure`` does.

    ``serve=True`` (unix) runs it on the real protocols: a virtual KUKA controller at
    :attr:`address` (KUKAVARPROXY on 127.0.0.1) and three virtual Sylvac indicators on the
    pseudo-terminals :attr:`indicator_ports`, so outside clients can talk to it; measure
    then goes through them too.
    """

    def __new__(
        cls,
        truth: Robot,
        artifact: Artifact,
        *,
        seed: int = 1,
        home_deg: npt.ArrayLike | None = None,
        unmodelled_deg: float = 0.0,
        encoder_noise_deg: float = 1e-3,
        serve: bool = False,
        port: int = 0,
        time_scale: float = 100.0,
    ) -> SimCell:
        """Start a simulated cell.

        :param truth: the true robot the cell moves.
        :param artifact: the balls.
        :param seed: motion and reading noise.
        :param home_deg: the starting joints, 6 values, degrees (default [0, -90, 90, 0,
            45, 0]).
        :param unmodelled_deg: cyclic joint errors up to this many degrees (in process
            only; 0 = none).
        :param encoder_noise_deg: σ of the encoders' error after each motion, degrees
            (the repeatability: 1e-3 ≈ 0.03 mm RP; in process only; 0 = exact joints).
        :param serve: run on the real protocols (unix only).
        :param port: the served controller's port on 127.0.0.1 (0: any free one).
        :param time_scale: how much faster than real time the served cell moves.
        :raises ValueError: bad arguments.
        :raises DeviceError: the served cell could not start.
        :raises TricalError: ``serve=True`` on a platform without pseudo-terminals.
        """
    @staticmethod
    def from_cell(
        cell: Cell | _Path,
        *,
        seed: int = 1,
        home_deg: npt.ArrayLike | None = None,
        unmodelled_deg: float = 0.0,
        encoder_noise_deg: float = 1e-3,
        serve: bool = False,
        port: int = 0,
        time_scale: float = 100.0,
    ) -> SimCell:
        """A simulated cell from a cell file with ``driver = "sim"``: its ``[robot] truth``
        model (or ``model``), its artifact, its ``[centering]`` settings.

        :raises ValueError: the cell's driver is not ``"sim"``.
        :raises TricalIOError: a file cannot be read.
        :raises ModelError: a model or artifact file is invalid.
        """
    def __enter__(self) -> SimCell: ...
    def __exit__(self, *_exc: object) -> bool: ...
    def close(self) -> None:
        """Stop the cell (controller, indicators, ports); safe to call twice."""
    def inject_faults(
        self, *, drop_after_calls: int | None = None, flaky_probe_every: int | None = None
    ) -> None:
        """In-process cell: after ``drop_after_calls`` more device calls every call fails
        like a pulled cable; every ``flaky_probe_every``-th probe read returns an
        indicator error; None clears a fault.

        :raises TricalError: a served or closed cell.
        """
    @property
    def is_open(self) -> bool:
        """True until :meth:`close` (or the end of the ``with`` block)."""
    @property
    def served(self) -> bool:
        """True if the cell runs on the real protocols."""
    @property
    def address(self) -> str | None:
        """The served controller's ``"127.0.0.1:port"``, or None in process."""
    @property
    def indicator_ports(self) -> list[str]:
        """The served indicators' pseudo-terminal paths (4800 baud 7E2), or []."""
    @property
    def truth(self) -> Robot:
        """The true robot the cell moves."""
    @property
    def seed(self) -> int:
        """The seed of the motion and reading noise."""
    def actual_tcp(self) -> _Float64Array:
        """The true robot's actual TCP now, (4, 4), mm.

        :raises TricalError: the cell is closed.
        """
    def measure(
        self,
        plan: Plan | _Path,
        out: _Path,
        *,
        resume: bool = False,
        tolerance_um: float | None = None,
        max_step_mm: float | None = None,
        max_iterations: int | None = None,
        accept_below_mm: float | None = None,
        progress: Callable[[int, int, int, float], object] | None = None,
        live: str | None = None,
    ) -> Campaign:
        """Run ``plan`` on the cell — approach, probe, centre, record, retract — writing
        ``out/measurements.csv`` (synced after each pose) and ``out/session.mcap``, as
        ``trical measure`` does. Runs without the GIL.

        :param plan: a Plan or the path of a plan.json.
        :param out: the output folder.
        :param resume: continue a campaign in ``out``, skipping recorded poses.
        :param tolerance_um: centring tolerance, µm (default: the cell's, 3).
        :param max_step_mm: largest centring move, mm (default 1).
        :param max_iterations: centring moves before giving up (default 20).
        :param accept_below_mm: accept-residual mode: stop centring once every |reading|
            is below this, mm.
        :param progress: called ``(done, total, iteration, residual_mm)`` after each
            centring step; an exception it raises stops the campaign cleanly and is
            re-raised. Ctrl-C stops cleanly after the current motion.
        :param live: serve the campaign live to Foxglove on this ``"IP:PORT"`` (loopback
            only; port 0 picks a free one): the trace's channels, the robot's frames on
            ``/tf``, the artifact on ``/scene``, ``/progress``. It only publishes.
        :raises ValueError: ``live`` is not a loopback ``IP:PORT``.
        :raises DeviceError: a device failed or centring gave up (poses before it are on
            disk; run again with ``resume=True``).
        :raises TricalIOError: the files cannot be written.
        :raises TricalError: the cell is closed.
        """
