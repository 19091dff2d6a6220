"""The Stable-Baselines3 ``VecEnv`` of the vector env: :class:`SlewCraneSB3VecEnv` (imports SB3 and torch).

Same-step autoreset, ``terminal_observation`` and ``TimeLimit.truncated`` as SB3 expects, on the
numpy-batched core of :class:`~crane_env.vector_env.SlewCraneVectorEnv`. Import it from here or as
``crane_env.SlewCraneSB3VecEnv`` (on first access, so that ``import crane_env`` does not import SB3).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from . import metrics
from .core.step import INFO_KEYS as _INFO_KEYS
from .vector_env import _PER_ENV, SlewCraneVectorEnv

__all__ = ["SlewCraneSB3VecEnv"]


def _yardstick_dict(table: Mapping[str, np.ndarray], i: int) -> dict[str, float]:
    return metrics.to_info({name: v[i] for name, v in table.items() if not name.startswith("_")})


class SlewCraneSB3VecEnv(VecEnv):
    """A Stable-Baselines3 ``VecEnv`` of ``num_envs`` SlewCrane envs, numpy-batched.

    Same-step autoreset as SB3 expects: when an episode ends, the returned observation is
    the next episode's first, and ``infos[i]`` holds the final step's info plus
    ``terminal_observation``, ``TimeLimit.truncated`` and ``yardsticks`` (floats, ``nan`` where
    not reached, as the single env's). Every step's ``infos[i]`` has the single env's physical quantities.

    Args:
        num_envs: number of envs.
        seed: seed of the first ``reset`` (as ``VecEnv.seed``; the batch is seeded from it).
        **kwargs: :class:`SlewCraneVectorEnv`'s arguments (``autoreset_mode`` excepted).

    ``get_attr``/``env_method`` act on the batched core (:attr:`venv`) and return its
    result once per requested index; ``set_attr`` sets it on the core for all envs.
    """

    def __init__(self, num_envs: int, seed: int | None = None, **kwargs: Any) -> None:
        if "autoreset_mode" in kwargs:
            raise ValueError("SlewCraneSB3VecEnv always uses same-step autoreset (SB3's convention)")
        self.venv = SlewCraneVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        super().__init__(
            self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self.metadata = {**self.venv.metadata, "render_modes": ["rgb_array"] if self.venv.render_mode else []}
        self._actions: np.ndarray | None = None
        if seed is not None:
            self.seed(seed)

    def reset(self) -> np.ndarray:
        """Reset all envs with the seeds/options set by ``seed()``/``set_options()``."""
        opts = self._options
        if any(o != opts[0] for o in opts):
            raise ValueError("SlewCraneSB3VecEnv applies one options dict to all envs; got different ones")
        obs, info = self.venv.reset(seed=self._seeds[0], options=opts[0] or None)
        self.reset_infos = self._info_list(info)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = self._info_list(info)
        time_limit = (truncated & ~terminated).tolist()
        for i, item in enumerate(infos):
            item["TimeLimit.truncated"] = time_limit[i]
        if dones.any():
            final = info["final_info"]
            for i in np.flatnonzero(dones).tolist():
                self.reset_infos[i] = infos[i]
                infos[i] = self._info_list(final, [i])[0]
                infos[i]["TimeLimit.truncated"] = time_limit[i]
                infos[i]["terminal_observation"] = info["final_obs"][i]
                if "yardsticks" in final:
                    infos[i]["yardsticks"] = _yardstick_dict(final["yardsticks"], i)
        return obs, rewards.astype(np.float32), dones, infos

    @staticmethod
    def _info_list(info: Mapping[str, Any], indices: list[int] | None = None) -> list[dict[str, Any]]:
        """Gymnasium's dict of arrays as SB3's list of per-env dicts (of python scalars)."""
        cols = [(info[k] if indices is None else info[k][indices]).tolist() for k in _INFO_KEYS]
        return [dict(zip(_INFO_KEYS, vals, strict=True)) for vals in zip(*cols, strict=True)]

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> list[np.ndarray]:
        return list(self.venv.render() or [])

    def _count(self, indices: VecEnvIndices) -> int:
        return len(list(self._get_indices(indices)))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        if attr_name in _PER_ENV:  # per-env values: pick the requested envs
            return [value[i] for i in self._get_indices(indices)]
        return [value] * self._count(indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if self._count(indices) != self.num_envs:
            raise ValueError(
                "SlewCraneSB3VecEnv.set_attr sets an attribute of all envs at once (indices=None)"
            )
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * self._count(indices)

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * self._count(indices)
