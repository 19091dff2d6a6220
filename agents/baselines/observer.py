"""A steady-state Kalman filter in front of the full-state baselines (LQG) for non-ideal sensors (spec §9).

With ideal sensors the full-state baselines (``lqr``, ``tracking``) read the state straight off
the observation (:func:`crane_env.core.observation.state_from_observation`). Realistic readings are noisy,
their rope rates a filtered derivative of noisy angles, and all of them one control period late:
fed to the LQR gain as they are, the noise becomes torque chatter (a torque-rate integral of
~5e7 N m against 1e6 with ideal sensors) and the start-up is usable only now and then. A classical
design puts a state estimator in front of the gain: :class:`KalmanObserver`, the steady-state
Kalman filter of the design model and of the sensors' figures (:class:`~crane_env.sensors.SensorConfig`).

**State** ``s``: the LQR's relative coordinates ``z`` (:mod:`~agents.baselines.linear`; the
absolute angle is unobservable and not needed), with the slew angle ``beta`` from the target in
front of them for a task that observes it (the move's remaining arc length): ``s = (beta, z)``.

**Model**: the design plant's 50 ms map ``s+ = A s + B M_cmd + c``
(:func:`~agents.baselines.linear.relative_model`, RK4's affine map: the LQR design's own model; the drive's
first-order lag is its state ``M``) driven by the commands the controller applied (clipped to ``M_max``, as
the env applies them).

**Measurements** ``y = C s + y0 + v``, in the observation's units (the task's affine outputs,
:func:`crane_env.core.maps.task_maps`'s ``H``): entries 0-5 -- the crane's and the motor's speeds
(white noise ``speed_noise omega* / w``), the drive and elastic torques (``torque_noise``), the rope
angles (``rope_noise / (l1 NU_SCALE)``, ``rope_noise / (l NU_SCALE)``) -- and the task's linear
extra entries (the move's remaining arc length: exact). A float32 floor :data:`FLOAT32_NOISE`
keeps ``R`` positive definite. Not used: the rope *rates* (entries 6-7) when they are the
sensors' filtered derivative (``rate_filter`` set): a deterministic function of the angle readings
the filter already has (only the episode's first, exact rates are extra information: they
initialise the estimate), so they carry no information of their own; the tanh zooms (8-10 and the
move's zoom): the same readings again. With ``rate_filter=None`` the rates are exact readings and
are measured too.

**Delay** (``delay = d`` periods): the observation after step ``k`` measures the state after step
``k - d``. The filter estimates ``s_(k-d)`` (the usual predict-update recursion on the delayed
readings) and predicts it ``d`` steps forward with the last ``d`` commands it applied (kept in
its memory) to the current state ``s_k`` that the gain acts on. The first ``d + 1`` observations
of an episode are the same reading of the start (:mod:`crane_env.sensors`): the estimate starts
from it (:func:`~crane_env.core.observation.state_from_observation`: noisy angles and speeds, the exact rates
of the start) and the repeats are not used again.

**Process noise** (the design knob, :class:`ProcessNoise`): the design model is exact on the
design plant, so with no process noise the gain would fall to zero and trust the model for
ever; on any other plant (a different load, rope or outreach: spec §9's spread; an unknown
``M0``) the estimate would drift. The filter assumes a white torque disturbance on the jib, where
the resisting torque ``M0`` acts (``torque`` x ``M_max`` per step, :func:`disturbance_response`),
and white noise on the four rates (``rate`` x their spec §4 tolerance, 2 % of ``w``, per step:
the unmodelled accelerations of an off-design plant; positions follow from the rates, and the
drive torque ``M`` from the commands through the drive's known lag). :data:`DEFAULT_PROCESS_NOISE`
is a modest compromise chosen on the start-up (``bench/bench_observer.py --sweep``, on plants of
SlewCraneRandom-v0 other than the benchmark's): less noise filters the readings harder but lags
behind off-design plants (a blind design's ``time_to_usable`` grows); more noise passes more of
the readings' noise into the command (the torque-rate integral grows). The default keeps the
nominal start-up's torque-rate integral within 1.3x of the ideal sensors' and, designed from the
measured plant (SlewCraneInformed-v0), makes the tracking baseline nearly as fast as with ideal
sensors (median 1.26x the plant's LP limit on the sweep's plants, against 1.49x at ``torque=0.01,
rate=0.03``, which the blind designs prefer: 2.6x against 3.0x, neither of them more often usable;
on the benchmark's 20 plants 1.27x, ideal sensors 1.16x).

Designed for the plant it runs on (nominal, or informed: from the measured parameters) the
filter makes the baselines about as fast as with ideal sensors and usable on every plant. A *blind* design on
spec §9's spread is another matter: the filter predicts the swing with the nominal ropes and load, and on
plants far from them (long payload ropes, light grippers: pendulum modes 30-50 % off) the estimate's phase
error undamps a pendulum mode of the loop (LQG has no LQR margins): linearised, the default LQG start-up loop
is unstable on 12 of 60 random plants, the full-state LQR on none (the exact delayed state predicted by the
nominal model: on 2; ``bench/bench_observer.py --linear``). More process noise on the load's rates (``swing``)
trusts the angle readings more and recovers some of them (5 of 60 at ``swing=3``) at the price of a much
noisier command (at ``swing=0.3`` the torque-rate integral is already 5x the default's); the bench measures
the trade-off.

The gain: ``scipy.linalg.solve_discrete_are`` for the steady-state prior covariance ``P`` of the
(tolerance- and noise-scaled) pair ``(A, C)``, ``L = P C' (C P C' + R)^-1`` (the measurement
update ``s^+ = s^- + L (y - C s^- - y0)``). The estimate lives in the controller's recurrent
memory (:class:`agents.base.Controller`), one per env of a batch, reset at ``episode_start``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from crane_env import N_SUBSTEPS, CraneParams
from crane_env.core.layout import N_OUT, O_NU, O_NUD, O_SPEED, OBS_DIM
from crane_env.core.maps import task_maps
from crane_env.dynamics import linear_torque_drive_system
from crane_env.integrators import rk4_affine_map
from crane_env.metrics import OFFSET_TOL
from crane_env.sensors import SensorConfig, reading_sigmas
from crane_env.tasks import Task

from ..options import mapping_option
from .linear import (
    Z_ALPHA_D,
    Z_BETA_D,
    Z_PHI_D,
    Z_PSI_D,
    full_state,
    full_transform,
    relative_model,
    relative_state,
)

__all__ = [
    "DEFAULT_PROCESS_NOISE",
    "FLOAT32_NOISE",
    "KalmanObserver",
    "ProcessNoise",
    "measured_entries",
    "measurement_noise",
    "observer_for",
]

#: Standard deviation of every measurement's float32 rounding, in observation units (keeps ``R`` > 0
#: for the exact readings).
FLOAT32_NOISE = 1e-6


@dataclass(frozen=True)
class ProcessNoise:
    """The Kalman filter's process noise (the design knob, see the module docstring).

    Attributes:
        torque: standard deviation per control period of a torque disturbance on the jib (held
            over the period), as a fraction of ``M_max``.
        rate: standard deviation per control period of each of the four rates ``alpha'``,
            ``beta'``, ``phi'``, ``psi'``, in units of their spec §4 tolerance (2 % of the target
            speed, :func:`~agents.baselines.linear.tolerance_scale`).
        swing: as ``rate``, added on the load's rates ``phi'``, ``psi'`` only (the rope dynamics
            of an unknown load and rope length; 0 by default, see the module docstring).
    """

    torque: float = 0.002
    rate: float = 0.01
    swing: float = 0.0

    def __post_init__(self) -> None:
        for name in (f.name for f in dataclasses.fields(self)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                raise ValueError(f"process_noise.{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not any(dataclasses.astuple(self)):
            raise ValueError("process_noise must not be all zero (the filter would ignore its readings)")

    @classmethod
    def coerce(cls, value: ProcessNoise | dict | None) -> ProcessNoise:
        """A :class:`ProcessNoise` from itself, a dict of its fields over the default's, or ``None`` (the
        default)."""
        if value is None:
            return DEFAULT_PROCESS_NOISE
        if isinstance(value, ProcessNoise):
            return value
        if not isinstance(value, dict):
            raise ValueError(
                f"process_noise must be a ProcessNoise, a dict of its fields or None, got {value!r}"
            )
        return cls(**mapping_option("process_noise", value, dataclasses.asdict(DEFAULT_PROCESS_NOISE)))


#: The default process noise (tuned modestly on the start-up: ``bench/bench_observer.py``).
DEFAULT_PROCESS_NOISE = ProcessNoise()


def measurement_noise(
    config: SensorConfig, p: CraneParams, target_speed: float, n_extra: int = 0, rates: bool = False
) -> np.ndarray:
    """Standard deviations of the measured observation entries (:func:`measured_entries` order)
    [observation units] under the sensors ``config`` on the plant ``p`` (spec §9; the float32 floor
    :data:`FLOAT32_NOISE` added)."""
    sig = reading_sigmas(config, p, target_speed).tolist()
    sig += [0.0, 0.0] if rates else []
    sig += [0.0] * n_extra
    return np.hypot(np.array(sig), FLOAT32_NOISE)


def measured_entries(task: Task, rates: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The observation entries the filter measures and their output rows
    (:func:`crane_env.core.layout.outputs`): the speeds, torques and rope angles (0-5), the rope
    rates (6-7) with ``rates``, then the task's linear extra entries that read the plant (the move's
    remaining arc length; not a signal's: manual mode's set-point, spec §10)."""
    last = O_NUD if rates else O_NU
    obs = list(range(O_SPEED, last + 1))
    rows = list(obs)  # (observation entries 0-7 are output rows 0-7)
    for i, entry in enumerate(task.extra_obs):
        row = i if entry.row is None else entry.row
        if not entry.zoom and row < task.n_extra:  # (rows from n_extra on are the signals')
            obs.append(OBS_DIM + i)
            rows.append(N_OUT + row)
    return np.array(obs, dtype=np.intp), np.array(rows, dtype=np.intp)


