"""The step's program and its evaluation for ``N`` envs.

The *program* (:data:`PROGRAM`) is one record of what the step's definitions
(:mod:`crane_env.core.kernels`) read: the ``v0`` reward's weights
(:func:`crane_env.core.reward.fill_program`), the aligned reward's account
(:meth:`crane_env.core.account.Account.fill`), the observation's table
(:meth:`crane_env.core.observation.ObservationSpec.fill`) and the task's trip, made once per env by
:meth:`crane_env.core.config.EnvConfig.program`. :class:`Rows` evaluates the definitions for a
vector env's ``N`` envs; :func:`warm_up` compiles them ahead.
"""

from __future__ import annotations

import numpy as np

from . import kernels
from .kernels import (
    CARRY,
    N_OSC,
    O_SPEED,
    account_begin_rows,
    account_settle_rows,
    account_step_block,
    account_step_rows,
    legacy_reward_block,
    legacy_rewards,
    observe_into,
)

#: The most band rows and observation entries a program holds.
MAX_BAND, MAX_OBS = 8, 32
#: The step's program: one record of what :func:`~crane_env.core.kernels.step_env` and the row loops read.
PROGRAM = np.dtype(
    [
        # the v0 reward's terms (crane_env.core.reward.reward; 0: a term left out), in order
        ("legacy", "i8"),
        ("w_s", "f8"),  # w_speed_log / log_norm
        ("w_g", "f8"),  # w_offset / log_norm
        ("w_o", "f8"),  # w_oscillation / log_norm
        ("w_j", "f8"),  # w_position_log / log_norm
        ("w_log", "f8"),  # the L terms' logarithm group: its base weight (0: none), each term's power of it
        ("k_s", "i8"),  # (1-4; 0: the term's own log1p)
        ("k_g", "i8"),
        ("k_o", "i8"),
        ("k_j", "i8"),
        ("w_e", "f8"),  # w_speed_lin
        ("w_ol", "f8"),  # w_oscillation_lin / OSC_LIN_SCALE
        ("w_dm", "f8"),  # w_torque_rate
        ("w_c", "f8"),  # w_elastic
        ("w_tr", "f8"),  # w_torque_reserve / (1 - torque_reserve)
        ("level", "f8"),  # torque_reserve
        ("w_lin", "f8"),  # w_position_lin
        ("w_os", "f8"),  # w_overspeed / SPEED_TOL
        ("over", "f8"),  # 1 - the task's final speed
        ("b_speed", "f8"),
        ("b_still", "f8"),
        ("b_usable", "f8"),
        ("cap", "f8"),
        ("scale", "f8"),
        ("r_j", "i8"),  # the position rows (-1: none)
        ("r_lin", "i8"),
        ("n_band", "i8"),  # the usable bonus's band rows (crane_env.core.step.band_rows)
        ("band", "i8", (MAX_BAND,)),
        # the aligned reward's account (crane_env.core.account.Account)
        ("account", "i8"),
        ("charge", "f8"),
        ("t_band", "f8"),
        ("t_osc", "f8"),
        ("t_osc_lin", "f8"),
        ("gamma", "f8"),
        ("settles", "i8"),
        ("graded", "i8"),
        ("n_steps", "f8"),
        ("never", "f8"),
        ("last_start", "f8"),
        ("n_yband", "i8"),  # the yardstick's band rows
        ("yband", "i8", (MAX_BAND,)),
        ("lin_row", "i8"),  # the progress rows (log_row -1: the linear one's in band units)
        ("log_row", "i8"),
        ("end_row", "i8"),  # a segment account's signal rows
        ("horizon_row", "i8"),
        # the observation (crane_env.core.observation.ObservationSpec)
        ("observe", "i8"),  # whether step_env writes it (ideal, blind sensing)
        ("n_obs", "i8"),
        ("obs_bound", "f8", (MAX_OBS,)),
        ("n_runs", "i8"),  # the entries as runs (first entry, end, first row, zoom)
        ("obs_runs", "i8", (MAX_OBS, 4)),
        ("n_osc", "i8"),  # the oscillation coordinates' rows (oscillation)
        # the overspeed trip (the move's)
        ("trip", "i8"),
        ("trip_level", "f8"),
        # where one env's outputs start in the row step_env reads
        ("f_col", "i8"),
    ],
    align=True,
)


def new_program() -> np.ndarray:
    """A program of no terms, no account and no observation entries (one record, as an array of one:
    how the compiled functions take it); its rows ``-1`` (none), the oscillation's all :data:`N_OSC`."""
    p = np.zeros(1, PROGRAM)
    p["n_osc"] = N_OSC
    for name in ("r_j", "r_lin", "lin_row", "log_row", "end_row", "horizon_row"):
        p[name] = -1
    return p


