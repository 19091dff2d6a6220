"""Full-state LQR with integral action on the speed error: the ``lqr`` baseline.

Design (for the *design* parameters): the plant's 50 ms map in relative coordinates
(:func:`~agents.baselines.linear.relative_model`) augmented with the integral of the crane's
speed error, ``xi+ = xi + dt (beta' - omega*)``; ``scipy.linalg.solve_discrete_are`` gives the
gain of ``M_cmd = M0 - K (z - z*, xi)`` for the cost

    sum_k  sum_i w_i (e_i / tol_i)^2 + r ((M_cmd - M0)/M_max)^2

with every error in units of its SPEC §4 tolerance (speeds 2 % of ``omega*``, offsets 5 cm,
:func:`~agents.baselines.linear.tolerance_scale`; the integral in units of 2 % x 1 s).
The command saturates at ``M_max`` for much of the start; the integrator runs only while the
command is not saturated and the speed error is within 10 % of the target (anti-windup by
conditional integration -- SPEC §6 found that integral action without it winds up and doubles
the start time).

Weights: an LQR regulating from a start 50 tolerances away is dominated by saturation, so
textbook weights (SPEC §6: ~7 s) are far from what the structure can do. :func:`tune_lqr`
searches the diagonal weights (random search, then local refinement, ~40 s) for the best
worst-case ``time_to_usable`` over the design plant and small variations of it (``M0`` -+20 %,
``m, l, l1, rho`` -+10 %); :data:`DEFAULT_LOG_WEIGHTS` is its result on the nominal plant
(``tune_lqr(CraneParams())``). Tuned on the nominal plant alone, the search finds 4.2 s starts
that break down at 20 % off-design; the min-max weights give 5.0 s and stay usable over the
whole robustness sweep.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are

from crane_env import CONTROL_DT, CraneParams
from crane_env.metrics import SPEED_TOL

from ..base import Controller
from .linear import Z_BETA_D, relative_model
from .tuning import batch_closed_loop, score

#: Names of the weighted quantities (the relative coordinates, the integral, the torque).
WEIGHT_NAMES = ("alpha-beta", "beta-phi", "phi-psi", "alpha_d", "beta_d", "phi_d", "psi_d", "M", "xi", "r")
#: The integrator runs only while the speed error is within this fraction of the target (conditional integration).
INTEGRATION_ZONE = 5 * SPEED_TOL
#: The tuning scores a design on the design plant changed by these factors, one parameter at a time:
#: ``M0`` -+20 % (the unknown resisting torque the integral action exists for) and -+10 % on the
#: payload, the ropes and the outreach (a margin: one design must serve more than one lift).
TUNING_VARIATIONS = (("M0", 0.8), ("M0", 1.2)) + tuple((n, f) for n in ("m", "l", "l1", "rho") for f in (0.9, 1.1))
#: log10 of the weights in :data:`WEIGHT_NAMES` order, from ``tune_lqr(CraneParams(), seed=0)``.
DEFAULT_LOG_WEIGHTS = (0.88, 1.27, 0.95, -0.42, -0.32, 0.72, 0.54, 1.84, -1.12, 1.66)


def _scaled_system(p: CraneParams, omega: float | None, dt: float):
    """The augmented map ``(z - z*, xi)`` in tolerance units, and its scale."""
    m = relative_model(p, omega, dt)
    S = np.r_[m.scale, m.scale[Z_BETA_D]]
    A = np.zeros((9, 9))
    A[:8, :8] = m.F
    A[8, Z_BETA_D] = dt  # xi+ = xi + dt (beta' - omega)
    A[8, 8] = 1.0
    B = np.r_[m.g, 0.0] * p.M_max
    return A * S[None, :] / S[:, None], B / S, S


def lqr_gain(
    p: CraneParams, omega: float | None = None, log_weights=DEFAULT_LOG_WEIGHTS, dt: float = CONTROL_DT
) -> np.ndarray:
    """The discrete LQR gain ``K`` ``(9,)`` in physical units: ``M_cmd - M0 = -K @ (z - z*, xi)``.

    :param log_weights: log10 of the 9 state weights and of ``r`` (:data:`WEIGHT_NAMES`).
    """
    w = np.asarray(log_weights, dtype=np.float64)
    if w.shape != (10,) or not np.all(np.isfinite(w)):
        raise ValueError(f"log_weights must be 10 finite numbers ({', '.join(WEIGHT_NAMES)}), got {log_weights!r}")
    As, Bs, S = _scaled_system(p, omega, dt)
    Q, r = np.diag(10.0 ** w[:9]), 10.0 ** w[9]
    P = solve_discrete_are(As, Bs[:, None], Q, np.array([[r]]))
    Ks = (Bs @ P @ As) / (r + Bs @ P @ Bs)  # (R + B'PB)^-1 B'PA, scalar input
    return Ks / S * p.M_max


class LQRController(Controller):
    """``M_cmd = M0 - K (z - z*, xi)``, clipped to ``M_max``, with an anti-windup integrator.

    :param log_weights: LQR weights (:data:`DEFAULT_LOG_WEIGHTS`); ``"tune"`` re-tunes them for
        the design parameters with :func:`tune_lqr`.
    """

    name = "lqr"
    tasks = ("start",)
    n_memory = 1

    def __init__(self, params: CraneParams | None = None, log_weights=DEFAULT_LOG_WEIGHTS, **kwargs):
        super().__init__(params, **kwargs)
        if isinstance(log_weights, str):
            if log_weights != "tune":
                raise ValueError(f"log_weights must be 10 numbers or 'tune', got {log_weights!r}")
            log_weights = tune_lqr(self.params, self.target_speed, dt=self.dt)
        self.log_weights = tuple(float(v) for v in log_weights)
        self.model = relative_model(self.params, self.target_speed, self.dt)
        self.K = lqr_gain(self.params, self.target_speed, self.log_weights, self.dt)

    def torque(self, k, x, memory):
        return lqr_law(self.K, self.model.error(x), memory[:, 0], self.params, self.dt, INTEGRATION_ZONE * self.target_speed)

    def describe(self):
        return {"name": self.name, "log_weights": self.log_weights, "target_speed": self.target_speed}


def lqr_law(K: np.ndarray, err: np.ndarray, xi: np.ndarray, p: CraneParams, dt: float, zone: float):
    """The saturated LQR law with anti-windup; ``K`` ``(9,)`` or one gain per env ``(n, 9)``.

    Anti-windup by conditional integration: ``xi`` integrates the speed error only while the
    command is not saturated and the error is inside the integration ``zone`` [rad/s].

    :return: ``M_cmd`` ``(n,)`` and the new integral ``(n, 1)``.
    """
    u = p.M0 - np.sum(err * K[..., :8], axis=-1) - K[..., 8] * xi
    u_sat = np.clip(u, -p.M_max, p.M_max)
    e = err[:, Z_BETA_D]
    xi = xi + np.where((u == u_sat) & (np.abs(e) <= zone), dt * e, 0.0)
    return u_sat, xi[:, None]


def tuning_plants(p: CraneParams) -> list[CraneParams]:
    """The design plant and its :data:`TUNING_VARIATIONS`."""
    return [p] + [p.replace(**{n: getattr(p, n) * f}) for n, f in TUNING_VARIATIONS]


def _scores(p: CraneParams, omega: float, dt: float, candidates: np.ndarray) -> np.ndarray:
    """Worst tuning score of each candidate (one gain, designed for ``p``) over :func:`tuning_plants`."""
    K = np.array([lqr_gain(p, omega, c, dt) for c in candidates])
    model = relative_model(p, omega, dt)
    zone = INTEGRATION_ZONE * omega

    def law(k, x, mem):
        return lqr_law(K, model.error(x), mem[:, 0], p, dt, zone)

    runs = [
        score(batch_closed_loop(plant, law, len(candidates), 1, dt=dt, omega=omega), converge=True)
        for plant in tuning_plants(p)
    ]
    return np.max(runs, axis=0)


def tune_lqr(
    p: CraneParams,
    omega: float | None = None,
    seed: int = 0,
    n_random: int = 2000,
    n_refine: int = 4,
    dt: float = CONTROL_DT,
    batch: int = 400,
) -> tuple[float, ...]:
    """Search the LQR weights for the fastest start on the design plant ``p``.

    The gain is always computed from the design plant's model; the score of a design is its worst
    ``time_to_usable`` over :func:`tuning_plants` (min-max tuning), a start that does not end
    within 0.5 % of the target speed counting as not usable. Search: random log-uniform weights (states ``10^-3..10^2``, ``r``
    ``10^-1..10^5``), then ``n_refine`` rounds of Gaussian perturbations (0.3 decades) of the ten best.

    :return: log10 weights (:data:`WEIGHT_NAMES`).
    """
    omega = p.omega_star if omega is None else float(omega)
    rng = np.random.default_rng(seed)
    lo, hi = np.r_[np.full(9, -3.0), -1.0], np.r_[np.full(9, 2.0), 5.0]
    cand = rng.uniform(lo, hi, size=(n_random, 10))
    s = np.concatenate([_scores(p, omega, dt, c) for c in np.array_split(cand, max(1, n_random // batch))])
    top = np.argsort(s, kind="stable")[:10]
    best, best_s = cand[top], s[top]
    for _ in range(n_refine):
        trial = np.repeat(best, batch // 10, axis=0) + rng.normal(0.0, 0.3, size=(10 * (batch // 10), 10))
        ts = _scores(p, omega, dt, trial)
        pool, pool_s = np.r_[best, trial], np.r_[best_s, ts]
        top = np.argsort(pool_s, kind="stable")[:10]
        best, best_s = pool[top], pool_s[top]
    return tuple(float(round(v, 2)) for v in best[0])
