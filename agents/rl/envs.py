"""The training envs of a run: :func:`make_vec_env`, an SB3 ``VecEnv`` of a SlewCrane env."""

from __future__ import annotations

from typing import Any

from agents.demo_starts import demo_config, demo_library
from agents.rl.config import VEC_ENV_KINDS, env_kwargs_of, task_of


def make_vec_env(
    env_id: str,
    n_envs: int,
    kind: str = "native",
    seed: int = 0,
    env_kwargs: dict | None = None,
    demo_starts: Any = None,
):
    """An SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id``, monitored (episode returns and lengths).

    ``native`` is the numpy-batched :class:`crane_env.vector_env.SlewCraneSB3VecEnv`; ``dummy`` and
    ``subproc`` wrap single ``gymnasium.make`` envs in SB3's DummyVecEnv / SubprocVecEnv.
    ``demo_starts`` (``{teacher, fraction}``, see :mod:`agents.demo_starts`) starts that share of
    the episodes part-way through the teacher's start-up (training envs only).
    """
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    import crane_env  # noqa: F401  (registers the envs)

    if kind not in VEC_ENV_KINDS:
        raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {kind!r}")
    if int(n_envs) < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs!r}")
    demo = demo_config(demo_starts)
    if demo is not None:  # the envs' start_states (crane_env.env.SlewCraneEnv)
        states, plants = demo_library(
            env_id, env_kwargs, demo["teacher"], demo["teacher_kwargs"], demo["plants"]
        )
        env_kwargs = {**(env_kwargs or {}), "start_states": states, "start_fraction": demo["fraction"]}
        if plants is not None:
            env_kwargs["start_plants"] = plants
    kwargs = env_kwargs_of(env_id, env_kwargs)
    if kind == "native":
        from crane_env.vector_env import SlewCraneSB3VecEnv

        kwargs["task"] = task_of(env_id, kwargs)
        return VecMonitor(SlewCraneSB3VecEnv(int(n_envs), seed=seed, **kwargs))
    cls = DummyVecEnv if kind == "dummy" else SubprocVecEnv
    # "crane_env:<id>": gym.make imports crane_env (which registers the envs) in a subprocess worker too
    qualified = env_id if ":" in env_id else f"crane_env:{env_id}"
    return sb3_make_vec_env(qualified, n_envs=int(n_envs), seed=seed, vec_env_cls=cls, env_kwargs=env_kwargs)


def horizon_terminal(venv):
    """``venv`` with the episodes' horizon marked terminal for the learner (the ``horizon_terminal``
    hyperparameter): SB3's on-policy algorithms add ``gamma V(terminal observation)`` to the last
    reward of a truncated episode (``TimeLimit.truncated``); the aligned reward's settlement closes
    the account at the horizon (its return is ``-time_to_usable``), so nothing comes after it."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class HorizonIsTerminal(VecEnvWrapper):
        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            for info in infos:
                info["TimeLimit.truncated"] = False
            return obs, rewards, dones, infos

    return HorizonIsTerminal(venv)


def set_point_entry(env_id: str, env_kwargs: dict | None = None) -> int:
    """The observation entry of ``env_id``'s set-point (manual mode, spec §10: ``set_point``).

    Raises:
        ValueError: for an env whose task has no set-point in its observation.
    """
    from crane_env.core.layout import OBS_DIM

    task = task_of(env_id, env_kwargs_of(env_id, env_kwargs))
    names = [e.name for e in getattr(task, "extra_obs", ())]
    if not task.segmented or "set_point" not in names:
        raise ValueError(f"segment_terminal: {env_id} has no segments (only manual mode has; spec §10)")
    return OBS_DIM + names.index("set_point")


def segment_terminal(venv, entry: int):
    """``venv`` with each segment's end marked terminal for the learner (the ``segment_terminal``
    hyperparameter; manual mode, spec §10): the aligned reward settles a segment at the step where it
    ends (its return is ``-settle_time``), and the next segment's set-point is a draw the policy never
    sees coming, so a return that runs on past the end only adds that draw's jump in the potential.
    The step after which the observation's set-point (entry ``entry``) changes ends the learner's
    episode there (``dones`` true, no bootstrap); the env itself runs on."""
    import numpy as np
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class SegmentIsTerminal(VecEnvWrapper):
        def reset(self):
            obs = self.venv.reset()
            self._level = np.array(obs[:, entry], copy=True)
            return obs

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            level = obs[:, entry]  # (a finished env's: its next episode's first, after the autoreset)
            ended = (level != self._level) & ~dones
            self._level = np.array(level, copy=True)
            return obs, rewards, dones | ended, infos  # (no terminal_observation: SB3 bootstraps nothing)

    return SegmentIsTerminal(venv)


def learner_view(venv, hp: dict[str, Any], env_id: str, env_kwargs: dict | None = None):
    """``venv`` as the learner sees it: :func:`horizon_terminal` and :func:`segment_terminal` where the
    hyperparameters ``hp`` ask for them (the training env and its eval env alike, so that
    ``sync_envs_normalization`` finds the same wrappers)."""
    if hp.get("horizon_terminal"):
        venv = horizon_terminal(venv)
    if hp.get("segment_terminal"):
        venv = segment_terminal(venv, set_point_entry(env_id, env_kwargs))
    return venv