def fields(prog: np.ndarray) -> dict:
    """The program's fields as a dict (how the definitions read it on rows: a dict reads faster than a
    record), its numbers as python numbers."""
    return {
        name: prog[0][name].item() if PROGRAM[name].shape == () else prog[0][name] for name in PROGRAM.names
    }


class Rows:
    """The definitions evaluated for ``N`` envs with the program ``prog``: the reward and the account
    compiled, env by env for up to ``LOOP_MAX`` envs, on their rows ``(k, N)`` above (numba's array
    expressions: a loop per operation over all envs); the observation in numpy on rows (its ``tanh``
    in float32, as the vector env's always was). The same definitions as the single env's compiled
    step; they agree to rounding (``tests/test_core.py``)."""

    #: Up to this many envs the loop env by env is the faster (docs/env.md, "The reward and the account
    #: compiled on rows": a step of 16 envs of SlewCrane-v1 in 40.2 us env by env, 42.2 us on rows; 64
    #: envs 48.3 and 45.8; 128 envs 58.0 and 52.9; on rows each operation allocates its array).
    LOOP_MAX = 32

    def __init__(self, prog: np.ndarray, n: int) -> None:
        self.prog = prog
        self.loop = n <= self.LOOP_MAX
        self.p = fields(prog)

    def reward(self, R: np.ndarray, m_prev: np.ndarray) -> np.ndarray:
        """The ``v0`` terms of the envs' rows ``R`` after steps from ``M/M_max = m_prev`` (0 without)."""
        out = np.zeros(R.shape[1])
        if self.p["legacy"]:
            (legacy_rewards if self.loop else legacy_reward_block)(R, m_prev, self.prog, out)
        return out

    def observation(self, R: np.ndarray) -> np.ndarray:
        """The observations ``(N, obs_dim)`` of rows ``R`` (F-ordered, as CartPole's vector env's): on rows
        for any ``N`` (its ``tanh`` in float32, as the vector env's always was; numpy's call on a few
        envs costs about as much as the compiled loop's)."""
        O = np.empty((self.p["n_obs"], R.shape[1]), np.float32)
        observe_into(R, self.p, O)
        return O.T

    def account_begin(self, R: np.ndarray, t_r: np.ndarray, C: np.ndarray, idx: np.ndarray) -> None:
        """Open the accounts of envs ``idx`` (starts: few at a time, compiled)."""
        account_begin_rows(np.ascontiguousarray(R), t_r, self.prog, C, idx)

    def account_step(self, R: np.ndarray, C: np.ndarray, k: np.ndarray, skip: np.ndarray) -> np.ndarray:
        """The step's aligned rewards; the envs ``skip`` (a blown-up state) keep their carry, reward 0."""
        out = np.empty(R.shape[1])
        (account_step_rows if self.loop else account_step_block)(R, self.prog, C, k, skip, out)
        return out

    def account_settle(
        self, C: np.ndarray, idx: np.ndarray, k: np.ndarray, cut: np.ndarray, at_horizon: np.ndarray
    ) -> np.ndarray:
        """The settlements of the envs ``idx`` that end (few at a time, compiled)."""
        out = np.empty(len(idx))
        account_settle_rows(self.prog, C, idx, k, cut, at_horizon, out)
        return out


def warm_up() -> None:
    """Compile (or load from the cache) every function for the argument types the envs pass."""
    p = new_program()
    p["n_band"] = p["n_yband"] = 1
    p["lin_row"], p["scale"] = O_SPEED, 1.0
    row, c, obs = np.zeros(40), np.zeros(CARRY + 1), np.zeros(MAX_OBS, np.float32)
    kernels.step_env(row, p, c, 1, obs)
    kernels.begin_env(row, 0.0, p, c)
    kernels.settle_env(p, c, 1, False, True)
    kernels.account_env(row, p, c, 1.0)
    kernels.potential_env(row, 0.0, p)
    kernels.observe_env(row, p, obs)
    R, n = np.zeros((40, 2)), np.zeros(2)
    C, flags, idx = np.zeros((CARRY, 2)), np.zeros(2, np.bool_), np.arange(2)
    legacy_rewards(R, n, p, n)
    legacy_reward_block(R, n, p, n)
    account_begin_rows(R, n, p, C, idx)
    account_step_rows(R, p, C, n, flags, n)
    account_step_block(R, p, C, n, flags, n)
    account_settle_rows(p, C, idx, idx, flags, flags, n)
    kernels.largest_abs(R, idx, 2)  # (the primitives' loops along the rows)
    kernels.put_clipped(np.zeros((MAX_OBS, 2), np.float32), 0, 1, R, 0, np.ones(MAX_OBS))
    for dtype in (np.float32, np.float64):  # (the actions' two types)
        kernels.clip_unit(np.zeros(2, dtype), n)
