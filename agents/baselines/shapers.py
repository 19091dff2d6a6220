"""Input-shaped speed reference + speed controller: the ``zv``, ``zvd`` and ``ei`` baselines.

Design (for the *design* parameters, nominal by default):

1. a motor-speed PI controller with feedforward of ``M0`` and of the reference acceleration's
   inertia torque ``J_tot a_ref`` produces ``M_cmd`` (clipped to ``M_max``, anti-windup by
   conditional integration);
2. an eigen-analysis of that closed loop (the plant's 50 ms map plus the PI) gives the
   frequency and damping of the two pendulum modes -- the slow (payload) mode and the
   gripper mode, 1.080 and 3.761 rad/s with the torque held at the defaults, shifted and
   damped a little by the speed loop;
3. a shaper (ZV, ZVD or EI, Singer & Seering 1990, Singhose et al. 1994) for each mode,
   convolved, shapes the task's rate-limited speed reference (:func:`speed_ramps`): a ramp from 0
   to ``omega*`` (the start-up), from ``omega*`` down to 0 (the stop), or the move's trapezoid
   0 -> ``omega*`` -> 0 of area ``theta``. The motor-speed PI's integral makes the motor angle follow
   the reference's angle, and at rest ``alpha - beta = M0/c`` as at the start, so the crane turns by
   the reference's area; the shaped trapezoid (a convex combination of shifted trapezoids) keeps
   its area and never exceeds its peak ``omega*``.

The shaped reference then carries no energy at the two pendulum modes of the closed loop
(the shaper's zeros cancel them), so the start leaves no residual sway on the design plant.

Sensors (spec §9): the loop reads only the motor speed, which it takes off the observation as it
comes, with no estimator: the encoder's 0.2 % noise and the 50 ms delay are small against a
0.5 rad/s speed loop. Measured on the nominal start-up (``evaluate_controller(..., sensors=
"realistic")``, seed 0, against ideal sensors): ``time_to_usable`` ZV 9.72 s (9.42), ZVD 11.62 s
(11.36), EI 13.49 s (13.53); the torque-rate integral grows by 60-70 % (ZV 0.83 against 0.51 MN m),
the residual sway stays below 3 mm.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, fsolve

from crane_env import CraneParams

from ..base import Controller
from .linear import Z_ALPHA_D, discrete_modes, pendulum_share, relative_model, total_inertia
from .tuning import batch_closed_loop

Shaper = tuple[np.ndarray, np.ndarray]  # (amplitudes, times [s])
#: Vibration tolerance of the EI shaper (5 %, the usual choice).
EI_VTOL = 0.05
#: The move's reference peak is lowered (at most this many times) until the design plant's crane
#: keeps ``beta' <= (1 + PEAK_TOL) omega*`` at the control steps: the payload's swing during the
#: shaped transitions pushes the jib past the motor's reference.
PEAK_ITERATIONS = 6
PEAK_TOL = 1e-3


# --------------------------------------------------------------------------- shapers
def _damped(wn: float, zeta: float) -> tuple[float, float]:
    """Half the damped period ``pi/omega_d`` and the per-half-cycle decay
    ``K = exp(-zeta pi/sqrt(1-zeta^2))``."""
    if not (np.isfinite(wn) and wn > 0):
        raise ValueError(f"shaper frequency must be positive, got {wn!r}")
    if not (0.0 <= zeta < 1.0):
        raise ValueError(f"shaper damping ratio must be in [0, 1), got {zeta!r}")
    root = math.sqrt(1.0 - zeta**2)
    return math.pi / (wn * root), math.exp(-zeta * math.pi / root)


def zv_shaper(wn: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration shaper: two impulses half a damped period apart (Singer & Seering)."""
    Td, K = _damped(wn, zeta)
    A = np.array([1.0, K]) / (1.0 + K)
    return A, np.array([0.0, Td])