def disturbance_response(p: CraneParams, dt: float, position: bool = False) -> np.ndarray:
    """The filter coordinates' response over one control period to a unit torque [N m] on the jib
    held over it (the way the resisting torque ``M0`` acts: the forcing of
    :func:`crane_env.dynamics.linear_torque_drive_system` at ``M0 = 1``, negated), through RK4's
    affine map (:func:`crane_env.integrators.rk4_affine_map`), ``(8,)`` or ``(9,)`` with ``position``."""
    A, _, f = linear_torque_drive_system(p.replace(M0=1.0))
    x = full_transform() @ rk4_affine_map(A, -f, f, dt / N_SUBSTEPS, N_SUBSTEPS).gamma_u  # (beta, z)
    return x if position else x[1:]


def _rate_masks(position: bool) -> tuple[np.ndarray, np.ndarray]:
    """The coordinates of the drive's rates ``alpha'``, ``beta'`` and of the load's ``phi'``, ``psi'`` (0/1
    masks)."""
    jib, load = np.zeros(8), np.zeros(8)
    jib[[Z_ALPHA_D, Z_BETA_D]] = 1.0
    load[[Z_PHI_D, Z_PSI_D]] = 1.0
    return (np.r_[0.0, jib], np.r_[0.0, load]) if position else (jib, load)


