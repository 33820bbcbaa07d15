"""trical: TriCal robot calibration.

A six-axis robot is described by an MDH+β model (``data/robots/*.toml``): six rows
``T = Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d)`` with ``theta = q + theta_offset +
compliance * tau``, a base frame (world -> F0) and a tool frame (F6 -> TCP), link masses
and a payload for the gravity model. :class:`Robot` loads such a model and computes

* forward kinematics with joint compliance (:meth:`Robot.fk`, :meth:`Robot.fk_many`),
* static holding torques (:meth:`Robot.holding_torques`),
* inverse kinematics, analytic or numerical (:meth:`Robot.ik`),
* the 48-parameter vector by stable name (:meth:`Robot.parameters`).

Units: millimetres and degrees in every argument and result, N·m for torques, degrees per
N·m for compliances. Errors are :class:`TricalError` subclasses (:class:`ModelError`,
:class:`KinematicsError`, :class:`TricalIOError`); malformed arguments (wrong shapes,
NaN) raise :class:`ValueError`.

>>> import trical
>>> robot = trical.Robot.from_toml("data/robots/kr6-r700-sixx.toml")  # doctest: +SKIP
>>> robot.fk([0, -90, 90, 0, 45, 0])[:3, 3]  # doctest: +SKIP
"""

from ._trical import (
    PARAMETER_NAMES,
    KinematicsError,
    ModelError,
    Robot,
    TricalError,
    TricalIOError,
    __version__,
)

__all__ = [
    "PARAMETER_NAMES",
    "KinematicsError",
    "ModelError",
    "Robot",
    "TricalError",
    "TricalIOError",
    "__version__",
]
