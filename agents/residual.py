"""Residual policies: the RL policy adds a correction to a classical controller's command.

Residual policy learning (Silver et al. 2018, "Residual Policy Learning"; Johannink et al. 2019,
"Residual Reinforcement Learning for Robot Control"): the executed action is

    a = clip(a_base + scale * a_policy, -1, 1)

where ``a_base`` is a classical baseline (:mod:`agents.baselines`; ``tracking`` by default: the
task's LP plan with LQR feedback, behind a Kalman filter with non-ideal sensors) and
``a_policy`` the network's output. The policy observes the env's observation with ``a_base``
appended, so it learns what to add to the base, not the whole manoeuvre. At the start of
training the network's output is close to zero and the policy *is* the base; PPO then improves
on it where the reward says so (spec §9: the plant the base was designed for is not the one it
drives).

The base is designed at every episode's start from what the controller knows, read off the
episode's first observation, so that a trained residual policy is a controller of observations
alone (:class:`agents.policy.SB3Policy`):

* an informed env (``informed=True``): the measured plant (its observation entries,
  :func:`crane_env.sensors.plant_from_entries`), as the per-plant report designs its informed
  baselines (:mod:`agents.per_plant`);
* a blind env: the nominal plant (one design shared by every episode).

One :class:`ResidualBase` serves the training env (:class:`ResidualVecEnv`, under VecNormalize
and the frame stack) and the trained policy (:class:`agents.policy.SB3Policy`): the same designs,
the same observation, the same composition. :class:`ResidualEnv` is the same for one Gymnasium env:
the wrapper that SB3's own ``PPO.load`` and ``VecNormalize.load`` take a residual model onto
(:func:`agents.policy.make_sb3_env`, :func:`agents.policy.load_sb3`).

For a task with a target angle (the move) the design takes the target, too, from the episode's
first observation: the remaining distance ``rho theta`` at rest (``MoveTask.beta_from_extra``).
A base that plans per target should plan cheaply: the move's default is ``tracking`` on the
plan of :attr:`~agents.baselines.optimal.PlanLimits.free_ends` (a table per plant, then a
mixture of two of its plans per target).

The ``residual`` hyperparameter (agents/hyperparams/*.yml) turns it on::

    residual: {base: tracking, base_kwargs: {}, scale: 0.5, warmup: 250000}

``warmup``: env steps for which only the value function learns (:func:`critic_warmup`);
``zero_init`` (true by default): the fresh policy's action head is zero (:func:`zero_action_head`);
``bound`` (``clip`` by default, or ``reflect``): how the sum is kept within the drive's limit
(:meth:`ResidualBase.compose`).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.options import check_teacher, mapping_option
from agents.rl.config import env_kwargs_of, task_of

#: The hyperparameter key and its defaults.
RESIDUAL_KEY = "residual"
DEFAULTS: dict[str, Any] = {
    "base": "tracking",
    "base_kwargs": None,
    "scale": 0.5,
    "warmup": 0,
    "zero_init": True,
    "bound": "clip",
}
#: How the composed action is kept within the drive's limit (:meth:`ResidualBase.compose`).
BOUNDS = ("clip", "reflect")
#: Hyperparameters a residual policy cannot take, and why (checked by :func:`agents.rl.trainer.resolve`).
RESIDUAL_CONFLICTS = {
    "kickstart": "the residual starts as its base: there is nothing to imitate",
    "hold_load_init": "the base holds the load: the residual starts at zero",
    "demo_starts": "the base's plan starts at rest: a start part-way through another plan derails it",
}
#: Designs kept per :class:`ResidualBase` (an informed env designs one per episode).
DESIGN_CACHE = 256


def residual_config(value: Any) -> dict[str, Any] | None:
    """The ``residual`` hyperparameter with its defaults filled in (``None``/``False``: off).

    Raises:
        ValueError: naming the key, for an unknown key, a base that is not a baseline driven
            through the env (``direct`` is not), a ``base_kwargs`` that is not a mapping or a
            ``scale`` that is not a positive finite number.
    """
    cfg = mapping_option(RESIDUAL_KEY, value, DEFAULTS)
    if cfg is None:
        return None
    from agents.baselines import teachers

    base = check_teacher(
        RESIDUAL_KEY, cfg["base"], teachers(), what="a baseline other than direct", field="base"
    )
    if cfg["base_kwargs"] is not None and not isinstance(cfg["base_kwargs"], dict):
        raise ValueError(f"{RESIDUAL_KEY}.base_kwargs must be a mapping, got {cfg['base_kwargs']!r}")
    scale = cfg["scale"]
    if (
        isinstance(scale, bool)
        or not isinstance(scale, (int, float))
        or not (math.isfinite(scale) and scale > 0)
    ):
        raise ValueError(f"{RESIDUAL_KEY}.scale must be a positive finite number, got {scale!r}")
    warmup = cfg["warmup"]
    if (
        isinstance(warmup, bool)
        or not isinstance(warmup, (int, float))
        or not (math.isfinite(warmup) and warmup >= 0)
        or warmup != int(warmup)
    ):
        raise ValueError(f"{RESIDUAL_KEY}.warmup must be a whole number of env steps >= 0, got {warmup!r}")
    if not isinstance(cfg["zero_init"], bool):
        raise ValueError(f"{RESIDUAL_KEY}.zero_init must be true or false, got {cfg['zero_init']!r}")
    if cfg["bound"] not in BOUNDS:
        raise ValueError(f"{RESIDUAL_KEY}.bound must be one of {list(BOUNDS)}, got {cfg['bound']!r}")
    return {
        "base": base,
        "base_kwargs": dict(cfg["base_kwargs"] or {}),
        "scale": float(scale),
        "warmup": int(warmup),
        "zero_init": cfg["zero_init"],
        "bound": cfg["bound"],
    }


class ResidualBase:
    """The base controller of a residual policy, per env of a batch, and the composition.

    Holds, per env, the episode's design and its memory (SB3's recurrent state of the base); an
    ``episode_start`` (or a batch of another size) designs anew from that env's observation.

    Args:
        env_id: the env the policy runs in (its registered kwargs updated with ``env_kwargs``
            give the task, the nominal plant, the target speed, the sensors and ``informed``).
        base: the baseline's name.
        base_kwargs: its design arguments.
        scale: the policy's authority: ``a = clip(a_base + scale a_policy, -1, 1)``.
    """

    n_extra = 1  #: entries appended to the observation (the base's action)

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any] | None = None,
        base: str = DEFAULTS["base"],
        base_kwargs: dict[str, Any] | None = None,
        scale: float = DEFAULTS["scale"],
        warmup: int = DEFAULTS["warmup"],
        zero_init: bool = DEFAULTS["zero_init"],
        bound: str = DEFAULTS["bound"],
    ):
        from crane_env import DEFAULT_PARAMS
        from crane_env.core.layout import obs_dim

        cfg = residual_config(
            {
                "base": base,
                "base_kwargs": base_kwargs,
                "scale": scale,
                "warmup": warmup,
                "zero_init": zero_init,
                "bound": bound,
            }
        )
        kwargs = env_kwargs_of(env_id, env_kwargs)
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs or {})
        self.task = task_of(env_id, kwargs)
        self.base, self.base_kwargs, self.scale, self.warmup = (
            cfg["base"],
            cfg["base_kwargs"],
            cfg["scale"],
            cfg["warmup"],
        )
        self.zero_init, self.bound = cfg["zero_init"], cfg["bound"]
        self.nominal = kwargs.get("params") or DEFAULT_PARAMS
        self.target_speed = kwargs.get("target_speed")
        self.sensors = kwargs.get("sensors")
        self.informed = bool(kwargs.get("informed", False))
        self.n_task_obs = obs_dim(self.task)
        self.design_failures = 0  #: episodes whose design failed (driven by the nominal design instead)
        self._designs: OrderedDict = OrderedDict()
        self._ctrl: list = []
        self._state: np.ndarray | None = None
        self.design(None)  # (the nominal design: fails here, naming the base, if it cannot be built at all)

    def config(self) -> dict[str, Any]:
        """The ``residual`` hyperparameter this base was built from."""
        return {
            "base": self.base,
            "base_kwargs": dict(self.base_kwargs),
            "scale": self.scale,
            "warmup": self.warmup,
            "zero_init": self.zero_init,
            "bound": self.bound,
        }

    # ------------------------------------------------------------------ designs
    def design(self, observation: np.ndarray | None):
        """The base designed from one raw observation (the measured plant of an informed env; the
        nominal plant for a blind env or ``None``; the target angle of a move from its remaining
        distance over the design plant's ``rho``, 90 degrees for ``None``), cached. A measured plant that
        cannot be read or designed for is replaced by the nominal one (counted in
        :attr:`design_failures`), with the target the same reading gives on it."""
        from crane_env.core.layout import OBS_DIM
        from crane_env.sensors import PLANT_ENTRIES, plant_from_entries

        p = self.nominal
        if self.informed and observation is not None:
            entries = np.asarray(observation)[self.n_task_obs : self.n_task_obs + len(PLANT_ENTRIES)]
            try:
                p = plant_from_entries(entries, self.nominal)
            except ValueError:
                self.design_failures += 1
        extra = (
            None
            if observation is None
            else np.asarray(observation, dtype=np.float64)[OBS_DIM : self.n_task_obs]
        )

        # (at the episode's start: beta = 0, so the task frame's beta is -theta; rho: q's)
        def target(q) -> float:
            if not self.task.target_position:
                return 0.0
            return math.pi / 2 if extra is None else float(-self.task.beta_from_extra(extra, q))

        try:
            return self._designed(p, target(p), p is not self.nominal)
        except ValueError:
            if p is not self.nominal:
                self.design_failures += 1
                try:
                    return self._designed(self.nominal, target(self.nominal), False)
                except ValueError as nominal_exc:
                    exc = nominal_exc
            raise ValueError(f"residual: the base {self.base!r} cannot be designed ({exc})") from None

    def _designed(self, p, theta: float, measured: bool = False):
        from agents.baselines import design_kwargs, make_baseline

        key = (p, theta, measured)
        if key in self._designs:
            self._designs.move_to_end(key)
            return self._designs[key]
        ctrl = make_baseline(
            self.base,
            p,
            target_speed=self.target_speed,
            task=self.task,
            sensors=self.sensors,
            theta=theta,
            **design_kwargs(self.base, measured),
            **self.base_kwargs,
        )
        self._designs[key] = ctrl
        if len(self._designs) > DESIGN_CACHE:
            self._designs.popitem(last=False)
        return ctrl

    # ------------------------------------------------------------------ actions
    def actions(self, observation: np.ndarray, episode_start: np.ndarray | None = None) -> np.ndarray:
        """The base's actions ``(n,)`` (or a scalar for one observation) for raw observations.

        Args:
            episode_start: ``(n,)``; those envs start an episode (a new design, fresh memory).
                A first call, or a batch of another size, starts every env.
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs[None] if single else obs
        n = obs.shape[0]
        start = (
            np.zeros(n, dtype=bool)
            if episode_start is None
            else np.asarray(episode_start, dtype=bool).reshape(n)
        )
        if len(self._ctrl) != n:
            self._ctrl, self._state, start = [None] * n, None, np.ones(n, dtype=bool)
        ctrl = list(self._ctrl)
        for i in np.flatnonzero(start):
            ctrl[i] = self.design(obs[i])
        out = np.empty(n, dtype=np.float32)
        new_state: list = [None] * n
        groups: dict[int, list[int]] = {}
        for i, c in enumerate(ctrl):
            groups.setdefault(id(c), []).append(i)
        for idx in groups.values():
            c = ctrl[idx[0]]
            state = None if self._state is None else self._state[idx]
            a, s = c.predict(obs[idx], state, start[idx])
            out[idx] = np.asarray(a, dtype=np.float32).reshape(-1)
            for j, i in enumerate(idx):
                new_state[i] = s[j]
        self._ctrl, self._state = ctrl, np.stack(new_state)
        return out[0] if single else out

    def executed(self, actions: np.ndarray) -> None:
        """Tell the bases the actions ``(n,)`` the env executes (the composed ones, :meth:`compose`), after
        :meth:`actions`: a base that keeps its commands (its ``with_command``: ``adaptive``'s fit and
        filter) keeps these instead of its own. The other bases do not look back at their commands."""
        a = np.asarray(actions, dtype=np.float32).reshape(-1)
        for i, c in enumerate(self._ctrl):
            if hasattr(c, "with_command"):
                self._state[i] = c.with_command(self._state[i : i + 1], a[i : i + 1])[0]

    def look(self, i: int, observation: np.ndarray) -> float:
        """Env ``i``'s base action for one raw observation within its episode, memory kept as it is."""
        obs = np.asarray(observation, dtype=np.float32)[None]
        a, _ = self._ctrl[i].predict(obs, self._state[i : i + 1], np.zeros(1, dtype=bool))
        return float(np.asarray(a).reshape(-1)[0])

    def augment(self, observation: np.ndarray, base_action: np.ndarray) -> np.ndarray:
        """The policy's observation: the env's with the base's action appended (float32)."""
        obs = np.asarray(observation, dtype=np.float32)
        b = np.asarray(base_action, dtype=np.float32).reshape((*obs.shape[:-1], 1))
        return np.concatenate([obs, b], axis=-1)

    def compose(self, base_action: np.ndarray, policy_action: np.ndarray) -> np.ndarray:
        """The executed action, shaped like ``policy_action``: ``x = a_base + scale a_policy``, then
        ``clip(x, -1, 1)`` (``bound: clip``) or ``x`` reflected at the limits, ``sign(x) (2 - |x|)``
        beyond them (``bound: reflect``, then clipped).

        Why ``reflect``: where the base saturates (a time-optimal plan's full torque), clipping makes
        the return flat in the residual on one side: exploration that would exceed the limit costs
        nothing, exploration below it costs time, so the policy gradient pushes the mean residual
        outward there without bound (the clipped-action bias of Fujita and Maeda 2018, "Clipped
        Action Policy Gradient"), and the push spreads to the unsaturated states nearby. Reflected,
        a residual past the limit lowers the command as much as one below it: no one-sided push."""
        a = np.asarray(policy_action, dtype=np.float32)
        b = np.asarray(base_action, dtype=np.float32).reshape(a.shape)
        x = b + self.scale * a
        if self.bound == "reflect":
            x = np.where(x > 1.0, 2.0 - x, np.where(x < -1.0, -2.0 - x, x))
        return np.clip(x, -1.0, 1.0).astype(np.float32)


class ResidualEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A Gymnasium env driven through a residual policy's base: what the policy was trained on,
    one env at a time (the single-env twin of :class:`ResidualVecEnv`), so that SB3's own
    ``PPO.load`` and ``VecNormalize.load`` take a residual model onto ``DummyVecEnv([lambda: env])``.

    Its observations are the env's with the base's action appended (:meth:`ResidualBase.augment`;
    ``observation_space`` one entry longer, that entry in ``[-1, 1]``); its actions are the network's
    (``Box(-1, 1, (1,))``), turned into the command the env executes, ``base + scale * action`` kept
    within the drive's limit as the training did (:meth:`ResidualBase.compose`, the ``bound`` of the
    model's ``residual`` hyperparameter). Each step's ``info`` carries ``base_action`` and
    ``command`` (the executed action, ``(1,)``). The base is designed anew at every reset from the
    episode's first observation. The wrapper of a shipped or trained model, with its base from the
    model's card: :func:`agents.policy.make_sb3_env`.

    Args:
        env: a single env of the base's task (``gymnasium.make(base.env_id, ...)``).
        base: the residual policy's base (:func:`agents.policy.residual_of` reads it off a card),
            or the arguments of one (a mapping: ``env_id``, ``env_kwargs`` and the ``residual``
            hyperparameter's keys; what the env's ``spec`` records, so that ``env.spec.make()``
            builds a twin with a base of its own).
    """

    def __init__(self, env: gym.Env, base: ResidualBase | dict[str, Any]):
        if not isinstance(base, ResidualBase):
            base = ResidualBase(**base)
        gym.utils.RecordConstructorArgs.__init__(
            self, base={"env_id": base.env_id, "env_kwargs": base.env_kwargs, **base.config()}
        )
        super().__init__(env)
        space = env.observation_space
        n = int(base.n_extra)
        low = np.concatenate([space.low, -np.ones(n)]).astype(np.float32)
        high = np.concatenate([space.high, np.ones(n)]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.base = base
        self._base_action = np.zeros(1, dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._base_action = self.base.actions(np.asarray(obs)[None], np.ones(1, dtype=bool))
        return self.base.augment(obs, self._base_action[0]), info

    def step(self, action):
        base_action = self._base_action
        command = self.base.compose(base_action, np.reshape(np.asarray(action, dtype=np.float32), (1,)))
        self.base.executed(command)
        obs, reward, terminated, truncated, info = self.env.step(command)
        info = {**info, "base_action": base_action.copy(), "command": command}
        self._base_action = self.base.actions(np.asarray(obs)[None], np.zeros(1, dtype=bool))
        return self.base.augment(obs, self._base_action[0]), reward, terminated, truncated, info


def _vec_env_wrapper():
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ResidualVecEnv(VecEnvWrapper):
        """An SB3 VecEnv whose actions are residuals on :class:`ResidualBase`'s and whose
        observations carry the base's action (the training env of a residual policy; terminal
        observations are augmented with the base's action at them, for SB3's bootstrapping)."""

        def __init__(self, venv, base: ResidualBase):
            space = venv.observation_space
            low = np.concatenate([space.low, [-1.0]]).astype(np.float32)
            high = np.concatenate([space.high, [1.0]]).astype(np.float32)
            super().__init__(venv, observation_space=spaces.Box(low, high, dtype=np.float32))
            self.base = base
            self._base_action = np.zeros(venv.num_envs, dtype=np.float32)

        def reset(self):
            obs = self.venv.reset()
            self._base_action = self.base.actions(obs, np.ones(self.num_envs, dtype=bool))
            return self.base.augment(obs, self._base_action)

        def step_async(self, actions: np.ndarray) -> None:
            executed = self.base.compose(self._base_action[:, None], np.reshape(actions, (self.num_envs, 1)))
            self.base.executed(executed[:, 0])
            self.venv.step_async(executed)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            for i in np.flatnonzero(dones):
                term = infos[i].get("terminal_observation")
                if term is not None:  # (the base's action there, with the memory of the episode that ended)
                    infos[i]["terminal_observation"] = self.base.augment(term, self.base.look(int(i), term))
            self._base_action = self.base.actions(obs, dones)
            return self.base.augment(obs, self._base_action), rewards, dones, infos

    return ResidualVecEnv


def zero_action_head(model) -> None:
    """Zero the policy's action head (weights and bias): a fresh residual policy's mean action is
    then exactly zero, so it starts as its base (``zero_init``; SB3's own initialisation, gain
    0.01, leaves a small state-dependent output that already moves the base's yardsticks)."""
    import torch as th

    with th.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()


def critic_warmup(steps: int):
    """An SB3 callback that keeps the actor (its network, action head and ``log_std``) frozen for the
    first ``steps`` env steps: the value function learns the base's returns before its advantages
    move the policy (otherwise PPO's first updates, on a random critic, walk the residual away from
    its base)."""
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback

    class CriticWarmup(BaseCallback):
        def _actor(self):
            pol = self.model.policy
            params = [*pol.mlp_extractor.policy_net.parameters(), *pol.action_net.parameters()]
            return params + (
                [pol.log_std] if isinstance(getattr(pol, "log_std", None), th.nn.Parameter) else []
            )

        def _on_training_start(self) -> None:
            self._set(self.model.num_timesteps >= steps)

        def _on_rollout_end(self) -> None:
            self._set(self.model.num_timesteps >= steps)

        def _set(self, trainable: bool) -> None:
            for p in self._actor():
                p.requires_grad_(trainable)

        def _on_step(self) -> bool:
            return True

    return CriticWarmup()


def residual_vec_env(venv, base: ResidualBase):
    """``venv`` (an SB3 VecEnv of the base's env) driven through ``base`` (:class:`ResidualVecEnv`)."""
    return _vec_env_wrapper()(venv, base)


def explored_returns(
    env_id: str,
    base: str = "tracking",
    base_kwargs: dict[str, Any] | None = None,
    sigma: float = 0.1,
    episodes: int = 256,
    scale: float = DEFAULTS["scale"],
    seed: int = 0,
) -> dict[str, float]:
    """A zero residual policy on ``base`` as PPO explores it: the residual drawn ``clip(sigma eps, -1,
    1)``, ``eps ~ N(0, 1)`` per step (``sigma`` the policy's ``exp(log_std)``), composed with the base
    (:meth:`ResidualBase.compose`), over ``episodes`` episodes of ``env_id`` at once. The expected
    return of the stochastic policy is what PPO climbs; the deterministic one's is what is judged
    (``bench/bench_smoothing.py``, docs/experiments.md "Why a residual policy walked away").

    Returns:
        ``mean_return`` (undiscounted), ``usable`` (the fraction of usable episodes) and
        ``median_ttu`` (the median ``time_to_usable`` [s], ``inf`` if most never were).

    Raises:
        ValueError: for ``sigma < 0`` or ``episodes < 1``.
    """
    from agents.rl.envs import make_vec_env

    if not (math.isfinite(sigma) and sigma >= 0) or int(episodes) < 1:
        raise ValueError(
            f"explored_returns: sigma must be >= 0 and episodes >= 1, got {sigma!r} and {episodes!r}"
        )
    n = int(episodes)
    rb = ResidualBase(env_id, base=base, base_kwargs=base_kwargs, scale=scale)
    venv = residual_vec_env(make_vec_env(env_id, n, seed=seed, env_kwargs={"episode_yardsticks": True}), rb)
    rng = np.random.default_rng(seed)
    venv.reset()
    ret, ended, ttu = np.zeros(n), np.zeros(n, dtype=bool), np.full(n, math.inf)
    while not ended.all():
        act = np.clip(sigma * rng.standard_normal((n, 1)), -1.0, 1.0).astype(np.float32)
        _, r, dones, infos = venv.step(act)
        live = ~ended
        ret[live] += r[live]
        for i in np.flatnonzero(dones & live):
            t = infos[i]["yardsticks"]["time_to_usable"]
            ttu[i] = t if math.isfinite(t) else math.inf
        ended |= dones
    venv.close()
    return {
        "mean_return": float(ret.mean()),
        "usable": float(np.isfinite(ttu).mean()),
        "median_ttu": float(np.median(ttu)),
    }
