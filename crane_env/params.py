"""Parameters of the slewing mechanism (spec §2) and its drives (spec §3).

:class:`CraneParams` is the single source of truth for every physical constant of
the project. All quantities are reduced to the slewing axis and given in SI units.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

#: Fields that must be strictly positive (masses, lengths, inertias, stiffness,
#: outreach, time constants, motor constants).
_POSITIVE = (
    "m",
    "m1",
    "J0",
    "J",
    "l",
    "l1",
    "rho",
    "g",
    "c",
    "u",
    "omega0",
    "omega_n",
    "Mk",
    "sk",
    "Omega",
    "tau_M",
    "M_max",
)
#: Fields that must be non-negative (damping, resisting torque).
_NON_NEGATIVE = ("b", "b1", "b2", "M0")


@dataclass(frozen=True)
class CraneParams:
    """Physical parameters of the jib crane's slewing mechanism (spec §2-3).

    Defaults are the reference paper's values; ``c``, ``Mk``, ``sk`` and ``Omega`` are
    not given in the paper and were calibrated so that the direct-on-line start
    reproduces its figures (spec §2). Instances are immutable; use
    :meth:`replace` to derive a variant (validated again).

    Raises:
        ValueError: naming the field, if a value is NaN or infinite, if a mass, length,
            inertia, stiffness, outreach or time constant is not positive, if a damping
            coefficient or ``M0`` is negative, or if ``M0`` is not below ``Mk`` and
            ``M_max`` (the drive could not hold the load).
    """

    m: float = 2000.0
    """Payload mass [kg]."""
    m1: float = 500.0
    """Gripper mass [kg]."""
    J0: float = 557740.0
    """Moment of inertia of the drive links, reduced to the slewing axis [kg m^2]."""
    J: float = 1551700.0
    """Moment of inertia of the crane's rotating part [kg m^2]."""
    l: float = 5.0
    """Payload rope length (gripper to payload) [m]."""
    l1: float = 10.0
    """Gripper rope length (jib head to gripper) [m]."""
    rho: float = 25.0
    """Outreach: radius of the jib head about the slewing axis [m]."""
    g: float = 9.81
    """Gravitational acceleration [m/s^2]."""
    M0: float = 25750.0
    """Constant resisting torque, reduced [N m]."""
    b: float = 0.0
    """Damping of the payload rope's swing (Rayleigh function, eq. 4) [N m s/rad]."""
    b1: float = 0.0
    """Damping of the gripper rope's swing (eq. 4) [N m s/rad]."""
    b2: float = 0.0
    """Damping of the transmission (eq. 4) [N m s/rad]."""
    c: float = 1.0e7
    """Torsional stiffness of transmission and structure, reduced [N m/rad] (calibrated)."""
    u: float = 1083.6
    """Gear ratio motor to slewing axis [-] (informative; all values are reduced)."""
    omega0: float = 0.0966
    """Synchronous speed of the induction motor, reduced [rad/s]."""
    omega_n: float = 0.0892
    """Rated speed of the induction motor, reduced [rad/s] (informative)."""
    Mk: float = 1.9e5
    """Critical (breakdown) torque of the induction motor, reduced [N m] (calibrated)."""
    sk: float = 0.29
    """Critical slip of the induction motor [-] (calibrated)."""
    Omega: float = 2.0 * math.pi * 50.0
    """Angular frequency of the supply [rad/s]."""
    tau_M: float = 0.02
    """Time constant of the torque-controlled drive's current loop [s] (spec §3)."""
    M_max: float = 1.9e5
    """Torque limit of the torque-controlled drive [N m] (spec §3: equal to Mk)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"CraneParams.{f.name} must be a real number, got {value!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"CraneParams.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, value)
        for name in _POSITIVE:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"CraneParams.{name} must be positive, got {getattr(self, name)!r}")
        for name in _NON_NEGATIVE:
            if getattr(self, name) < 0.0:
                raise ValueError(f"CraneParams.{name} must be non-negative, got {getattr(self, name)!r}")
        if self.M0 >= self.Mk:
            raise ValueError(
                f"CraneParams.M0 ({self.M0}) must be below Mk ({self.Mk}): the motor cannot carry the load"
            )
        if self.M0 >= self.M_max:
            raise ValueError(
                f"CraneParams.M0 ({self.M0}) must be below M_max ({self.M_max}): "
                "the drive cannot hold the load"
            )
        try:  # eq. 16's coefficients: finite (a length of 1e200 m overflows rho^2)
            derived = {
                "k1": self.k1,
                "k2": self.k2,
                "J_total": self.J0 + self.J + (self.m1 + self.m) * self.rho**2,
            }
        except OverflowError:
            derived = {"rho**2": math.inf}
        bad = [name for name, v in derived.items() if not math.isfinite(v)]
        if bad:
            raise ValueError(
                f"CraneParams give no finite model: {', '.join(bad)} overflow "
                f"(m={self.m:g}, m1={self.m1:g}, l={self.l:g}, l1={self.l1:g}, rho={self.rho:g})"
            )

    # ------------------------------------------------------------------ derived
    def replace(self, **changes: float) -> CraneParams:
        """Return a copy with ``changes`` applied (unknown names raise ``ValueError``)."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ValueError(f"unknown CraneParams field(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return dataclasses.asdict(self)

    @property
    def k1(self) -> float:
        """Gripper-rope stiffness reduced to the slewing axis, ``(m1+m) g rho^2 / l1`` [N m/rad] (spec §1)."""
        return (self.m1 + self.m) * self.g * self.rho**2 / self.l1

    @property
    def k2(self) -> float:
        """Payload-rope stiffness reduced to the slewing axis, ``m g rho^2 / l`` [N m/rad] (spec §1)."""
        return self.m * self.g * self.rho**2 / self.l

    @property
    def b1_red(self) -> float:
        """Gripper-rope damping reduced to the slewing axis, ``b1 rho^2 / l1^2`` [N m s/rad] (eq. 16)."""
        return self.b1 * self.rho**2 / self.l1**2

    @property
    def b_red(self) -> float:
        """Payload-rope damping reduced to the slewing axis, ``b rho^2 / l^2`` [N m s/rad] (eq. 16)."""
        return self.b * self.rho**2 / self.l**2

    @property
    def slip_star(self) -> float:
        """Steady-state slip under the load ``M0``: the small root of Kloss's formula = M0 (spec §3).

        ``2 Mk s sk / (s^2 + sk^2) = M0``  <=>  ``M0 s^2 - 2 Mk sk s + M0 sk^2 = 0``.
        """
        return self.sk * (self.Mk - math.sqrt(self.Mk**2 - self.M0**2)) / self.M0 if self.M0 > 0 else 0.0

    @property
    def omega_star(self) -> float:
        """Target speed of every start-up, ``omega0 (1 - s*)`` [rad/s] (spec §3)."""
        return self.omega0 * (1.0 - self.slip_star)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inertia, damping and stiffness matrices ``(Mq, Bq, Kq)`` of eq. 16 in matrix form (spec §1)."""
        Mq = np.diag([self.J0, self.J, self.m1 * self.rho**2, self.m * self.rho**2])
        Kq = _chain_matrix(self.c, self.k1, self.k2)
        Bq = _chain_matrix(self.b2, self.b1_red, self.b_red)
        return Mq, Bq, Kq

    @cached_property
    def natural_frequencies(self) -> np.ndarray:
        """Undamped linear natural frequencies [rad/s], ascending, drive torque held constant (spec §2).

        Square roots of the generalised eigenvalues of ``Kq v = w^2 Mq v``; the first is
        the rigid-body mode (0).
        """
        from scipy.linalg import eigh

        Mq, _, Kq = self.matrices()
        w2 = eigh(Kq, Mq, eigvals_only=True)
        return np.sqrt(np.clip(w2, 0.0, None))


def _chain_matrix(a: float, b: float, c: float) -> np.ndarray:
    """The chain pattern shared by ``Kq`` and ``Bq`` (spec §1) for link constants a, b, c."""
    return np.array(
        [
            [a, -a, 0.0, 0.0],
            [-a, a + b, -b, 0.0],
            [0.0, -b, b + c, -c],
            [0.0, 0.0, -c, c],
        ]
    )


DEFAULT_PARAMS = CraneParams()