def zvd_shaper(wn: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration-and-derivative shaper: three impulses, zero slope of the residual in ``omega``."""
    Td, K = _damped(wn, zeta)
    A = np.array([1.0, 2.0 * K, K**2]) / (1.0 + K) ** 2
    return A, np.array([0.0, Td, 2.0 * Td])


def residual_vibration(shaper: Shaper, wn: np.ndarray, zeta: float = 0.0) -> np.ndarray:
    """Residual vibration of a damped mode after the shaper, relative to an unshaped impulse.

    ``V = exp(-zeta wn t_N) |sum_i A_i exp(zeta wn t_i) exp(j wd t_i)|`` (Singer & Seering).
    """
    A, t = shaper
    wn = np.asarray(wn, dtype=np.float64)[..., None]
    wd = wn * math.sqrt(1.0 - zeta**2)
    v = A * np.exp(zeta * wn * (t - t[-1])) * np.exp(1j * wd * t)
    return np.abs(v.sum(axis=-1))


def ei_shaper(wn: float, zeta: float = 0.0, vtol: float = EI_VTOL) -> Shaper:
    """Extra-insensitive shaper: three impulses whose residual is ``vtol`` at ``wn`` (the hump)
    and zero at two frequencies ``wn (1 -+ delta)`` on either side (Singhose, Seering & Singer 1994).

    Undamped, this is the classical ``A = ((1+V)/4, (1-V)/2, (1+V)/4)`` at ``0, T/2, T``;
    with damping it is solved numerically (both zeros, then ``delta`` for the hump).
    """
    if not (0.0 < vtol < 1.0):
        raise ValueError(f"EI vibration tolerance must be in (0, 1), got {vtol!r}")
    Td, _ = _damped(wn, zeta)
    if zeta == 0.0:
        A = np.array([(1 + vtol) / 4, (1 - vtol) / 2, (1 + vtol) / 4])
        return A, np.array([0.0, Td, 2.0 * Td])
    root = math.sqrt(1.0 - zeta**2)

    def zeros_at(delta: float, guess: np.ndarray) -> np.ndarray:
        def eqs(u):
            a1, a2, t2, t3 = u
            A = np.array([a1, a2, 1.0 - a1 - a2])
            t = np.array([0.0, t2, t3])
            out = []
            for w in (wn * (1 - delta), wn * (1 + delta)):
                e = A * np.exp(zeta * w * t)
                out += [np.sum(e * np.cos(w * root * t)), np.sum(e * np.sin(w * root * t))]
            return out

        sol, info, ier, _ = fsolve(eqs, guess, full_output=True, xtol=1e-12)
        if ier != 1:
            raise ValueError(f"EI shaper design failed for wn={wn}, zeta={zeta}: {info}")
        return sol

    guess0 = np.array([0.25, 0.5, Td, 2 * Td])

    def hump(delta: float) -> float:
        a1, a2, t2, t3 = zeros_at(delta, guess0)
        return (
            residual_vibration((np.array([a1, a2, 1 - a1 - a2]), np.array([0.0, t2, t3])), wn, zeta)[()]
            - vtol
        )

    delta = brentq(hump, 0.02, 0.3, xtol=1e-12)
    a1, a2, t2, t3 = zeros_at(delta, guess0)
    return np.array([a1, a2, 1.0 - a1 - a2]), np.array([0.0, t2, t3])


SHAPERS = {"zv": zv_shaper, "zvd": zvd_shaper, "ei": ei_shaper}


def convolve(*shapers: Shaper) -> Shaper:
    """The convolution of impulse sequences (for several modes): products of amplitudes, sums of times."""
    A, t = np.ones(1), np.zeros(1)
    for a, s in shapers:
        A = np.multiply.outer(A, a).ravel()
        t = np.add.outer(t, s).ravel()
    order = np.argsort(t, kind="stable")
    return A[order], t[order]


def shaped_ramp(shaper: Shaper, t: np.ndarray, final: float, accel: float) -> np.ndarray:
    """The shaper applied to a ramp from 0 to ``final`` at slope ``accel``, sampled at ``t``."""
    A, ti = shaper
    tau = np.asarray(t, dtype=np.float64)[..., None] - ti
    return np.sum(A * np.clip(accel * tau, 0.0, final), axis=-1)


Ramp = tuple[float, float, float]  # (start [s], speed change [rad/s], |acceleration| [rad/s^2])


def speed_ramps(start: float, final: float, up: float, down: float, theta: float | None = None) -> list[Ramp]:
    """The unshaped speed reference as rate-limited ramps: from ``start`` to ``final`` [rad/s] at the
    acceleration ``up`` (speeding up) or ``down`` (braking); with ``theta`` [rad], the move's trapezoid
    from rest to rest of area ``theta``: up to ``final`` (the peak, lower when ``theta`` is too short
    for a cruise), cruise, down to 0 (area ``v t_b + v^2/(2 down) - v^2/(2 up)`` for a braking start
    ``t_b``)."""
    if theta is None:
        change = final - start
        return [(0.0, change, up if change > 0 else down)]
    if not (np.isfinite(theta) and theta > 0):
        raise ValueError(f"the move's target angle theta must be positive and finite, got {theta!r}")
    v = min(final, math.sqrt(2.0 * theta / (1.0 / up + 1.0 / down)))
    t_b = (theta - v**2 / (2.0 * down) + v**2 / (2.0 * up)) / v
    return [(0.0, v, up), (t_b, -v, down)]


def shaped_reference(shaper: Shaper, ramps: list[Ramp], t: np.ndarray) -> np.ndarray:
    """The shaped speed reference at ``t``: the sum of the shaped ``ramps`` (from a start speed of 0)."""
    return sum(np.sign(h) * shaped_ramp(shaper, np.asarray(t) - t0, abs(h), a) for t0, h, a in ramps)


# --------------------------------------------------------------------------- speed loop
def pi_closed_loop(p: CraneParams, kp: float, ki: float, dt: float, omega: float | None = None) -> np.ndarray:
    """The closed loop of the plant's control-period map and the discrete motor-speed PI.

    State ``(z - target, I)`` with ``I`` the integral of the speed error; ``M_cmd = M0 + kp e + ki I``,
    ``e = -(alpha' - omega)`` for a constant reference. Returns the ``(9, 9)`` transition.
    """
    m = relative_model(p, omega, dt)
    c = np.zeros(8)
    c[Z_ALPHA_D] = 1.0
    A = np.zeros((9, 9))
    A[:8, :8] = m.F - kp * np.outer(m.g, c)
    A[:8, 8] = ki * m.g
    A[8, :8] = -dt * c
    A[8, 8] = 1.0
    return A


def pendulum_modes(p: CraneParams, kp: float, ki: float, dt: float) -> list[tuple[float, float]]:
    """``[(wn, zeta)]`` of the closed loop's two pendulum modes (slow first), from its eigen-analysis.

    The pendulum modes are the two oscillatory modes that store most of their potential energy
    in the ropes (:func:`~agents.baselines.linear.pendulum_share`).
    """
    wn, zeta, vec = discrete_modes(pi_closed_loop(p, kp, ki, dt), dt)
    share = pendulum_share(vec, p)
    pick = np.sort(np.argsort(share)[-2:])
    if np.any(zeta[pick] >= 1.0) or len(pick) < 2:
        raise ValueError("the speed loop leaves fewer than two oscillatory pendulum modes; lower its gains")
    return [(float(wn[i]), float(max(zeta[i], 0.0))) for i in pick]


def pi_law(
    p: CraneParams,
    J_tot: float,
    kp: float,
    ki: float,
    dt: float,
    w_ref: np.ndarray,
    a_ref: np.ndarray,
    alpha_d: np.ndarray,
    integ: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The motor-speed PI with feedforward (:class:`ShapedSpeedController`'s, and manual mode's,
    :mod:`~agents.baselines.manual`): ``M_cmd = M0 + J_tot a_ref + kp (w_ref - alpha') + ki I``, clipped to
    ``M_max``, with anti-windup by conditional integration (``I`` integrates the speed error unless the
    command is saturated and the error pushes it further).

    Returns:
        ``M_cmd`` ``(n,)`` [N m] and the new integral ``I`` ``(n,)``.
    """
    e = w_ref - alpha_d  # motor-speed error
    u = p.M0 + J_tot * a_ref + kp * e + ki * integ
    u_sat = np.clip(u, -p.M_max, p.M_max)
    grow = (u == u_sat) | (np.sign(e) != np.sign(u - u_sat))
    return u_sat, integ + np.where(grow, dt * e, 0.0)


class ShapedSpeedController(Controller):
    """Input-shaped speed reference followed by a motor-speed PI with feedforward (``zv``/``zvd``/``ei``).

    ``M_cmd = M0 + J_tot a_ref + kp (w_ref - alpha') + ki I``, with the shaped reference ``w_ref``
    and its mean acceleration over each control period ``a_ref`` (so the feedforward moves the
    rigid body exactly along the reference), clipped to ``M_max``; ``I`` integrates the speed error
    only while the command is not saturated, or when the error drives it out of saturation.

    The task's reference (:func:`speed_ramps`): the start-up's ramp up, the stop's ramp down, the
    move's trapezoid of area ``theta``. For the move, the payload's swing during the shaped
    transitions pushes the jib past the motor's reference (a ZV 90-degree move with a reference at
    ``omega*`` peaks at 1.087 ``omega*``, measured), so the trapezoid's peak is lowered, keeping its
    area, until the design plant's crane keeps ``beta' <= omega*`` at the control steps
    (:data:`PEAK_ITERATIONS`; the reference peaks of ZV, ZVD, EI at 90 degrees: 0.916, 0.966, 0.982
    ``omega*``).

    Args:
        kind: ``"zv"``, ``"zvd"`` or ``"ei"``.
        bandwidth: speed-loop bandwidth [rad/s]: ``kp = J_tot bandwidth``, ``ki = kp bandwidth / 4``.
        accel_fraction: the unshaped ramp's acceleration as a fraction of
            ``(M_max - M0)/J_tot`` (speeding up; ``(M_max + M0)/J_tot`` braking: headroom for the feedback).
    """

    n_memory = 1
    tasks = ("start", "stop", "move")

    def __init__(
        self,
        kind: str = "zvd",
        params: CraneParams | None = None,
        bandwidth: float = 0.5,
        accel_fraction: float = 0.9,
        **kwargs,
    ):
        super().__init__(params, **kwargs)
        if kind not in SHAPERS:
            raise ValueError(f"shaper kind must be one of {sorted(SHAPERS)}, got {kind!r}")
        if not (bandwidth > 0 and np.isfinite(bandwidth)):
            raise ValueError(f"bandwidth must be positive, got {bandwidth!r}")
        if not (0 < accel_fraction <= 1):
            raise ValueError(f"accel_fraction must be in (0, 1], got {accel_fraction!r}")
        p = self.params
        self.name = kind
        self.kind = kind
        self.J_tot = total_inertia(p)
        self.bandwidth = float(bandwidth)
        self.kp = self.J_tot * bandwidth
        self.ki = self.kp * bandwidth / 4.0
        self.accel = accel_fraction * (p.M_max - p.M0) / self.J_tot
        self.brake = accel_fraction * (p.M_max + p.M0) / self.J_tot
        self.modes = pendulum_modes(p, self.kp, self.ki, self.dt)
        self.shaper = convolve(*(SHAPERS[kind](wn, z) for wn, z in self.modes))
        task, w = self.task, self.target_speed
        self.final_ref = task.final_speed * w
        self.peak = w  # the reference's highest speed (the start's end, the stop's start, the move's cruise)
        self._set_reference(self.peak)
        if task.speed_limit is not None:  # the move: lower the peak until the crane keeps the limit
            limit = task.speed_limit * w
            for _ in range(PEAK_ITERATIONS):
                run = batch_closed_loop(
                    p, self.torque, 1, 1, dt=self.dt, omega=w, task=task, theta=self.theta
                )
                peak = float(run["peak_speed"][0])
                if peak <= limit * (1.0 + PEAK_TOL):
                    break
                self.peak *= limit / peak
                self._set_reference(self.peak)

    def _set_reference(self, peak: float) -> None:
        """The shaped reference of the task with the (unshaped) peak ``peak`` [rad/s] (the move's)."""
        task = self.task
        start = float(task.initial_state(self.params, self.target_speed, self.theta)[5])
        target = peak if task.target_position else self.final_ref
        self.ramps = speed_ramps(
            start, target, self.accel, self.brake, self.theta if task.target_position else None
        )
        # the reference per control period: speed at the period's start, mean acceleration over it
        ramp_end = self.shaper[1][-1] + max(t0 + abs(h) / a for t0, h, a in self.ramps)
        n = math.ceil(ramp_end / self.dt) + 1
        r = start + shaped_reference(self.shaper, self.ramps, np.arange(n + 1) * self.dt)
        self.w_ref, self.a_ref = r[:-1], np.diff(r) / self.dt

    @property
    def reference_duration(self) -> float:
        """Time until the shaped reference reaches its final value [s]."""
        return self.w_ref.size * self.dt

    def reference(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference speed and acceleration at step indices ``k``."""
        inside = k < self.w_ref.size
        kk = np.clip(k, 0, self.w_ref.size - 1)
        return np.where(inside, self.w_ref[kk], self.final_ref), np.where(inside, self.a_ref[kk], 0.0)

    def torque(self, k, x, memory):
        w, a = self.reference(k)
        u, integ = pi_law(self.params, self.J_tot, self.kp, self.ki, self.dt, w, a, x[:, 4], memory[:, 0])
        return u, integ[:, None]

    def describe(self):
        return {
            "name": self.name,
            "modes": [(round(w, 4), round(z, 4)) for w, z in self.modes],
            "bandwidth": self.bandwidth,
            "accel": self.accel,
            "impulses": len(self.shaper[0]),
            "reference_duration": round(self.reference_duration, 3),
            "task": self.task.name,
            "peak": self.peak,
        }
