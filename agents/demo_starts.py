"""Demonstration starts: training episodes that begin part-way through a teacher's start-up.

The time-optimal start (spec §4, the LP limit) is a bang-bang manoeuvre: full torque, a
brake that lets the payload swing out to about 2 m, full torque again. A policy that explores
with small Gaussian steps from rest finds the gentle "lean and release" starts first (offsets
stay near the quasi-static lean) and stays there, some 2x slower. Starting a share of the
training episodes from states that a good start passes through (Salimans & Chen 2018,
"Learning Montezuma's Revenge from a Single Demonstration"; Nair et al. 2018) shows the agent
how the fast manoeuvre ends, and the value of those states then draws the start from rest
towards them.

Only the start-state distribution changes: the reward, the dynamics and the action taken
in every training step stay the agent's own (PPO remains on-policy), and evaluation always
starts from rest. The teacher's actions are never imitated.

:func:`demo_states` computes the states; the envs draw from them at each reset (their
``start_states`` and ``start_fraction`` arguments: :class:`crane_env.env.SlewCraneEnv` and the
native vector env alike); ``agents.rl.envs.make_vec_env`` passes them for the ``demo_starts``
hyperparameter.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from agents.options import check_teacher, mapping_option
from agents.rl.config import EvalCase, env_kwargs_of, eval_cases

#: The hyperparameter key (agents/hyperparams/*.yml) and its defaults.
DEMO_KEY = "demo_starts"
DEFAULTS = {"teacher": "optimal", "fraction": 0.5, "teacher_kwargs": None, "plants": 0}
#: Seed of the first demonstration plant (``plants > 0``; evaluation plants use 10_000 on, held-out ones other
#: seeds).
DEMO_PLANT_SEED = 90_000
#: The teacher-free choice: states reached by random piecewise-constant commands ("exploring starts").
RANDOM = "random"


def demo_config(value: Any) -> dict[str, Any] | None:
    """The ``demo_starts`` hyperparameter as ``{teacher, fraction, teacher_kwargs}`` (``None``/``False``:
    off).

    ``teacher_kwargs`` go to the teacher's constructor, e.g. ``{limits: {offset: 1.2}}`` for the
    LP plan under a swing limit (:class:`agents.baselines.optimal.PlanLimits`).
    """
    cfg = mapping_option(DEMO_KEY, value, DEFAULTS)
    if cfg is None:
        return None
    fraction = cfg["fraction"]
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0.0 <= fraction <= 1.0:
        raise ValueError(f"{DEMO_KEY}.fraction must be a number in [0, 1], got {fraction!r}")
    from agents.baselines import teachers

    what = f"a torque-commanded baseline or {RANDOM!r}"
    teacher = check_teacher(DEMO_KEY, cfg["teacher"], teachers(), also=(RANDOM,), what=what)
    plants = cfg["plants"]
    if isinstance(plants, bool) or not isinstance(plants, int) or not 0 <= plants <= 1000:
        raise ValueError(f"{DEMO_KEY}.plants must be an integer in [0, 1000], got {plants!r}")
    if plants and teacher == RANDOM:
        raise ValueError(
            f"{DEMO_KEY}.plants needs a teacher (not {RANDOM!r}): the states of each plant's own start"
        )
    return {
        "teacher": teacher,
        "fraction": float(fraction),
        "teacher_kwargs": cfg["teacher_kwargs"],
        "plants": plants,
    }


def demo_states(
    env_id: str,
    env_kwargs: dict[str, Any] | None,
    teacher: str = "optimal",
    teacher_kwargs: dict[str, Any] | None = None,
) -> np.ndarray:
    """The plant states ``(K, 9)`` (in the task frame) after each control step of the teacher's
    episode from the task's start, up to the step at which it becomes usable (spec §4, §8), on the
    env's nominal plant; for the move, of the teacher's moves to each of
    :data:`agents.rl.config.EVAL_ANGLES`."""
    return demo_library(env_id, env_kwargs, teacher, teacher_kwargs)[0]


def demo_library(
    env_id: str,
    env_kwargs: dict[str, Any] | None,
    teacher: str = "optimal",
    teacher_kwargs: dict[str, Any] | None = None,
    plants: int = 0,
) -> tuple[np.ndarray, list | None]:
    """The states of :func:`demo_states` and their plants: with ``plants = 0`` the nominal plant's
    (plants ``None``: any episode may start from them); else the teacher's starts on ``plants``
    plants drawn as the (randomised) env draws them (seeds from :data:`DEMO_PLANT_SEED`), each
    teacher designed for its plant (a per-plant LP teacher), with one plant per state (the env's
    ``start_plants``: an episode that starts from a state runs its plant)."""
    import gymnasium as gym

    from agents.evaluation import nominal_env_id

    kwargs = {
        k: v
        for k, v in env_kwargs_of(env_id, env_kwargs).items()
        if k not in ("randomize", "param_ranges", "sensors", "informed")
    }
    nominal_id = nominal_env_id(env_id)
    env = gym.make(nominal_id, **kwargs).unwrapped  # the teacher's episodes (true states: no sensors needed)
    if teacher == RANDOM:
        env.reset(seed=0)
        return _random_states(env), None
    angles = [c.angle for c in eval_cases(nominal_id, 1, 0)]
    if not plants:
        return np.asarray(
            _teacher_states(env, [EvalCase(env.config.params, a) for a in angles], teacher, teacher_kwargs)
        ), None
    drawer = gym.make(
        env_id, **{k: v for k, v in env_kwargs_of(env_id, env_kwargs).items() if k == "param_ranges"}
    ).unwrapped
    states, owners = [], []
    for j in range(plants):
        drawer.reset(seed=DEMO_PLANT_SEED + j)
        plant = drawer.params
        got = _teacher_states(env, [EvalCase(plant, a) for a in angles], teacher, teacher_kwargs)
        states += got
        owners += [plant] * len(got)
    drawer.close()
    return np.asarray(states), owners


def _teacher_states(
    env, cases: list, teacher: str, teacher_kwargs: dict[str, Any] | None
) -> list[np.ndarray]:
    """The task-frame states of the teacher's episodes of ``cases`` (each on its plant) up to where each
    becomes usable."""
    from agents.baselines import make_baseline

    out = []
    for case in cases:
        obs, _ = env.reset(seed=0, options={**dataclasses.asdict(case.plant), **(case.options or {})})
        controller = make_baseline(
            teacher, env.params, task=env.task, theta=case.theta, **(teacher_kwargs or {})
        )
        states, state, start = [], None, np.ones(1, dtype=bool)
        for _ in range(env.config.n_steps):
            action, state = controller.predict(obs, state, start, deterministic=True)
            start = np.zeros(1, dtype=bool)
            obs, _, terminated, truncated, _ = env.step(action)
            states.append(env.frame_state)
            if terminated or truncated:
                break
        usable = env.yardsticks()["time_to_usable"]
        k = len(states) if usable is None else max(1, round(usable / env.config.dt))
        out += states[:k]
    return out


def _random_states(env, episodes: int = 64, seconds: float = 8.0, seed: int = 0) -> np.ndarray:
    """States reached from rest by random commands held 0.2-1 s each: every 5th control step
    while both rope angles stay below half the sway limit, at speeds of -0.2 to 1.3 ``omega*``."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(episodes):
        env.reset()
        k, n = 0, round(seconds / env.config.dt)
        while k < n:
            a = np.array([rng.uniform(-1.0, 1.0)], dtype=np.float32)
            for _ in range(int(rng.integers(4, 21))):
                _, _, terminated, _, info = env.step(a)
                k += 1
                if (
                    terminated
                    or max(abs(info["d_g"]) / env.params.l1, abs(info["d_p"] - info["d_g"]) / env.params.l)
                    > 0.25
                ):
                    k = n
                    break
                if k % 5 == 0 and -0.2 <= info["crane_speed"] / env.target_speed <= 1.3:  # near the task
                    states.append(env.frame_state)
    return np.asarray(states)
