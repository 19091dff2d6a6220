"""The native vector env: ``N`` SlewCrane episodes stepped together in numpy (a shell over the core).

:class:`SlewCraneVectorEnv` is a ``gymnasium.vector.VectorEnv`` (``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")``) with Gymnasium 1.x autoreset (``NEXT_STEP`` by default,
``SAME_STEP`` on request); ``SlewCraneSB3VecEnv`` (:mod:`crane_env.sb3_vec_env`, importable from here
on first access) is SB3's ``VecEnv`` on it. The step's definitions and an episode's start are the
single env's (:mod:`crane_env.core`, :mod:`crane_env.core.kernels`), evaluated on rows of ``N`` envs:
a step is one product of the step map (:mod:`crane_env.core.rows`) with the inputs of all envs, one
shared map for nominal parameters, a stacked product for per-env ones (``SlewCraneRandom-v0``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import metrics
from .core.account import Accounts
from .core.config import EnvConfig
from .core.episode import Episodes, actions_into
from .core.layout import N_OSC, O_M, O_OSC, O_SPEED, n_outputs
from .core.maps import TaskMaps
from .core.observation import observe
from .core.ops import ROWS
from .core.program import Rows
from .core.rows import (
    _BIAS,
    _BLAS_SINGLE_THREAD,
    _N,
    _OSC_RANK,
    _S,
    _U,
    _X,
    _Y,
    _Z,
    EpisodeRing,
    chunks,
    finite,
    map_rows,
    row_blocks,
    step_map,
)
from .core.step import INFO_KEYS, gap_rows, step_info, sway_exceeded
from .params import CraneParams
from .simulate import Rollout
from .tasks import Task

__all__ = ["SlewCraneMoveVectorEnv", "SlewCraneStopVectorEnv", "SlewCraneVectorEnv"]


_INFO_MASKS = tuple("_" + k for k in INFO_KEYS)
#: Attributes of the vector env that hold one value per env (SB3's get_attr indexes them).
_PER_ENV = ("params", "target_speeds", "target_angles", "states")
# 0-d constants (cheaper than python floats in a ufunc call)
_ONE = np.array(1.0)


class SlewCraneVectorEnv(VectorEnv):
    """``num_envs`` SlewCrane episodes stepped together in numpy (see :class:`~crane_env.env.SlewCraneEnv`).

    Observations ``(N, 11)`` float32 (F-ordered, as Gymnasium's CartPole vector env returns them),
    actions ``(N, 1)`` in ``[-1, 1]``, rewards ``(N,)`` float64, the same definitions as the single
    env (a test checks that trajectories agree).

    Args:
        num_envs: number of envs ``N``.
        params: one :class:`~crane_env.params.CraneParams` for all, or a sequence of ``N``.
        max_episode_steps: truncation [steps] (``make_vec`` passes the registered 400); by
            default ``episode_seconds / dt``.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (Gymnasium's default: a finished env is
            reset on the next ``step``, whose action it ignores, returning reward 0) or
            ``SAME_STEP`` (reset at once; ``info["final_obs"]``, ``info["final_info"]``).
        episode_yardsticks: record the episodes and put their spec §4 yardsticks in
            ``info["yardsticks"]`` (inf where not reached) when they end, and the optimality gap
            ``info["limit_s"]``, ``info["ratio"]`` as the single env's ``limit`` says (off by default:
            it costs about as much as the stepping; evaluation uses the single env).
        The other arguments as :class:`~crane_env.env.SlewCraneEnv` (``render_mode`` only
        ``"rgb_array"``, ``record_substeps`` only ``False``).

    ``reset(options=...)`` applies the options to every env for that reset; autoresets use
    the constructor's configuration (as the single env's ``reset()`` without options does).
    Infos are dicts of ``(N,)`` arrays with Gymnasium's ``_key`` masks.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        params: CraneParams | Sequence[CraneParams] | None = None,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        episode_yardsticks: bool = False,
        render_mode: str | None = None,
        record_substeps: bool = False,
        **env_kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        n = int(num_envs)
        bases = None
        if params is not None and not isinstance(params, CraneParams):
            bases = list(params) if isinstance(params, Sequence) else None
            if bases is None or len(bases) != n or not all(isinstance(b, CraneParams) for b in bases):
                raise ValueError(
                    f"params must be a CraneParams or a sequence of {n} CraneParams, got {params!r}"
                )
            if env_kwargs.get("randomize"):
                raise ValueError("params as a sequence cannot be combined with randomize=True")
        self.config = EnvConfig.of(params=bases[0] if bases else params, **env_kwargs)
        self.task: Task = self.config.task
        self._final_speed = float(self.task.final_speed)
        self._trip = self.task.trip_level()  # (the move's overspeed trip, if set)
        self._n_out = n_outputs(self.task)
        self._spec = self.config.observation_spec
        self._rows_kept = map_rows(self._n_out)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        if record_substeps:
            raise ValueError("record_substeps is only supported by SlewCraneEnv (the single env)")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}"
            ) from None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}")
        if max_episode_steps is None:
            max_episode_steps = self.config.n_steps
        elif (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_episode_steps!r}")
        elif max_episode_steps != self.config.n_steps:
            gym.logger.warn(
                f"max_episode_steps={max_episode_steps} truncates episodes at "
                f"{max_episode_steps * self.config.dt:g} s, "
                f"not episode_seconds={self.config.episode_seconds:g}; pass both consistently"
            )
        self.num_envs = n
        self.max_episode_steps = int(max_episode_steps)
        self.autoreset_mode = mode
        self.render_mode = render_mode
        self.episode_yardsticks = bool(episode_yardsticks)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.config.dt, "autoreset_mode": mode}
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.action_space = batch_space(self.single_action_space, n)
        high = self.config.observation_high()
        self.single_observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, n)

        # the episodes' plants, angles, starts and sensing (all envs may share one map: not with per-env
        # plants, drawn, given, or those of start states)
        self._ep = Episodes(self.config, n, bases)
        self._shared = False
        self._maps: list[TaskMaps] = [None] * n  # type: ignore[list-item]
        self._M_max: np.ndarray = np.empty(n)  # per env, or one (0-d) value while the map is shared
        self._w: np.ndarray = np.empty(n)  # the target speeds, likewise
        self._P = np.empty((n, _N, _S + 1))  # the state maps (_state_map) of the envs
        program = self.config.program()  # the step's definitions (core.kernels), on _OSC_RANK rotated rows
        program["n_osc"] = _OSC_RANK
        self._rows = Rows(program, n)
        # the output rows a step computes: the observation's, the reward's (the info's are among them)
        read = set(self._spec.rows) | set(self.config.reward_rows())
        out_rows = sorted(i for i in read if i < self._n_out)  # (the signal rows are not the map's)
        out_rows = [i for i in out_rows if not O_OSC + _OSC_RANK <= i < O_OSC + N_OSC]
        self._blocks = row_blocks(list(range(_X, _Z)) + [_Y + i for i in out_rows])
        self._products: list[tuple[Callable[[], Any], ...]] = [(), ()]  # bound products per buffer (_share)
        # per-env maps: the blocks' rows of every env's map, the inputs (envs on rows) and the products
        self._map_rows = np.concatenate([np.arange(a, b) for a, b in self._blocks]) - _X
        self._G = np.empty((n, len(self._map_rows), _Z))
        self._Z = np.empty((n, _Z))
        self._GZ = np.empty((n, len(self._map_rows), 1))
        # the two step buffers (rows, envs): step k reads W[k % 2] and writes W[(k + 1) % 2]
        self._n_sig = self.config.n_signal_rows  # (the task's signal rows follow the map's outputs)
        self._W = np.zeros((2, _Y + self._n_out + self._n_sig, n))
        self._W[:, _BIAS] = 1.0
        self._cur = 0
        self._theta = self._ep.theta  # the episodes' target angles [rad] (the task frame's origins)
        self._accounts = Accounts.of(self.config, n, self._rows)  # the aligned reward (spec §11), or None
        self._bind()
        self._steps = np.zeros(n)  # (float: the info's time is steps * dt)
        self._max_steps = np.full(n, float(self.max_episode_steps))  # (each episode's own)
        self._dt = np.array(self.config.dt)
        self._prev_done = np.zeros(n, dtype=bool)
        self._pending = False  # NEXT_STEP: some envs ended on the last step
        self._t = 0  # global step counter (the ring's clock)
        self._start = np.zeros(n, dtype=np.int64)
        self._next_end = self.max_episode_steps  # (no env is truncated before this global step)
        # the recording (touched now, so that no page faults slow the first episode down)
        self._ring = EpisodeRing(self.max_episode_steps, n) if self.episode_yardsticks else None
        self._n_sensed = self.config.sensor_rows()[0]
        self._every = np.ones(n, dtype=bool)
        self._every.setflags(write=False)
        self._masks = dict(zip(_INFO_MASKS, [self._every] * len(INFO_KEYS), strict=True))
        self._write_reset(np.arange(n), self._setup(np.arange(n), None))

    def _bind(self) -> None:
        """The calls bound to the buffers: per buffer c (the step's input), the chunks of the state rows
        it writes (finite check); the shared products (:meth:`_share`)."""
        self._state_chunks = [chunks(self._W[1 - c][_X:_Z].ravel()) for c in (0, 1)]
        if getattr(self, "_shared", False):
            self._share(self._maps[0])

    def __getstate__(self) -> dict[str, Any]:
        """The state without the bound calls and views (a copy rebinds them to its own buffers)."""
        state = self.__dict__.copy()
        for key in ("_state_chunks", "_products"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled or copied env: its buffers, then the calls bound to them (:meth:`_bind`)."""
        self.__dict__.update(state)
        self._products = [(), ()]
        self._bind()

    # ------------------------------------------------------------------ episodes
    def _setup(self, idx: np.ndarray, options: Mapping[str, Any] | None) -> np.ndarray:
        """New episodes of envs ``idx`` (:class:`~crane_env.core.episode.Episodes`): their plants
        (:meth:`_setup_plants`), their start rows (returned: the task's start, or a drawn start state),
        then their sensing."""
        ep = self._ep
        maps = ep.plants(idx, options, self.np_random)
        self._setup_plants(idx, maps)
        y0 = self._y0(idx)
        drawn = ep.start_states(maps, self.np_random)
        if drawn:
            y0 = np.array(y0)
            for j, x, m in drawn:
                i = int(idx[j])
                if m is not maps[j]:  # (a state of another plant's demonstration: it runs that plant)
                    self._assign(i, m)
                y0[j] = m.rows(x)[self._rows_kept]  # (start states are in the task frame)
        y0 = np.array(y0)
        y0[:, 1 + O_OSC + _OSC_RANK : 1 + O_OSC + N_OSC] = 0.0  # (rows the step does not compute: _OSC_RANK)
        ep.sense(idx, [self._maps[i] for i in idx.tolist()])
        return y0

    def _observe_start(self, idx: np.ndarray, R: np.ndarray, plant: bool = True) -> np.ndarray:
        """The first observations ``(len(idx), obs_dim)`` of envs ``idx`` from their true output rows ``R``
        ``(rows, len(idx))``: through the sensors (which start their episodes) and with the plant entries
        (unless not ``plant``: a step adds them to every env's)."""
        obs = np.ascontiguousarray(observe(self._ep.sensed(idx, R[: self._n_sensed], start=True), self._spec))
        if plant and self.config.informed:
            obs = np.concatenate([obs, self._ep.plant_obs[idx]], axis=1)
        return obs

    def _setup_plants(self, idx: np.ndarray, maps: list[TaskMaps]) -> None:
        """Envs ``idx`` run ``maps`` (one per env) from now on.

        While every env runs the same parameters, one shared map steps them all; when an
        autoreset would give some envs other parameters (after ``reset(options=...)``), the
        maps are stacked per env.
        """
        if self._ep.shareable:
            m = maps[0]
            if self._shared and m is self._maps[0]:
                return
            if len(idx) == self.num_envs:
                self._share(m)
                return
            if self._shared:  # from now on, per-env maps
                self._shared, self._products = False, [(), ()]
                self._G[:] = step_map(self._maps[0])[0][self._map_rows]
                self._M_max = np.full(self.num_envs, self._M_max)
                self._w = np.full(self.num_envs, self._w)
            G, P = step_map(m)
            for i in idx.tolist():
                self._maps[i] = m
                self._G[i] = G[self._map_rows]
                self._P[i] = P
                self._M_max[i] = m.params.M_max
                self._w[i] = m.target_speed
            return
        for i, m in zip(idx.tolist(), maps, strict=True):
            self._assign(i, m)

    def _assign(self, i: int, maps: TaskMaps) -> None:
        """Env ``i`` (with per-env maps) runs ``maps`` from now on."""
        self._maps[i] = maps
        G, self._P[i] = step_map(maps)
        self._G[i] = G[self._map_rows]
        self._M_max[i] = maps.params.M_max
        self._w[i] = maps.target_speed

    def _share(self, maps: TaskMaps) -> None:
        """Step every env with one map: the products (block, input view, output view) per buffer."""
        self._shared, self._M_max, self._w = True, np.array(maps.params.M_max), np.array(maps.target_speed)
        self._maps = [maps] * self.num_envs
        G, self._P[:] = step_map(maps)
        n = self.num_envs
        for c in (0, 1):
            W_in, W_out = self._W[c], self._W[1 - c]
            self._products[c] = tuple(
                partial(
                    np.matmul,
                    np.ascontiguousarray(G[a - _X : b - _X]),
                    W_in[:_Z, s : s + chunk],
                    W_out[a:b, s : s + chunk],
                )
                for a, b in self._blocks
                for chunk in [max(64, _BLAS_SINGLE_THREAD // ((b - a) * _Z) // 64 * 64)]
                for s in range(0, n, chunk)
            )

    def _y0(self, idx: np.ndarray) -> np.ndarray:
        """The initial rows ``(beta, outputs)`` of envs ``idx``, ``(len(idx), 1 + n_out)`` (``(len(idx), 9)``
        state ``s`` then the other outputs), in the task frame of each env's target angle."""
        rows = self._rows_kept
        if np.any(self._theta[idx]):  # (the move: each env's start from its target)
            task = self.task
            return np.stack(
                [
                    (m := self._maps[i]).rows(task.initial_state(m.params, m.target_speed, self._theta[i]))[
                        rows
                    ]
                    for i in idx.tolist()
                ]
            )
        if self._shared:
            return np.broadcast_to(self._maps[0].y0[rows], (len(idx), len(rows)))
        return np.stack([self._maps[i].y0[rows] for i in idx.tolist()])

    def _write_reset(self, idx: np.ndarray, y0: np.ndarray) -> None:
        """Put envs ``idx`` at their initial state (rows ``y0``) at the ring's current time."""
        W = self._W[self._cur]
        W[_X : _Y + self._n_out, idx] = y0.T  # (the reward's m_prev is the buffer's row O_M)
        if self._n_sig:  # the signals at the episodes' start
            W[_Y + self._n_out :, idx] = self._ep.signal_rows(W[_Y:, idx], idx, np.zeros(len(idx)), ROWS)
        if self._accounts is not None:
            self._accounts.open(idx, W[_Y:, idx], self._maps)
        self._steps[idx] = 0
        self._start[idx] = self._t
        self._max_steps[idx] = np.minimum(self._ep.horizons[idx], self.max_episode_steps)
        self._next_end = int((self._start + self._max_steps).min())
        if self._ring is not None:
            self._ring.write(self._t, y0[:, :_S].T, idx)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every env (eq. 17); ``options`` as the single env's, applied to all envs."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
            raise ValueError(f"seed must be an int or None, got {seed!r}")
        super().reset(seed=seed)
        idx = np.arange(self.num_envs)
        self._ep.seed(seed)
        y0 = self._setup(idx, options)
        self._t = 0
        self._write_reset(idx, y0)
        self._prev_done[:] = False
        self._pending = False
        no = np.zeros(self.num_envs, dtype=bool)
        info = self._info(y0.T[1:], None, no, no.copy(), self._M_max, self._w)
        return self._observe_start(idx, self._W[self._cur][_Y:]), info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every env with ``actions`` ``(N, 1)``; autoreset as ``self.autoreset_mode``."""
        c = self._cur
        W_in, W = self._W[c], self._W[1 - c]
        actions_into(actions, self.num_envs, W_in[_U])  # (M_max is in the map)
        if self._shared:  # (see _share)
            for product in self._products[c]:
                product()
        else:  # one (m, 11) @ (11,) product per env (numpy's stacked matmul), copied into the rows
            np.copyto(self._Z, W_in[:_Z].T)
            np.matmul(self._G, self._Z[:, :, None], out=self._GZ)
            k = 0
            for a, b in self._blocks:
                np.copyto(W[a:b], self._GZ[:, k : k + b - a, 0].T)
                k += b - a
        self._cur = 1 - c
        self._t += 1
        steps = self._steps
        np.add(steps, _ONE, steps)
        resetting = None
        if self._pending:  # NEXT_STEP: the envs that ended on the last step restart (their action is ignored)
            resetting = np.flatnonzero(self._prev_done)
            W[_X : _Y + self._n_out, resetting] = self._setup(resetting, None).T
        R = W[_Y:]
        if self._n_sig:  # the task's signals after this step (k = 0 for the envs that restart)
            k = steps.copy()
            if resetting is not None:
                k[resetting] = 0
            R[self._n_out :] = self._ep.signal_rows(R, range(self.num_envs), k, ROWS)
        r = self._rows.reward(R, W_in[_Y + O_M])  # the v0 terms (resetting envs: set to 0 below)
        sway = sway_exceeded(R)
        obs = self._rows.observation(self._ep.sensed(None, R[: self._n_sensed]))
        if (
            resetting is not None and self._ep.sensors is not None
        ):  # their episodes start: their first measurement
            obs[resetting] = self._observe_start(resetting, R[:, resetting], plant=False)
        if self.config.informed:
            obs = np.concatenate([obs, self._ep.plant_obs], axis=1)
        if self._trip is not None:  # (the move's overspeed trip: an end, not the sway limit)
            tripped = np.greater(R[O_SPEED], self._trip)
        if finite(self._state_chunks[c]):
            non_finite = np.zeros(self.num_envs, dtype=bool)
            terminated = sway.copy()
        else:  # a blown-up state: the lowest reward, a zero observation
            non_finite = ~np.isfinite(W[_X:_Z]).all(axis=0)
            r[non_finite] = 0.0
            sway[non_finite] = False
            obs[non_finite] = 0.0
            terminated = sway | non_finite
        if self._trip is not None:
            np.logical_or(terminated, tripped, out=terminated)
        if (accounts := self._accounts) is not None:  # the aligned reward's charge and shaping (spec §11)
            r += accounts.step(R, steps, resetting, non_finite, self._maps)  # (in place: r is fresh)
        may_truncate = self._t >= self._next_end
        if may_truncate:
            truncated = np.greater_equal(steps, self._max_steps)
        else:
            truncated = np.zeros(self.num_envs, dtype=bool)
        if resetting is not None:
            r[resetting] = 0.0
            terminated[resetting] = truncated[resetting] = False
            steps[resetting] = 0
            self._start[resetting] = self._t
            self._next_end = int((self._start + self._max_steps).min())
        if self._ring is not None:
            self._ring.write(self._t, W[_X:_Z])
        info = self._info(R, steps, sway, non_finite, self._M_max, self._w)
        if not (may_truncate or np.count_nonzero(terminated)):  # none ends (_prev_done: read if pending)
            self._pending = False
            return obs, r, terminated, truncated, info
        done = terminated | truncated
        if np.count_nonzero(done):
            idx = np.flatnonzero(done)
            if accounts is not None:  # the ends' settlement (before a same-step reset opens new accounts)
                r[idx] += accounts.settle(idx, steps, terminated, truncated)
            if self._ring is not None:
                info = self._add_yardsticks(info, idx)
            if self.autoreset_mode == AutoresetMode.SAME_STEP:
                obs, info = self._same_step_reset(idx, obs, info)
            else:
                self._pending = True
        elif self._pending:
            self._pending = False
        self._prev_done = done
        return obs, r, terminated, truncated, info

    def _same_step_reset(self, idx: np.ndarray, obs: np.ndarray, info: dict[str, Any]):
        """SAME_STEP autoreset of the finished envs ``idx``: final obs/info aside, then reset."""
        done = np.zeros(self.num_envs, dtype=bool)
        done[idx] = True
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in idx.tolist():
            final_obs[i] = obs[i].copy()
        final_info = {k: (done if k.startswith("_") else v) for k, v in info.items()}
        final_info.update({k: np.array(info[k]) for k in INFO_KEYS})
        y0 = self._setup(idx, None)
        self._write_reset(idx, y0)
        obs[idx] = self._observe_start(idx, self._W[self._cur][_Y:, idx])
        no = np.zeros(len(idx), dtype=bool)
        m_max, w = (self._M_max, self._w) if self._shared else (self._M_max[idx], self._w[idx])
        reset_info = self._info(y0.T[1:], None, no, no, m_max, w)
        info = {k: v for k, v in info.items() if k not in ("yardsticks", "_yardsticks")}
        for k in INFO_KEYS:
            info[k][idx] = reset_info[k]
        info.update(final_obs=final_obs, _final_obs=done, final_info=final_info, _final_info=done.copy())
        return obs, info

    def _info(
        self,
        R: np.ndarray,
        steps: np.ndarray | None,
        sway: np.ndarray,
        non_finite: np.ndarray,
        m_max: np.ndarray,
        w: np.ndarray,
    ) -> dict[str, Any]:
        """The physical info (:func:`~crane_env.core.step.step_info`) of output rows ``R`` ``(n_out, n)``
        (target speeds ``w``, time ``steps dt``, 0 if ``None``), as (new) arrays with Gymnasium's masks."""
        n = R.shape[1]
        t = np.zeros(n) if steps is None else steps * self._dt
        info = step_info(R, m_max, w, self._final_speed, t, sway, non_finite, ROWS)
        if info["crane_speed"].shape != (n,):  # (a shared target speed: a 0-d w)
            info["crane_speed"] = np.broadcast_to(info["crane_speed"], (n,)).copy()
        if n == self.num_envs:
            info.update(self._masks)  # (read-only arrays, shared by the masks)
        else:
            info.update(zip(_INFO_MASKS, [np.ones(n, dtype=bool)] * len(INFO_KEYS), strict=True))
        return info

    # ------------------------------------------------------------------ recording
    def episode_rollout(self, i: int) -> Rollout:
        """Env ``i``'s episode so far as a :class:`~crane_env.simulate.Rollout` (every control step)."""
        if self._ring is None:
            raise ValueError("episode_rollout needs episode_yardsticks=True (the recording)")
        s = self._ring.episode(int(self._start[i]), int(self._steps[i]), i)
        return self._ring.rollout(s, self._P[i], self._maps[i], self.task, self._theta[i], self.config.dt)

    def _add_yardsticks(self, info: dict[str, Any], idx: np.ndarray) -> dict[str, Any]:
        """``info["yardsticks"]``: the task's yardsticks of the finished envs ``idx`` (one not reached:
        inf, as the single env's, :func:`~crane_env.metrics.to_info`; the other envs': 0, masked out)."""
        table = {name: np.zeros(self.num_envs) for name in metrics.metric_units(self.task)}
        segments = [None] * self.num_envs if self.task.signal_names else None  # (each reads its course)
        if self._shared and segments is None:  # one batched computation per episode length
            args = (self._P[0], self._maps[0], self.task, self._theta, self.config.dt)
            self._ring.shared_yardsticks(table, idx, self._steps, self._t, *args)
        else:
            for i in idx.tolist():
                maps, theta, task = self._maps[i], self._theta[i], self.task.for_episode(self._ep.courses[i])
                roll, p, w = self.episode_rollout(i), maps.params, maps.target_speed
                for name, v in metrics.rollout_metrics(roll, p, w, task=task, theta=theta).items():
                    table[name][i] = v
                if segments is not None:
                    segments[i] = task.segments(roll, p, w, theta)
        for col in table.values():
            np.copyto(col, np.inf, where=np.isnan(col))
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[idx] = True
        info["yardsticks"] = {**table, **{"_" + name: mask.copy() for name in table}}
        info["_yardsticks"] = mask
        if self.config.limit:  # the optimality gap (spec §11), masked as the yardsticks
            ttu = table["time_to_usable"]
            info.update(gap_rows(ttu, idx, self._maps, self._theta, self.task, self.config, segments))
        return info

    # ------------------------------------------------------------------ views
    @property
    def params(self) -> list[CraneParams]:
        """The parameters of every env's current episode."""
        return [m.params for m in self._maps]

    @property
    def measured_params(self) -> list[CraneParams | None]:
        """Every env's plant as measured at its episode's start (``informed``, spec §9), else ``None``s."""
        return list(self._ep.measured)

    @property
    def target_speeds(self) -> np.ndarray:
        """The target speed of every env's current episode [rad/s]."""
        return np.array([m.target_speed for m in self._maps])

    @property
    def target_angles(self) -> np.ndarray:
        """The target angle of every env's current episode [rad] (0 for the tasks without one)."""
        return self._theta.copy()

    @property
    def states(self) -> np.ndarray:
        """The plant states ``(N, 9)`` (a new array; absolute angles)."""
        P = self._P
        x = np.einsum("nij,jn->ni", P[:, :, :_S], self._W[self._cur][_X:_Z]) + P[:, :, _S]
        return self.task.to_absolute(x, self._theta)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """``rgb_array``: one frame per env (see :func:`crane_env.render.render_frame`)."""
        if self.render_mode is None:
            gym.logger.warn('render() needs render_mode="rgb_array" at construction')
            return None
        from .render import episode_frame

        states, dt = self.states, self.config.dt
        return tuple(
            episode_frame(states[i], m, float(self._steps[i]) * dt, self.task, self._theta[i])
            for i, m in enumerate(self._maps)
        )


def __getattr__(name: str) -> Any:
    if name == "SlewCraneSB3VecEnv":  # (imports Stable-Baselines3 and torch: on first access)
        from .sb3_vec_env import SlewCraneSB3VecEnv

        return SlewCraneSB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def SlewCraneStopVectorEnv(num_envs: int = 1, *args: Any, **kwargs: Any) -> SlewCraneVectorEnv:
    """``SlewCraneVectorEnv(num_envs, task="stop", ...)``: braking episodes stepped together."""
    return SlewCraneVectorEnv(num_envs, *args, task=kwargs.pop("task", "stop"), **kwargs)


def SlewCraneMoveVectorEnv(num_envs: int = 1, *args: Any, **kwargs: Any) -> SlewCraneVectorEnv:
    """``SlewCraneVectorEnv(num_envs, task="move", ...)``: point-to-point slews (each env its own target)."""
    return SlewCraneVectorEnv(num_envs, *args, task=kwargs.pop("task", "move"), **kwargs)
