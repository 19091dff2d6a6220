"""Kickstarting: the fresh policy imitates a classical teacher (DAgger) before RL fine-tunes it.

Why: the fast starts are bang-bang manoeuvres that swing the payload out and catch it again
(the LP plan, spec §4). PPO that explores from rest with Gaussian noise settles on gentle
"lean and release" starts near 2x the LP limit and, within a training budget of minutes,
does not find the manoeuvre or learn to finish it precisely (see README, "Training").
Imitation gives the policy the manoeuvre; PPO then optimises it on the reward (on-policy, from
the policy's own actions), and the run keeps the best evaluated model. Off by default: in the
measured runs the imitated policy was usable at 4.8-4.9 s but chattered, and PPO's fine-tuning
degraded it within 1 M steps (README, "Training"); demonstration starts
(:mod:`agents.demo_starts`) are the default instead.

The recipe (Ross et al. 2011, DAgger; Schmitt et al. 2018, "Kickstarting"):

1. roll out ``episodes`` episodes in the native vector env, every action from the teacher
   (iteration 0) or from the student (later iterations), plus a little action noise;
2. label every visited state with the teacher's action (the teacher is a state feedback:
   :class:`agents.baselines.tracking.TrackingPlan` by default, so any state has a label);
3. fit the policy's mean action to all labels so far (mean squared error, Adam);
4. repeat ``iterations`` times; then fit the value function to the discounted returns of the
   student's own rollouts (so that PPO's first advantages are not noise) and set the policy's
   exploration noise to ``log_std``.

The observation statistics of ``VecNormalize`` are initialised from the visited states, so the
policy and PPO see the same normalised inputs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents.options import check_teacher, mapping_option
from agents.rl.config import env_kwargs_of, task_of

#: The hyperparameter key (agents/hyperparams/*.yml) and its defaults.
KICK_KEY = "kickstart"
DEFAULTS: dict[str, Any] = {
    "teacher": "tracking",
    "teacher_kwargs": None,
    "iterations": 4,
    "episodes": 32,
    "noise": 0.05,
    "epochs": 30,
    "batch_size": 512,
    "learning_rate": 1e-3,
    "value_epochs": 100,
    "value_learning_rate": 3e-3,
    "log_std": -2.3,
}


def kick_config(value: Any) -> dict[str, Any] | None:
    """The ``kickstart`` hyperparameter with its defaults filled in (``None``/``False``: off)."""
    cfg = mapping_option(KICK_KEY, value, DEFAULTS)
    if cfg is None:
        return None
    from agents.baselines import teachers

    what = "a feedback baseline (tracking, lqr, zv, zvd, ei)"
    cfg["teacher"] = check_teacher(KICK_KEY, cfg["teacher"], teachers(feedback=True), what=what)
    for name in ("iterations", "episodes", "epochs", "batch_size", "value_epochs"):
        v = cfg[name]
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name in ("value_epochs",) else 1):
            raise ValueError(f"{KICK_KEY}.{name} must be a positive integer, got {v!r}")
    for name in ("noise", "learning_rate", "value_learning_rate", "log_std"):
        v = cfg[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{KICK_KEY}.{name} must be a finite number, got {v!r}")
    if cfg["noise"] < 0 or cfg["learning_rate"] <= 0 or cfg["value_learning_rate"] <= 0:
        raise ValueError(f"{KICK_KEY}.noise must be >= 0 and the learning rates > 0")
    return cfg


def _rollouts(envs, teacher, student, episodes: int, noise: float, rng: np.random.Generator):
    """Raw observations, teacher labels and rewards of ``episodes`` episodes, ``(E, T, ...)``;
    the executed action is the teacher's (``student is None``) or the student's, plus noise."""
    n = envs.num_envs
    obs_all, lab_all, rew_all = [], [], []
    for _ in range(-(-episodes // n)):
        obs, _ = envs.reset(seed=int(rng.integers(2**31)))
        state, start = None, np.ones(n, dtype=bool)
        O, A, R = [], [], []
        done = np.zeros(n, dtype=bool)
        while not done.all():
            label, state = teacher.predict(obs, state, start, deterministic=True)
            start = np.zeros(n, dtype=bool)
            act = label if student is None else student(obs)
            act = np.clip(act + noise * rng.standard_normal(act.shape), -1.0, 1.0).astype(np.float32)
            O.append(np.array(obs, dtype=np.float32))
            A.append(label.reshape(n, 1))
            obs, r, terminated, truncated, _ = envs.step(act)
            R.append(np.where(done, 0.0, r))
            done |= terminated | truncated
        obs_all.append(np.stack(O, 1))
        lab_all.append(np.stack(A, 1))
        rew_all.append(np.stack(R, 1))
    return (
        np.concatenate(obs_all)[:episodes],
        np.concatenate(lab_all)[:episodes],
        np.concatenate(rew_all)[:episodes],
    )


def kickstart(
    model, venv, env_id: str, env_kwargs: dict[str, Any] | None, cfg: dict[str, Any], seed: int = 0
) -> dict[str, Any]:
    """Imitate ``cfg["teacher"]`` with ``model``'s policy (on-policy SB3 algorithms: PPO, A2C, TRPO).

    Args:
        venv: the training env; its ``VecNormalize`` (if any) gets observation statistics.

    Returns:
        a report (imitation loss per iteration, value loss, samples).
    """
    import torch as th
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.baselines import make_baseline
    from crane_env.vector_env import SlewCraneVectorEnv

    pol = model.policy
    if not hasattr(pol, "action_net"):
        raise ValueError("kickstart needs an on-policy algorithm with a Gaussian policy (ppo, a2c, trpo)")
    kwargs = env_kwargs_of(env_id, env_kwargs)
    task = task_of(env_id, kwargs)
    if task.target_position:  # (one teacher per target angle; the envs draw theirs)
        raise ValueError(f"kickstart supports the tasks without a target angle, not {env_id}")
    envs = SlewCraneVectorEnv(min(int(cfg["episodes"]), 64), **{**kwargs, "task": task})
    teacher = make_baseline(cfg["teacher"], kwargs.get("params"), task=task, **cfg["teacher_kwargs"])
    norm = venv if isinstance(venv, VecNormalize) else None
    rng = np.random.default_rng(seed)
    device = pol.device

    def normalise(o: np.ndarray) -> np.ndarray:
        return norm.normalize_obs(o) if norm is not None and norm.norm_obs else o

    def student(o: np.ndarray) -> np.ndarray:
        with th.no_grad():
            return (
                pol.get_distribution(th.as_tensor(normalise(o), device=device))
                .distribution.mean.cpu()
                .numpy()
            )

    actor = [*pol.mlp_extractor.policy_net.parameters(), *pol.action_net.parameters()]
    if not pol.share_features_extractor:
        actor += list(pol.pi_features_extractor.parameters())
    opt = th.optim.Adam(actor, lr=float(cfg["learning_rate"]))
    O_data, A_data, losses = [], [], []
    for it in range(int(cfg["iterations"])):
        O, A, R = _rollouts(
            envs, teacher, None if it == 0 else student, int(cfg["episodes"]), float(cfg["noise"]), rng
        )
        O_data.append(O.reshape(-1, O.shape[-1]))
        A_data.append(A.reshape(-1, 1))
        if it == 0 and norm is not None and norm.norm_obs:
            norm.obs_rms.update(O_data[0].astype(np.float64))
        X = th.as_tensor(normalise(np.concatenate(O_data)), device=device)
        Y = th.as_tensor(np.concatenate(A_data), device=device)
        losses.append(_fit(lambda x: pol.get_distribution(x).distribution.mean, X, Y, opt, cfg, rng))
    # the value function: discounted returns of the student's own rollouts (the tail bootstrapped
    # as if the last reward went on forever: the start is over by then)
    O, _, R = _rollouts(envs, teacher, student, int(cfg["episodes"]), 0.0, rng)
    gamma = float(model.gamma)
    G = np.empty_like(R)
    tail = R[:, -1] / (1.0 - gamma)
    for t in range(R.shape[1] - 1, -1, -1):
        tail = R[:, t] + gamma * tail
        G[:, t] = tail
    value_params = [*pol.mlp_extractor.value_net.parameters(), *pol.value_net.parameters()]
    if not pol.share_features_extractor:
        value_params += list(pol.vf_features_extractor.parameters())
    vopt = th.optim.Adam(value_params, lr=float(cfg["value_learning_rate"]))
    X = th.as_tensor(normalise(O.reshape(-1, O.shape[-1])), device=device)
    Y = th.as_tensor(G.reshape(-1, 1), dtype=th.float32, device=device)
    v_loss = (
        _fit(lambda x: pol.predict_values(x), X, Y, vopt, {**cfg, "epochs": cfg["value_epochs"]}, rng)
        if cfg["value_epochs"]
        else None
    )
    with th.no_grad():
        pol.log_std.fill_(float(cfg["log_std"]))
    envs.close()
    return {
        "teacher": cfg["teacher"],
        "imitation_mse": losses,
        "value_mse": v_loss,
        "samples": int(sum(len(a) for a in A_data)),
    }


def _fit(predict, X, Y, opt, cfg: dict[str, Any], rng: np.random.Generator) -> float:
    """Mean squared error of ``predict(X)`` against ``Y``, minimised for ``cfg["epochs"]`` epochs; the last
    epoch's loss."""
    import torch as th

    n, bs = len(X), int(cfg["batch_size"])
    last = float("nan")
    for _ in range(int(cfg["epochs"])):
        perm = th.as_tensor(rng.permutation(n), device=X.device)
        total = 0.0
        for i in range(0, n, bs):
            idx = perm[i : i + bs]
            loss = th.mean((predict(X[idx]) - Y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        last = total / n
    return last
