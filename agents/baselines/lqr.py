"""Full-state LQR: the ``lqr`` baseline of every task, and the feedback of the ``tracking`` baseline.

Design (for the *design* parameters): the plant's 50 ms map in relative coordinates
(:func:`~agents.baselines.linear.relative_model`) augmented with a ninth state, and
``scipy.linalg.solve_discrete_are`` for the gain of the cost

    sum_k  sum_i w_i (e_i / tol_i)^2 + r ((M_cmd - M0)/M_max)^2

with every error in units of its spec §4 tolerance (speeds 2 % of ``omega*``, offsets 5 cm,
:func:`~agents.baselines.linear.tolerance_scale`).

* **Start-up and stop** (a servo to a steady motion): ``M_cmd = M0 - K (z - z*, xi)``, ``z*`` the
  steady motion at the task's final speed (``omega*``; 0 for the stop), the ninth state the
  integral of the crane's speed error ``xi+ = xi + dt (beta' - w_end)`` (in units of 2 % x 1 s;
  for the stop, the angle turned). The command saturates at ``M_max`` for much of the transition;
  the integrator runs only while the command is not saturated and the speed error is within 10 %
  of ``omega*`` (anti-windup by conditional integration -- spec §6 found that integral action
  without it winds up and doubles the start time). For the stop the integral is the angle turned
  since the crane came within 10 % of rest: it holds the crane where the unknown ``M0`` would make
  it creep, and costs a little turning back, which the tuned weights keep small.
* **Move** (a regulator to rest at ``theta``): the ninth state is the slew angle from the target
  (its exact step row, in units of 5 cm on the slewing circle), and the gain tracks a reference
  trajectory (:class:`Reference`): the ``ramp`` baseline's move simulated on the design plant,
  ``M_cmd[k] = u_ref[k] - K (z[k] - z_ref[k], beta[k] - beta_ref[k])`` (after the reference: rest
  at ``beta = 0`` under ``M0``). A governor keeps the crane below ``omega*`` as far as the
  reference does (:func:`track_law`).

With ideal sensors it reads the state off the observation with its *design* parameters
(:func:`~crane_env.core.observation.state_from_observation`); with non-ideal ones (``sensors=``, spec §9) a
steady-state Kalman filter of the same design model estimates it (LQG,
:mod:`~agents.baselines.observer`). Either way the state is in the design's units: the move's observation
gives the remaining arc length ``rho (theta - beta)``, so a plant whose outreach ``rho`` differs from the
design's misreads the angle still to go by as much (10 % of a 90-degree move is 9 degrees), and the angle
feedback acts on the misread error until the crane is near the target.

Weights: an LQR regulating from a start 50 tolerances away is dominated by saturation, so
textbook weights (spec §6: ~7 s) are far from what the structure can do. :func:`tune_lqr`
searches the diagonal weights (random search, then local refinement) for the best worst-case
``time_to_usable`` of the task over the design plant and small variations of it (``M0`` -+20 %,
``m, l, l1, rho`` -+10 %); :data:`DEFAULT_LOG_WEIGHTS` holds its result on the nominal plant per
task (``tune_lqr(CraneParams(), task=...)``; the move's at 90 degrees). Tuned on the nominal plant
alone, the search finds 4.2 s starts that break down at 20 % off-design; the min-max weights give
5.0 s and stay usable over the whole robustness sweep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from crane_env import CONTROL_DT, CraneParams, torque_drive_plant
from crane_env.metrics import OFFSET_TOL, SPEED_TOL
from crane_env.tasks import Task, make_task

from ..base import Controller
from .linear import Z_BETA_D, relative_model, relative_state, steady_motion
from .observer import observer_for
from .tuning import batch_closed_loop, score

#: Names of the weighted quantities (the relative coordinates, the ninth state -- the speed
#: error's integral, or the move's angle from the target -- and the torque).
WEIGHT_NAMES = ("alpha-beta", "beta-phi", "phi-psi", "alpha_d", "beta_d", "phi_d", "psi_d", "M", "xi", "r")
#: The integrator runs only while the speed error is within this fraction of the target (conditional
#: integration).
INTEGRATION_ZONE = 5 * SPEED_TOL
#: The tuning scores a design on the design plant changed by these factors, one parameter at a time:
#: ``M0`` -+20 % (the unknown resisting torque the integral action exists for) and -+10 % on the
#: payload, the ropes and the outreach (a margin: one design must serve more than one lift).
TUNING_VARIATIONS = (
    ("M0", 0.8),
    ("M0", 1.2),
    *((n, f) for n in ("m", "l", "l1", "rho") for f in (0.9, 1.1)),
)
#: log10 of the weights in :data:`WEIGHT_NAMES` order, from ``tune_lqr(CraneParams(), seed=0)`` (the
#: start-up).
DEFAULT_LOG_WEIGHTS = (0.88, 1.27, 0.95, -0.42, -0.32, 0.72, 0.54, 1.84, -1.12, 1.66)
#: The stop's, from ``tune_lqr(CraneParams(), seed=0, task="stop")`` (78-108 s on this 2-core machine under
#: load): 3.65 s to usable on the nominal plant, against 4.9 s with the start-up's weights.
STOP_LOG_WEIGHTS = (-1.56, 1.73, -2.23, 0.02, -0.52, 1.33, 1.53, -1.02, -0.8, 1.01)
#: The move's (the ninth weight on the angle from the target), from
#: ``tune_lqr(CraneParams(), seed=0, task="move", theta=math.radians(90))`` (93 s on this machine under load).
MOVE_LOG_WEIGHTS = (0.41, -1.86, -2.82, -1.84, -0.03, -3.02, 1.29, -0.07, 1.58, 1.28)
#: The default weights of each task.
TASK_LOG_WEIGHTS = {"start": DEFAULT_LOG_WEIGHTS, "stop": STOP_LOG_WEIGHTS, "move": MOVE_LOG_WEIGHTS}
#: The move's governor predicts the crane's speed this many control periods ahead (:func:`track_law`).
GOVERNOR_STEPS = 10


def _scaled_system(p: CraneParams, omega: float | None, dt: float, position: bool = False):
    """The augmented map ``(z - z*, xi)`` (or ``(z - z_ref, beta - beta_ref)`` with ``position``) in
    tolerance units, and its scale."""
    m = relative_model(p, omega, dt)
    A = np.zeros((9, 9))
    A[:8, :8] = m.F
    A[8, 8] = 1.0
    if position:  # beta+ = beta + beta_row z + beta_g M_cmd (+ const)
        S = np.r_[m.scale, OFFSET_TOL / p.rho]
        A[8, :8] = m.beta_row
        B = np.r_[m.g, m.beta_g] * p.M_max
    else:
        S = np.r_[m.scale, m.scale[Z_BETA_D]]
        A[8, Z_BETA_D] = dt  # xi+ = xi + dt (beta' - omega)
        B = np.r_[m.g, 0.0] * p.M_max
    return A * S[None, :] / S[:, None], B / S, S


def lqr_gain(
    p: CraneParams,
    omega: float | None = None,
    log_weights=DEFAULT_LOG_WEIGHTS,
    dt: float = CONTROL_DT,
    position: bool = False,
) -> np.ndarray:
    """The discrete LQR gain ``K`` ``(9,)`` in physical units: ``M_cmd - M0 = -K @ (z - z*, xi)``
    (with ``position``: the ninth state is the slew angle from the target, the move's).

    Args:
        log_weights: log10 of the 9 state weights and of ``r`` (:data:`WEIGHT_NAMES`).
    """
    w = np.asarray(log_weights, dtype=np.float64)
    if w.shape != (10,) or not np.all(np.isfinite(w)):
        raise ValueError(
            f"log_weights must be 10 finite numbers ({', '.join(WEIGHT_NAMES)}), got {log_weights!r}"
        )
    As, Bs, S = _scaled_system(p, omega, dt, position)
    Q, r = np.diag(10.0 ** w[:9]), 10.0 ** w[9]
    P = solve_discrete_are(As, Bs[:, None], Q, np.array([[r]]))
    Ks = (Bs @ P @ As) / (r + Bs @ P @ Bs)  # (R + B'PB)^-1 B'PA, scalar input
    return Ks / S * p.M_max


@dataclass(frozen=True)
class Reference:
    """A reference trajectory: commands ``u (K,)`` [N m] and the task-frame states ``x (K, 9)`` at the
    start of each control period they give on the design plant (then rest at the target under ``M0``).

    Attributes:
        u, x: as above; z: ``x``'s relative coordinates ``(K, 8)``; final: the relative coordinates
            after the reference (the steady motion at the task's final speed).
        governor: ``(row, gain)``: how a deviation from the reference changes the crane's speed
            :data:`GOVERNOR_STEPS` periods ahead with the command's deviation held,
            ``beta'_(k+N) - beta'_ref(k+N) = row @ (z - z_ref) + gain (M_cmd - u_ref)``.
        ahead: ``beta'_ref(k+N)`` ``(K,)`` (0 beyond the reference: rest).
    """

    u: np.ndarray
    x: np.ndarray
    z: np.ndarray
    final: np.ndarray
    governor: tuple[np.ndarray, float]
    ahead: np.ndarray

    @property
    def steps(self) -> int:
        return self.u.size

    @classmethod
    def simulate(
        cls, p: CraneParams, commands: np.ndarray, omega: float, dt: float, task: Task, theta: float = 0.0
    ):
        """The reference of ``commands`` from ``task``'s start on the design plant ``p``."""
        plant = torque_drive_plant(p, dt)
        u = np.asarray(commands, dtype=np.float64)
        x = np.empty((u.size, 9))
        state = task.initial_state(p, omega, theta)
        for k, uk in enumerate(u):
            x[k] = state
            state = plant.step(state, uk)
        m = relative_model(p, omega, dt)
        row, gain = np.eye(8)[Z_BETA_D], 0.0
        for _ in range(GOVERNOR_STEPS):  # e' (F dz + g du)
            gain, row = gain + row @ m.g, row @ m.F
        final = task.final_speed * omega
        ahead = np.r_[x[GOVERNOR_STEPS:, 5], np.full(min(GOVERNOR_STEPS, u.size), final)]
        return cls(u, x, relative_state(x), steady_motion(p, final), (row, float(gain)), ahead)


def track_law(
    K: np.ndarray,
    ref: Reference,
    k: np.ndarray,
    x: np.ndarray,
    p: CraneParams,
    bound: float,
    limit: float | None,
) -> np.ndarray:
    """Feedback around a :class:`Reference`: ``u_ref - K (z - z_ref[, beta - beta_ref])``, ``K`` ``(8,)``
    (no position) or ``(9,)`` / ``(n, 9)`` (with the angle from the target), clipped to ``bound`` [N m].

    With a speed ``limit`` [rad/s] (the move's), a governor keeps the crane below ``limit`` as far
    as the reference does: the command's deviation from ``u_ref`` is capped so that the predicted
    speed :data:`GOVERNOR_STEPS` periods ahead (the reference's, plus the deviations' effect,
    ``Reference.governor``) stays below ``limit``: on the design plant the deviation is zero where
    the reference keeps the limit (the ramp's move, whose transmission overshoots ``omega*`` by
    0.9 %, is braked to 0.3 %); off it the cap may brake below ``u_ref``. (Predicting 1-5 periods
    ahead makes the cap a high-gain loop that destabilises off-design plants; 20 periods brake
    the design plant's reference; 10 keep every off-design plant of the tuning within 7 %, and
    without it the tracking plan reaches 18 %: measured for ``tracking`` and ``lqr`` at 30 and 90
    degrees over :func:`tuning_plants`, ``rho`` aside.)
    """
    inside = k < ref.steps
    i = np.clip(k, 0, ref.steps - 1)
    z = relative_state(x)
    u_ref = np.where(inside, ref.u[i], p.M0)
    err = z - np.where(inside[:, None], ref.z[i], ref.final)
    u = u_ref - np.sum(err * K[..., :8], axis=-1)
    if K.shape[-1] == 9:
        u = u - K[..., 8] * (x[:, 1] - np.where(inside, ref.x[i, 1], 0.0))
    if limit is not None:
        row, gain = ref.governor
        ahead = np.where(inside, ref.ahead[i], ref.final[Z_BETA_D])
        u = np.minimum(u, u_ref + (limit - ahead - err @ row) / gain)
    return np.clip(u, -bound, bound)


def move_reference(p: CraneParams, omega: float, theta: float, dt: float) -> Reference:
    """The LQR move's reference: the ``ramp`` baseline's move (:class:`~agents.baselines.ramp.Ramp`) on
    ``p``."""
    from .ramp import Ramp

    ramp = Ramp(p, target_speed=omega, dt=dt, task="move", theta=theta)
    return Reference.simulate(p, ramp.commands, omega, dt, make_task("move"), theta)


def _weights(log_weights, task: Task):
    if isinstance(log_weights, str):
        return log_weights
    return TASK_LOG_WEIGHTS[task.name] if log_weights is None else log_weights


class LQRController(Controller):
    """The task's LQR (see the module docstring): ``M_cmd = M0 - K (z - z*, xi)`` with an
    anti-windup integrator (start-up, stop), or LQR tracking of the ramp's move (move), clipped to ``M_max``.

    Args:
        log_weights: LQR weights (``None``: the task's :data:`TASK_LOG_WEIGHTS`); ``"tune"``
            re-tunes them for the design parameters with :func:`tune_lqr`.
        observer: the Kalman filter in front of the gain (:func:`~agents.baselines.observer.observer_for`;
            ``None``: with non-ideal ``sensors``).
        process_noise: the filter's design knob (:class:`~agents.baselines.observer.ProcessNoise`).
    """

    name = "lqr"
    tasks = ("start", "stop", "move")
    n_memory = 1

    def __init__(
        self,
        params: CraneParams | None = None,
        log_weights=None,
        observer: bool | None = None,
        process_noise=None,
        **kwargs,
    ):
        super().__init__(params, **kwargs)
        self.observer = observer_for(self, observer, process_noise)
        log_weights = _weights(log_weights, self.task)
        if isinstance(log_weights, str):
            if log_weights != "tune":
                raise ValueError(f"log_weights must be 10 numbers or 'tune', got {log_weights!r}")
            log_weights = tune_lqr(
                self.params, self.target_speed, dt=self.dt, task=self.task.name, theta=self.theta
            )
        self.log_weights = tuple(float(v) for v in log_weights)
        p, w = self.params, self.target_speed
        self.moving = self.task.target_position
        self.K = lqr_gain(p, w, self.log_weights, self.dt, position=self.moving)
        if self.moving:
            self.reference = move_reference(p, w, self.theta, self.dt)
        else:
            self.target = steady_motion(p, self.task.final_speed * w)

    def torque(self, k, x, memory):
        p = self.params
        if self.moving:
            limit = self.task.speed_limit * self.target_speed
            return track_law(self.K, self.reference, k, x, p, p.M_max, limit), memory
        err = relative_state(x) - self.target
        return lqr_law(self.K, err, memory[:, 0], p, self.dt, INTEGRATION_ZONE * self.target_speed)

    def describe(self):
        out = {
            "name": self.name,
            "task": self.task.name,
            "log_weights": self.log_weights,
            "target_speed": self.target_speed,
        }
        return out if self.observer is None else {**out, "observer": self.observer.describe()}


def lqr_law(K: np.ndarray, err: np.ndarray, xi: np.ndarray, p: CraneParams, dt: float, zone: float):
    """The saturated LQR law with anti-windup; ``K`` ``(9,)`` or one gain per env ``(n, 9)``.

    Anti-windup by conditional integration: ``xi`` integrates the speed error only while the
    command is not saturated and the error is inside the integration ``zone`` [rad/s].

    Returns:
        ``M_cmd`` ``(n,)`` and the new integral ``(n, 1)``.
    """
    u = p.M0 - np.sum(err * K[..., :8], axis=-1) - K[..., 8] * xi
    u_sat = np.clip(u, -p.M_max, p.M_max)
    e = err[:, Z_BETA_D]
    xi = xi + np.where((u == u_sat) & (np.abs(e) <= zone), dt * e, 0.0)
    return u_sat, xi[:, None]


def tuning_plants(p: CraneParams) -> list[CraneParams]:
    """The design plant and its :data:`TUNING_VARIATIONS`."""
    return [p] + [p.replace(**{n: getattr(p, n) * f}) for n, f in TUNING_VARIATIONS]


#: The tuning ranks a design first by the number of tuning plants on which it is not usable, then by
#: its worst ``time_to_usable`` [s] on the others: the score is ``NOT_USABLE_COST x count + worst``.
NOT_USABLE_COST = 1.0e3


def _scores(
    p: CraneParams, omega: float, dt: float, candidates: np.ndarray, task: Task, theta: float
) -> np.ndarray:
    """The min-max tuning score of each candidate (one gain, designed for ``p``) over :func:`tuning_plants`:
    ``NOT_USABLE_COST`` per plant where it is not usable plus its worst ``time_to_usable`` elsewhere
    (a plant that no candidate makes usable still leaves a ranking; a long move's ``time_to_usable``
    beyond 40 s counts as usable)."""
    moving = task.target_position
    K = np.array([lqr_gain(p, omega, c, dt, position=moving) for c in candidates])
    if moving:
        ref, limit = move_reference(p, omega, theta, dt), task.speed_limit * omega

        def law(k, x, mem):
            return track_law(K, ref, np.full(len(x), k), x, p, p.M_max, limit), mem
    else:
        target, zone = steady_motion(p, task.final_speed * omega), INTEGRATION_ZONE * omega

        def law(k, x, mem):
            return lqr_law(K, relative_state(x) - target, mem[:, 0], p, dt, zone)

    runs = np.array(
        [
            score(
                batch_closed_loop(plant, law, len(candidates), 1, dt=dt, omega=omega, task=task, theta=theta),
                horizon=np.inf,
                converge=True,
            )
            for plant in tuning_plants(p)
        ]
    )
    bad = ~np.isfinite(runs)
    worst = np.max(np.where(bad, 0.0, runs), axis=0)
    return NOT_USABLE_COST * bad.sum(axis=0) + worst


def tune_lqr(
    p: CraneParams,
    omega: float | None = None,
    seed: int = 0,
    n_random: int = 2000,
    n_refine: int = 4,
    dt: float = CONTROL_DT,
    batch: int = 400,
    task: str = "start",
    theta: float = 0.0,
) -> tuple[float, ...]:
    """Search the LQR weights for the fastest ``task`` (the move's by ``theta`` [rad]) on the design plant
    ``p``.

    The gain is always computed from the design plant's model; the score of a design is its worst
    ``time_to_usable`` over :func:`tuning_plants` (min-max tuning, :func:`_scores`), a run that does
    not end within 0.5 % of ``omega*`` of its final speed counting as not usable. Search: random
    log-uniform weights (states ``10^-3..10^2``, ``r`` ``10^-1..10^5``), then ``n_refine`` rounds of Gaussian
    perturbations (0.3 decades) of the ten best.

    Returns:
        log10 weights (:data:`WEIGHT_NAMES`).
    """
    omega = p.omega_star if omega is None else float(omega)
    kind = make_task(task)
    theta = float(theta) if kind.target_position else 0.0
    rng = np.random.default_rng(seed)
    lo, hi = np.r_[np.full(9, -3.0), -1.0], np.r_[np.full(9, 2.0), 5.0]
    cand = rng.uniform(lo, hi, size=(n_random, 10))
    chunks = np.array_split(cand, max(1, n_random // batch))
    s = np.concatenate([_scores(p, omega, dt, c, kind, theta) for c in chunks])
    top = np.argsort(s, kind="stable")[:10]
    best, best_s = cand[top], s[top]
    for _ in range(n_refine):
        trial = np.repeat(best, batch // 10, axis=0) + rng.normal(0.0, 0.3, size=(10 * (batch // 10), 10))
        ts = _scores(p, omega, dt, trial, kind, theta)
        pool, pool_s = np.r_[best, trial], np.r_[best_s, ts]
        top = np.argsort(pool_s, kind="stable")[:10]
        best, best_s = pool[top], pool_s[top]
    return tuple(float(round(v, 2)) for v in best[0])
