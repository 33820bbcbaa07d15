"""Type stubs of ``trical._trical``, the native module of the ``trical`` package.

Units everywhere: millimetres (lengths, positions), degrees (joint values, angles),
N·m (torques), degrees per N·m (compliances). The Rust core works in radians inside; the
conversion happens at this boundary.
"""

import os
from collections.abc import Callable, Mapping

import numpy as np
import numpy.typing as npt
from typing import final

from typing_extensions import TypeAlias

__all__ = [
    "__version__",
    "PARAMETER_NAMES",
    "Robot",
    "TricalError",
    "ModelError",
    "KinematicsError",
    "TricalIOError",
]

_Float64Array: TypeAlias = npt.NDArray[np.float64]
_Path: TypeAlias = str | os.PathLike[str]

__version__: str
"""The version of the native module (the workspace's crate version)."""

PARAMETER_NAMES: tuple[str, ...]
"""The 48 parameter names in vector order (see :meth:`Robot.parameters`)."""

class TricalError(Exception):
    """Base class of every error trical raises (besides ValueError for bad arguments)."""

class ModelError(TricalError):
    """The robot model is malformed or invalid, or a parameter name is unknown."""

class KinematicsError(TricalError):
    """Inverse kinematics failed: target unreachable or singular, every solution outside
    the joint limits, no convergence, or the model is not of the analytic family."""

class TricalIOError(TricalError):
    """A file could not be read or written; the message names the path."""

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

    def fk_many(self, q_deg: npt.ArrayLike) -> _Float64Array:
        """Forward kinematics of many joint vectors, compliance applied; runs without the GIL.

        :param q_deg: joint values, degrees, shape (N, 6).
        :returns: world → TCP transforms, shape (N, 4, 4), translations in mm.
        :raises ValueError: wrong shape or a non-finite value.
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

    def holding_torques_many(self, q_deg: npt.ArrayLike) -> _Float64Array:
        """Holding torques of many joint vectors; runs without the GIL.

        :param q_deg: joint values, degrees, shape (N, 6).
        :returns: torques in N·m, shape (N, 6).
        :raises ValueError: wrong shape or a non-finite value.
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
            "elbow": "up" | "down", "wrist": "noflip" | "flip"}``.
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
        """All 48 parameters by stable name, in vector order (``alpha0, a0, beta0,
        theta1, d1, c1, …, base_x … base_gamma, tool_x … tool_gamma``), in their units:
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