class KalmanObserver:
    """The steady-state Kalman filter of a full-state baseline (see the module docstring), batched over envs.

    Args:
        params: the design parameters (the controller's: nominal, or the measured plant).
        target_speed: the task's reference speed [rad/s] (the observation's speed unit).
        dt: control period [s].
        task: the task (its start, its observation's extra entries).
        sensors: the sensors' figures (noise, delay, rate filter).
        process_noise: :class:`ProcessNoise` (``None``: :data:`DEFAULT_PROCESS_NOISE`).

    Attributes:
        position: whether the state holds the angle from the target (``s = (beta, z)``).
        A, B, c: the model ``s+ = A s + B M_cmd + c``; C, y0: the measurement ``y = C s + y0``;
        obs_index: the observation entries measured; sigma: their noise; L: the gain ``(n_s, n_y)``;
        P: the steady-state prior covariance; delay: the readings' latency [control periods].
        n_memory: memory entries per env (the estimate, then the last ``delay`` commands).
    """

    def __init__(
        self,
        params: CraneParams,
        target_speed: float,
        dt: float,
        task: Task,
        sensors: SensorConfig,
        process_noise: ProcessNoise | dict | None = None,
    ) -> None:
        self.params, self.target_speed, self.dt, self.task, self.sensors = (
            params,
            target_speed,
            dt,
            task,
            sensors,
        )
        self.process_noise = ProcessNoise.coerce(process_noise)
        self.delay = sensors.delay
        self.position = task.target_position
        p = params
        m = relative_model(p, target_speed, dt)
        if self.position:  # s = (beta, z): beta+ = beta + beta_row z + beta_g M_cmd + beta_h
            self.A = np.block([[np.ones((1, 1)), m.beta_row[None]], [np.zeros((8, 1)), m.F]])
            self.B, self.c = np.r_[m.beta_g, m.g], np.r_[m.beta_h, m.h]
            scale = np.r_[OFFSET_TOL / p.rho, m.scale]
        else:
            self.A, self.B, self.c, scale = m.F, m.g, m.h, m.scale
        n_s = self.A.shape[0]
        # the measurement: the task's affine outputs read in s (probing full_state: one source of truth)
        rates = sensors.rate_filter is None
        self.obs_index, rows = measured_entries(task, rates)
        maps = task_maps(p, target_speed, dt, N_SUBSTEPS, task)
        basis = full_state(np.eye(8))  # x of z = e_j, beta = 0
        H = maps.H[rows]
        Cz = H @ basis.T
        Cb = H @ full_state(np.zeros(8), 1.0)
        if self.position:
            self.C = np.column_stack([Cb, Cz])
        else:
            assert np.allclose(Cb, 0.0, atol=1e-9 * np.abs(Cz).max()), (
                "the readings must not depend on the absolute angle"
            )
            self.C = Cz
        self.y0 = maps.h0[rows]
        self.sigma = measurement_noise(sensors, p, target_speed, len(rows) - (8 if rates else 6), rates)
        q = self.process_noise
        D = disturbance_response(p, dt, self.position)
        jib, load = _rate_masks(self.position)
        noise = q.rate**2 * (jib + load) + q.swing**2 * load
        # the DARE in units of the tolerances (states) and of the noise (readings)
        As = self.A * scale[None, :] / scale[:, None]
        Cs = self.C * scale[None, :] / self.sigma[:, None]
        Ds = D * p.M_max / scale
        Qs = q.torque**2 * np.outer(Ds, Ds) + np.diag(noise)
        Ps = solve_discrete_are(As.T, Cs.T, Qs, np.eye(len(rows)))
        Ls = Ps @ Cs.T @ np.linalg.inv(Cs @ Ps @ Cs.T + np.eye(len(rows)))
        self.P = Ps * np.outer(scale, scale)
        self.L = Ls * scale[:, None] / self.sigma[None, :]
        self.n_state = n_s
        self.n_memory = n_s + self.delay

    # ------------------------------------------------------------------ coordinates
    def coordinates(self, x: np.ndarray) -> np.ndarray:
        """The filter's coordinates ``s`` ``(n, n_s)`` of task-frame plant states ``x`` ``(n, 9)``."""
        z = relative_state(x)
        return np.column_stack([x[:, 1], z]) if self.position else z

    def plant_state(self, s: np.ndarray) -> np.ndarray:
        """Task-frame plant states ``(n, 9)`` of filter coordinates ``s`` (``beta = 0`` when not
        estimated)."""
        return full_state(s[:, 1:], s[:, 0]) if self.position else full_state(s)

    def predict(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """One step of the design model: ``A s + B u + c`` for states ``(n, n_s)`` and commands ``(n,)``."""
        return s @ self.A.T + np.asarray(u)[:, None] * self.B + self.c

    # ------------------------------------------------------------------ the recursion
    def estimate(self, k: np.ndarray, observation: np.ndarray, memory: np.ndarray, start: np.ndarray):
        """The current state estimates of a batch from its observations.

        Args:
            k: the control step of each env ``(n,)`` (0: the episode's first observation).
            observation: ``(n, obs_dim)`` (an informed env's plant entries after them are ignored).
            memory: ``(n, n_memory)``: the prior estimate of the state the new reading measures
                (``s_(k-d)``), then the commands ``u_(k-d) .. u_(k-1)``.
            start: ``(n, 9)`` the plant states read off the observations (the estimate of an episode's first).

        Returns:
            the estimates of the current states ``(n, 9)`` and the posterior estimates of the
            measured states ``(n, n_s)`` (for :meth:`advance`).
        """
        d, n_s = self.delay, self.n_state
        prior, U = memory[:, :n_s], memory[:, n_s:]
        y = observation[:, self.obs_index]
        post = prior + (y - prior @ self.C.T - self.y0) @ self.L.T
        post = np.where((k > d)[:, None], post, prior)  # k <= d: the start's reading again
        post = np.where((k == 0)[:, None], self.coordinates(start), post)
        s = post
        for i in range(d):  # forward by the commands u_j .. u_(k-1), j = max(k - d, 0)
            s = np.where((k >= d - i)[:, None], self.predict(s, U[:, i]), s)
        return self.plant_state(s), post

    def advance(self, k: np.ndarray, post: np.ndarray, memory: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The memory for the next step: the prior of the next measured state and the last ``delay``
        commands, after the command ``u`` ``(n,)`` [N m] (as applied: clipped) of step ``k``."""
        U = np.column_stack([memory[:, self.n_state :], u])  # u_(k-d) .. u_k
        nxt = np.where((k >= self.delay)[:, None], self.predict(post, U[:, 0]), post)
        return np.column_stack([nxt, U[:, 1:]])

    def describe(self) -> dict:
        """The design choices (for reports)."""
        return {
            "delay": self.delay,
            "process_noise": dataclasses.asdict(self.process_noise),
            "measured": [int(i) for i in self.obs_index],
        }


def observer_for(controller, use: bool | None = None, process_noise: ProcessNoise | dict | None = None):
    """The :class:`KalmanObserver` of a full-state ``controller`` (:class:`agents.base.Controller`)
    for its sensors, design parameters, target speed and task, or ``None``.

    Args:
        use: ``None``: an observer when the sensors are not ideal; ``True``/``False``: always / never
            (``False`` with realistic sensors: the state read off the noisy observation as it is).
        process_noise: the filter's :class:`ProcessNoise` (only with an observer).

    Raises:
        ValueError: for a ``use`` that is not a bool or ``None``, or a ``process_noise`` without an observer.
    """
    if use is not None and not isinstance(use, (bool, np.bool_)):
        raise ValueError(f"observer must be True, False or None, got {use!r}")
    on = (not controller.sensors.ideal) if use is None else bool(use)
    if not on:
        if process_noise is not None:
            raise ValueError("process_noise needs the observer (non-ideal sensors, or observer=True)")
        return None
    c = controller
    return KalmanObserver(c.params, c.target_speed, c.dt, c.task, c.sensors, process_noise)
