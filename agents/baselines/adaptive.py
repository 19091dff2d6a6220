"""Identify the plant while it moves, re-plan, track: the ``adaptive`` baseline (spec §9).

A blind controller does not know the load, the rope lengths, the outreach or the stiffness (spec
§9's spread: ``m`` 1000-3000 kg, ``m1`` 250-1000 kg, ``l`` 3-8 m, ``l1`` 6-15 m, ``rho`` 15-35 m,
``c`` within +-20 %), but the readings it gets while the crane accelerates depend on all of them.
This is certainty-equivalence adaptive control, in three parts:

1. **The opening.** For the first :data:`IDENTIFY_AT` ``[0]`` seconds the ``robust`` baseline
   designed for the design plant drives (:class:`~agents.baselines.tracking.RobustTracking`; the
   nominal plant when blind, the measured one when informed).
2. **Identification**, at each time of :data:`IDENTIFY_AT`. The plant
   ``(m, m1, l, l1, rho, c)`` is fitted to every reading so far by output-error least squares
   (:func:`fit_plant`). The readings are the speeds, the torques and the rope angles, observation
   entries 0-5. The model is the linear plant (eq. 16 with the torque drive, RK4's map, from the
   task's start), fed the commands the controller sent and read with the sensors' delay. The
   residuals are weighted by the readings' noise, and the fit is bounded to spec §9's spread
   (:func:`crane_env.core.episode.default_param_ranges`, starting from the last fit).
3. **Re-plan and track.** From the state estimate on the fitted plant, the LP's time-optimal
   zero-residual plan to the task's end (:func:`~agents.baselines.optimal.replan`) is tracked by the
   LQR of the fitted plant (:func:`~agents.baselines.lqr.track_law`). The state estimate is the
   fitted plant's steady-state Kalman filter, run over the episode's readings, or with ideal
   sensors the observation read with the fitted plant. After the last plan, that LQR holds the
   steady motion.

Why several identification times, and these: one fit after the first second fixes ``c`` to
0.2 %, but not the ropes and the outreach, only their ratios (prototype, 12 plants). A single
re-plan then leaves a median 2.1x the plant's limit. Re-planning at every step chases its own
noise: every plan is about 25 periods from wherever the crane is. ``python
bench/bench_adaptive.py`` swept 10 schedules on 40 tuning plants of ``SlewCraneRandom-v0`` (reset
seeds 2000000 on, not the benchmark's held-out ones), realistic sensors (median / 90th percentile
/ maximum of the ratio): 1, 1.5, 2 s: 1.22 / 2.03 / 2.79; **1, 1.5, 2, 2.5 s** (:data:`IDENTIFY_AT`):
1.17 / 1.27 / 1.33; up to 3 s: 1.20 / 1.29 / 1.45; up to 3.5 s: 1.22 / 1.35 / 1.56 (the last fit
must come late enough to see the load swing, and early enough to leave the plan time).
Informed (``measured``: the fit bounded to the measurement's errors, :func:`measured_box`), on the
same plants of ``SlewCraneInformed-v0``: **0.5, 1, 1.5 s** (:data:`IDENTIFY_AT_MEASURED`): 0.98 /
1.01 / 1.02; 1, 1.5: 0.99 / 1.02 / 1.02; 1 s alone: 1.00 / 1.57 / 2.10 (``bench/results_adaptive.json``).

The controller keeps the episode's readings and commands up to the last identification in its
recurrent state (SB3's ``state``), with the fit, the plan's start and the filter's memory, so
that it stays stateless and drives a batch. Its designs (plan, reference, gain, filter) are cached
per fit and start. Supported: the start-up and the stop. The move's plans start at rest
(``free_ends`` tables), so it has no re-plan from a moving state.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections import OrderedDict
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from crane_env import CONTROL_DT, DEFAULT_PARAMS, CraneParams, torque_drive_plant
from crane_env.core.episode import default_param_ranges
from crane_env.core.layout import observed_outputs
from crane_env.sensors import SensorConfig, make_sensors, reading_sigmas

from ..base import Controller
from .lqr import TASK_LOG_WEIGHTS, Reference, lqr_gain, track_law
from .observer import KalmanObserver
from .optimal import from_state, replan
from .tracking import RobustTracking

#: The parameters identified (the plant spread of spec §9).
IDENTIFIED = ("m", "m1", "l", "l1", "rho", "c")
#: When the plant is fitted and the plan re-made [s], blind (module docstring: why these).
IDENTIFY_AT = (1.0, 1.5, 2.0, 2.5)
#: The same from a measured plant (``measured=True``): the fit starts within the measurement's errors.
IDENTIFY_AT_MEASURED = (0.5, 1.0, 1.5)
#: The readings fitted: observation entries 0-5 (speeds, torques, rope angles).
N_READINGS = 6
#: Designs kept per controller (one per fit and start).
CACHE_SIZE = 256


def predicted_readings(
    p: CraneParams,
    commands: np.ndarray,
    target_speed: float,
    task,
    delay: int,
    theta: float = 0.0,
    dt: float = CONTROL_DT,
) -> np.ndarray:
    """The readings ``(len(commands) + 1, 6)`` (observation entries 0-5) of an episode on the plant
    ``p`` under ``commands`` [N m] from ``task``'s start, each measuring the state ``delay`` periods
    before it (the first ones the start's), without noise."""
    plant = torque_drive_plant(p, dt).affine
    x = task.initial_state(p, target_speed, theta)
    xs = [x]
    for u in commands:
        x = plant.Phi @ x + plant.gamma_u * u + plant.gamma_c
        xs.append(x)
    y = observed_outputs(np.array(xs), p, target_speed, task)[:, :N_READINGS]
    return np.vstack([np.repeat(y[:1], delay, axis=0), y])[: len(xs)]


def spread_box() -> dict[str, tuple[float, float]]:
    """spec §9's spread of :data:`IDENTIFIED` (:func:`crane_env.core.episode.default_param_ranges`):
    a blind fit's bounds."""
    ranges = default_param_ranges(DEFAULT_PARAMS)
    return {n: ranges[n] for n in IDENTIFIED}


def measured_box(measured: CraneParams, sensors: SensorConfig) -> dict[str, tuple[float, float]]:
    """Where the plant lies given its measurement (spec §9): ``l``, ``l1``, ``rho`` measured as
    ``true (1 + u)``, ``|u| <= length_error``, so within ``[v/(1 + e), v/(1 - e)]``; ``m``, ``m1``
    alike with ``mass_error``; ``c`` (not measured) the spread; each within the spread (an informed
    fit's bounds; at least 1e-6 wide)."""
    box = spread_box()
    for names, e in ((("l", "l1", "rho"), sensors.length_error), (("m", "m1"), sensors.mass_error)):
        for n in names:
            v, (lo, hi) = getattr(measured, n), box[n]
            a, b = max(lo, v / (1.0 + e)), min(hi, v / (1.0 - e))
            box[n] = (a, b) if b - a > 1e-6 * v else (v * (1.0 - 1e-6), v * (1.0 + 1e-6))
    return box


def fit_plant(
    readings: np.ndarray,
    commands: np.ndarray,
    guess: CraneParams,
    sigma: np.ndarray,
    target_speed: float,
    task,
    delay: int,
    theta: float = 0.0,
    dt: float = CONTROL_DT,
    box: dict[str, tuple[float, float]] | None = None,
    full_output: bool = False,
):
    """The plant ``guess`` with :data:`IDENTIFIED` fitted to ``readings`` ``(K+1, 6)`` of the
    ``commands`` ``(K,)``: output-error least squares (:func:`predicted_readings`), residuals in
    units of ``sigma`` ``(6,)``, bounded to ``box`` (``None``: spec §9's spread, :func:`spread_box`),
    from ``guess`` (a :class:`CraneParams`; with ``full_output``, and the fit's cost: half the sum
    of the squared residuals)."""
    box = spread_box() if box is None else box
    scale = np.array([getattr(DEFAULT_PARAMS, n) for n in IDENTIFIED])
    lo = np.array([box[n][0] for n in IDENTIFIED]) / scale
    hi = np.array([box[n][1] for n in IDENTIFIED]) / scale
    start = np.clip(np.array([getattr(guess, n) for n in IDENTIFIED]) / scale, lo, hi)

    def residuals(q: np.ndarray) -> np.ndarray:
        p = guess.replace(**dict(zip(IDENTIFIED, (q * scale).tolist(), strict=True)))
        return (
            (predicted_readings(p, commands, target_speed, task, delay, theta, dt) - readings) / sigma
        ).ravel()

    res = least_squares(residuals, start, bounds=(lo, hi))
    p = guess.replace(**dict(zip(IDENTIFIED, (res.x * scale).tolist(), strict=True)))
    return (p, float(res.cost)) if full_output else p


class _Design:
    """A re-plan: the fitted plant, its plan from ``x0`` at step ``k0`` as a reference, its LQR gain, its
    filter."""

    def __init__(
        self, ctrl: AdaptiveTracking, p: CraneParams, x0: np.ndarray, delay: int, guess: float = 0.0
    ):
        task, w = ctrl.task, ctrl.target_speed
        self.params = p
        plan = replan(p, x0, w, ctrl.dt, task=task, theta=ctrl.theta, guess=guess)
        start = from_state(task, x0)
        self.reference = Reference.simulate(p, plan.commands, w, ctrl.dt, start, ctrl.theta)
        self.K = lqr_gain(p, w, TASK_LOG_WEIGHTS[task.name], ctrl.dt)[:8]
        self.observer = ctrl.observer_of(p, delay)
        self.start = task.initial_state(p, w, ctrl.theta)[None]  # (the filter's estimate of a first reading)


class AdaptiveTracking(Controller):
    """Certainty-equivalence adaptive tracking (see the module docstring).

    Args:
        params: the design plant: the opening's and the first fit's guess (nominal when blind).
        identify_at: the identification times [s], increasing, positive (``None``: :data:`IDENTIFY_AT`,
            or :data:`IDENTIFY_AT_MEASURED` with ``measured``).
        measured: whether ``params`` is the plant as measured (an informed env): the fit then
            stays where the measurement puts the plant (:func:`measured_box`, the sensors' error bounds),
            else within spec §9's spread.
    """

    name = "adaptive"
    tasks = ("start", "stop")
    #: Takes ``measured=True`` when designed from a measured plant (:func:`agents.baselines.design_kwargs`).
    takes_measured = True

    def __init__(self, params: CraneParams | None = None, identify_at=None, measured: bool = False, **kwargs):
        super().__init__(params, **kwargs)
        if not isinstance(measured, (bool, np.bool_)):
            raise ValueError(f"measured must be True or False, got {measured!r}")
        self.measured = bool(measured)
        self.box = measured_box(self.params, self.sensors) if self.measured else spread_box()
        if identify_at is None:
            identify_at = IDENTIFY_AT_MEASURED if self.measured else IDENTIFY_AT
        bad = ValueError(
            f"identify_at must be increasing times [s] of at least one control period, got {identify_at!r}"
        )
        try:
            times = [float(t) for t in identify_at] if not isinstance(identify_at, str) else []
        except (TypeError, ValueError):
            raise bad from None
        if not times or not all(np.isfinite(times)):
            raise bad
        steps = [round(t / self.dt) for t in times]
        if steps[0] < 1 or any(b <= a for a, b in itertools.pairwise(steps)):
            raise bad
        self.identify_at = tuple(times)
        self.steps = tuple(steps)
        w, task = self.target_speed, self.task
        self.opening = RobustTracking(
            self.params, target_speed=w, dt=self.dt, task=task, theta=self.theta, sensors=self.sensors
        )
        # the fit's weights: the sensors' noise (ideal sensors: the realistic figures, as weights only)
        weights = make_sensors("realistic") if self.sensors.ideal else self.sensors
        self.sigma = reading_sigmas(weights, self.params, w)
        self.n_history = self.steps[-1] + 1
        self._opening_size = (
            1
            + self.opening.n_memory
            + (0 if self.opening.observer is None else self.opening.observer.n_memory)
        )
        # (the design plant's filter for these sensors: its sizes are the largest kept)
        ob = self.opening.observer
        n_filter, n_post = (0, 0) if ob is None else (ob.n_memory, ob.n_state)
        # memory: the opening's state | readings (n_history, 6) | commands (n_history) | fit (6) | x0 (9) | k0
        # | the filter's memory before its last estimate | that estimate's posterior | the last command [N m]
        # (the filter advances by it at the next step: :meth:`with_command` may replace it first) | the
        # readings' delay the first fit found [control periods]
        sizes = [
            self._opening_size,
            self.n_history * N_READINGS,
            self.n_history,
            len(IDENTIFIED),
            9,
            1,
            n_filter,
            n_post,
            1,
            1,
        ]
        self._slices = dict(
            zip(
                ("opening", "readings", "commands", "fit", "x0", "k0", "filter", "post", "last", "delay"),
                (slice(a, b) for a, b in zip(np.cumsum([0, *sizes[:-1]]), np.cumsum(sizes), strict=True)),
                strict=True,
            )
        )
        self.n_memory = int(sum(sizes))
        self._designs: OrderedDict[bytes, _Design] = OrderedDict()

    # ------------------------------------------------------------------ parts
    def observer_of(self, p: CraneParams, delay: int | None = None) -> KalmanObserver | None:
        """The Kalman filter of plant ``p`` for this controller's sensors, with the readings ``delay``
        periods late (``None``: the sensors'; ``None`` returned for ideal sensors)."""
        if self.sensors.ideal:
            return None
        sensors = self.sensors if delay is None else dataclasses.replace(self.sensors, delay=int(delay))
        return KalmanObserver(p, self.target_speed, self.dt, self.task, sensors)

    def _design(self, fit: np.ndarray, x0: np.ndarray, delay: int, guess: float = 0.0) -> _Design:
        key = np.r_[fit, x0, delay].tobytes()
        if key in self._designs:
            self._designs.move_to_end(key)
        else:
            p = self.params.replace(**dict(zip(IDENTIFIED, fit.tolist(), strict=True)))
            self._designs[key] = _Design(self, p, x0, delay, guess)
            if len(self._designs) > CACHE_SIZE:
                self._designs.popitem(last=False)
        return self._designs[key]

    def _identify(self, k: int, obs: np.ndarray, mem: np.ndarray) -> None:
        """Fit the plant to the readings ``0..k``, estimate the state at ``k``, store the new design in
        ``mem``."""
        s = self._slices
        readings = mem[s["readings"]].reshape(self.n_history, N_READINGS)[: k + 1]
        commands = mem[s["commands"]][:k]
        first = k == self.steps[0]
        guess = (
            self.params
            if first
            else self.params.replace(**dict(zip(IDENTIFIED, mem[s["fit"]].tolist(), strict=True)))
        )
        # the plan still to go, where the new plan's bisection starts: the opening's, or the last re-plan's
        if first:
            left = self.opening.plan.steps - k
        else:
            left = (
                int(mem[s["k0"]][0])
                + self._design(mem[s["fit"]], mem[s["x0"]], int(mem[s["delay"]][0])).reference.steps
                - k
            )
        # the readings' delay: the first fit tries every one up to the sensors' (a controller built for
        # late readings that gets them at once, e.g. ideal sensors, fits that) and keeps the best
        delays = range(self.sensors.delay + 1) if first else [int(mem[s["delay"]][0])]
        fits = [
            fit_plant(
                readings,
                commands,
                guess,
                self.sigma,
                self.target_speed,
                self.task,
                d,
                self.theta,
                self.dt,
                self.box,
                full_output=True,
            )
            for d in delays
        ]
        best = int(np.argmin([cost for _, cost in fits]))
        p, delay = fits[best][0], list(delays)[best]
        ob = self.observer_of(p, delay)
        if ob is None:  # ideal sensors: the observation read with the fitted plant
            x = Controller.state_of(_With(self, p), obs[None])[0]
        else:  # the fitted plant's filter over the episode's readings (entries 0-5 are all it measures)
            history = np.zeros((k + 1, obs.shape[0]))
            history[:, :N_READINGS] = readings
            history[k] = obs
            f = np.zeros((1, ob.n_memory))
            start = self.task.initial_state(p, self.target_speed, self.theta)[None]
            for j in range(k + 1):
                xj, post = ob.estimate(np.array([j]), history[j][None], f, start)
                if j < k:
                    f = ob.advance(np.array([j]), post, f, commands[j : j + 1])
            x = xj[0]
            mem[s["filter"]] = 0.0
            # (a shorter delay: fewer commands kept)
            mem[s["filter"]][: f.shape[1]], mem[s["post"]] = f[0], post[0]
        fit = np.array([getattr(p, n) for n in IDENTIFIED])
        mem[s["fit"]], mem[s["x0"]], mem[s["k0"]], mem[s["delay"]] = fit, x, k, delay
        self._design(fit, x, delay, max(left, 0) * self.dt)

    # ------------------------------------------------------------------ protocol
    def initial_memory(self, n: int) -> np.ndarray:
        return np.zeros((n, self.n_memory))

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's protocol (:meth:`agents.base.Controller.predict`), env by env."""
        obs, single, mem = self.batch(observation, state, episode_start)
        n = obs.shape[0]
        actions = np.empty(n, dtype=np.float32)
        s = self._slices
        for i in range(n):
            k, m = int(mem[i, 0]), mem[i, 1:]
            if k < self.n_history:
                m[s["readings"]][k * N_READINGS : (k + 1) * N_READINGS] = obs[i, :N_READINGS]
            if k in self.steps:
                self._identify(k, obs[i], m)
            if k < self.steps[0]:
                opening = m[s["opening"]]
                a, opening_state = self.opening.predict(obs[i][None], opening[None] if k else None)
                m[s["opening"]] = opening_state[0]
                actions[i] = a[0, 0]
            else:
                d = self._design(m[s["fit"]], m[s["x0"]], int(m[s["delay"]][0]))
                p, k0 = d.params, int(m[s["k0"]][0])
                if d.observer is None:
                    x = Controller.state_of(_With(self, p), obs[i][None])
                else:
                    f = m[s["filter"]][: d.observer.n_memory]  # (a view: the delay found may be shorter)
                    if k > k0:  # the filter forward by the last command as executed
                        f[:] = d.observer.advance(
                            np.array([k - 1]), m[s["post"]][None], f[None], m[s["last"]]
                        )[0]
                    x, post = d.observer.estimate(np.array([k]), obs[i][None], f[None], d.start)
                    m[s["post"]] = post[0]
                u = track_law(d.K, d.reference, np.array([k - k0]), x, p, p.M_max, None)
                actions[i] = np.float32(np.clip(u[0] / self.params.M_max, -1.0, 1.0))
            mem[i, 0] = k + 1
        mem = self.with_command(mem, actions)
        action = actions.reshape(n, 1)
        return (action[0] if single else action), mem

    def with_command(self, state: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The recurrent ``state`` ``(n, 1 + n_memory)`` after :meth:`predict` with the actions ``(n,)``
        the env executes instead of the ones it returned (a residual policy's composed command,
        :meth:`agents.residual.ResidualBase.executed`): the fit and the filter use what the drive was
        commanded."""
        state = np.array(state, dtype=np.float64, copy=True)
        s = self._slices
        u = np.asarray(actions, dtype=np.float32).reshape(-1).astype(np.float64) * self.params.M_max
        for i, k in enumerate(state[:, 0].astype(np.int64) - 1):  # (the step that command was for)
            m = state[i, 1:]
            if 0 <= k < self.n_history:
                m[s["commands"]][k] = u[i]
            m[s["last"]] = u[i]
        return state

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "identify_at": list(self.identify_at),
            "measured": self.measured,
            "opening": self.opening.describe(),
        }


class _With:
    """``ctrl`` seen with other design parameters (for :meth:`Controller.state_of`)."""

    def __init__(self, ctrl: Controller, params: CraneParams):
        self.task, self.target_speed, self.params = ctrl.task, ctrl.target_speed, params
