"""The reward (spec §6), written once for both shells (:mod:`crane_env.core.ops`).

:class:`RewardConfig` holds the weights (one place to tune them); :func:`reward` states the
definition, which :func:`crane_env.core.kernels.legacy_reward` evaluates (compiled, once for both
shells: :class:`~crane_env.env.SlewCraneEnv` on its one env, :class:`~crane_env.vector_env.SlewCraneVectorEnv`
on each of its ``N`` envs) with the weights :func:`fill_program` writes into the step's program;
:func:`reward_rows_read` says which output rows it reads (the vector env computes no others).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..metrics import SPEED_TOL
from ..tasks import START, Task
from . import kernels
from .layout import N_OSC, N_OUT, O_M, O_OSC, O_SPEED, O_ZC, O_ZG, O_ZP, O_ZS, OSC_LIN_SCALE, output_rows
from .program import MAX_BAND, new_program
from .step import band_rows


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (one place to tune them; see :func:`reward`).

    The errors are normalised by the usable band's tolerances (``SPEED_TOL`` = 2 % of the
    target speed, ``OFFSET_TOL`` = 5 cm, spec §4); ``L(z) = log(1 + |z|) / log_norm``.

    Attributes:
        w_speed_log: weight of ``L`` of the speed error (log-shaped, steep near the band).
        w_speed_lin: weight of ``|beta'/w - 1|`` (a direct speed-error term: no stalling short).
        w_oscillation: weight of ``L(z_o)``, ``z_o = sqrt(E_osc / E_ref)`` the oscillation left in
            the ropes and the transmission relative to the quasi-static accelerating state
            (:func:`~crane_env.core.layout.oscillation_coordinates`; ``z_o = 1`` is a 5 cm payload swing).
        w_oscillation_lin: weight of ``z_o / OSC_LIN_SCALE`` (20: a 1 m payload swing), a linear
            term that keeps a gradient where ``L`` flattens out (large swings).
        w_offset: weight of ``L`` of each offset ``d_g``, ``d_p`` (0 by default: the offsets an
            acceleration needs are not penalised, what is left to oscillate is).
        w_torque_rate: weight of ``|dM| / M_max``, the drive-torque change over the step (no chatter).
        w_elastic: weight of ``((Mc - M0) / M_max)^2``, the transmission's oscillation (mild).
        w_torque_reserve: weight of ``max(|M|/M_max - torque_reserve, 0) / (1 - torque_reserve)``:
            the drive kept off its limit (0 by default; 1 at ``M = M_max``).
        w_position_log: weight of ``L(z_j)``, ``z_j`` the jib head's distance to the target in units
            of the 5 cm band (tasks with a target position: the move; 0 by default).
        w_position_lin: weight of ``|theta - beta| / pi``, the angle left to go over half a turn (the move).
        w_overspeed: weight of ``max(beta'/w - 1, 0) / SPEED_TOL``, the speed above the reference
            speed in band units (the move's speed limit ``beta' <= w``; 0 by default).
        torque_reserve: the share of ``M_max`` above which that term counts, in ``(0, 1)``.
        bonus_speed: bonus while the speed is in the band.
        bonus_still: bonus while both offsets are in the band, times the speed's progress
            ``1 - min(|beta'/w - 1|, 1)`` (nothing for standing still at rest).
        bonus_usable: extra bonus while usable (speed and offsets, spec §4).
        cost_cap: the cost is capped at this value (keeps the reward bounded).
        log_norm: normaliser of ``L``: ``log(1 + 1/SPEED_TOL)``, so ``L = 1`` at standstill.
        w_outside: the aligned reward's cost of a second outside the usable band (spec §11,
            :mod:`crane_env.core.account`; 0 in the ``v0`` reward, 1 in the aligned one).
        potential: the weight of the aligned reward's potential's progress term, in units of the
            rigid crane's shortest time for the task (:mod:`crane_env.core.account`; 0: none).
        potential_band: the potential's band term [s] (the last of the progress, in band units).
        potential_oscillation: the potential's oscillation term [s].
        potential_oscillation_lin: the potential's linear oscillation term [s per 1 m payload swing]:
            ``min(max(z_o - 1, 0) / OSC_LIN_SCALE, 5)`` (0 by default; a gradient where ``L`` of a
            large swing flattens out).
        gamma: the shaping's discount (1: the return is exactly ``-time_to_usable``; the learner's
            own ``gamma``: the shaping is exactly policy-invariant), in ``(0, 1]``.
        graded: whether a step's charge grows with the distance to the band (``log``-graded, full 1
            step at 50 band units) rather than 1 outside it (the settlement keeps the return exact).
        settle: whether the last step settles the account (:class:`~crane_env.core.account.Account`:
            the return is ``-w_outside time_to_usable``, an early end costs the rest of the horizon).

    The presets: :meth:`aligned` (the ``-v1`` envs' default) and ``RewardConfig(**task.reward_defaults)``
    (the ``-v0`` reward, deprecated, kept as this configuration).
    """

    w_speed_log: float = 0.5
    w_speed_lin: float = 1.0
    w_oscillation: float = 1.0
    w_oscillation_lin: float = 0.5
    w_offset: float = 0.0
    w_torque_rate: float = 0.2
    w_elastic: float = 0.0
    w_torque_reserve: float = 0.0
    torque_reserve: float = 0.95
    w_position_log: float = 0.0
    w_position_lin: float = 0.0
    w_overspeed: float = 0.0
    bonus_speed: float = 0.0
    bonus_still: float = 0.0
    bonus_usable: float = 1.0
    cost_cap: float = 3.0
    log_norm: float = math.log1p(1.0 / SPEED_TOL)
    w_outside: float = 0.0
    potential: float = 0.0
    potential_band: float = 0.0
    potential_oscillation: float = 0.0
    potential_oscillation_lin: float = 0.0
    gamma: float = 1.0
    settle: bool = False
    graded: bool = False

    def __post_init__(self) -> None:
        for name in ("settle", "graded"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"RewardConfig.{name} must be a bool, got {getattr(self, name)!r}")
            object.__setattr__(self, name, bool(getattr(self, name)))
        for f in dataclasses.fields(self):
            if f.name in ("settle", "graded"):
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"RewardConfig.{f.name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("cost_cap", "log_norm"):
            if getattr(self, name) <= 0:
                raise ValueError(f"RewardConfig.{name} must be positive, got {getattr(self, name)!r}")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"RewardConfig.gamma must be in (0, 1], got {self.gamma!r}")
        if not 0.0 < self.torque_reserve < 1.0:
            raise ValueError(f"RewardConfig.torque_reserve must be in (0, 1), got {self.torque_reserve!r}")

    #: The aligned preset's potential (docs/experiments.md, runs m04-m10): the progress term 100 times
    #: the rigid crane's shortest time, the band's and the oscillation's terms 50 s each, and a linear
    #: oscillation term of 50 s per metre of payload swing. A learner discounting at ``gamma`` gains only
    #: ``(1 - gamma) Phi`` per step from a potential shaped at ``gamma = 1``; at a few seconds (the scale
    #: of the return itself) that was too little gradient for PPO to leave the rest state, at this scale
    #: it learns from scratch. The undiscounted return does not depend on it (the potential telescopes).
    ALIGNED_POTENTIAL: ClassVar[dict[str, float]] = {
        "potential": 100.0,
        "potential_band": 50.0,
        "potential_oscillation": 50.0,
        "potential_oscillation_lin": 50.0,
    }

    @classmethod
    def aligned(cls, **overrides: float) -> RewardConfig:
        """The aligned reward (spec §11, :mod:`crane_env.core.account`), the ``-v1`` envs' default: a
        second outside the usable band costs 1, a potential (:attr:`ALIGNED_POTENTIAL`: minus a
        multiple of a lower bound on the time to go, the band's last part and the oscillation) shapes
        it, the last step settles the account; none of the ``v0`` terms. ``overrides``: fields to change."""
        off = dict.fromkeys(LEGACY_TERMS, 0.0)
        aligned = cls(**off, w_outside=1.0, **cls.ALIGNED_POTENTIAL, settle=True)
        return dataclasses.replace(aligned, **overrides)

    @property
    def legacy(self) -> bool:
        """Whether the ``v0`` reward's part (:func:`reward`) has a term of nonzero weight."""
        return any(getattr(self, name) for name in LEGACY_TERMS)

    @property
    def scale(self) -> float:
        """The normaliser that maps the reward into ``[0, 1]``."""
        return self.cost_cap + self.bonus_speed + self.bonus_still + self.bonus_usable

    @classmethod
    def coerce(
        cls, value: RewardConfig | Mapping[str, float] | None, base: RewardConfig | None = None
    ) -> RewardConfig:
        """A ``RewardConfig`` from itself, a mapping of field overrides of ``base``, or ``None`` (``base``;
        both default to the class defaults)."""
        base = cls() if base is None else base
        if value is None:
            return base
        if isinstance(value, cls):
            return value
        if isinstance(value, Mapping):
            names = {f.name for f in dataclasses.fields(cls)}
            unknown = sorted(set(value) - names)
            if unknown:
                raise ValueError(f"unknown RewardConfig field(s): {', '.join(unknown)}")
            return dataclasses.replace(base, **value)
        raise ValueError(f"reward_config must be a RewardConfig, a mapping or None, got {value!r}")

    def check(self, task: Task) -> None:
        """Refuse weights ``task`` has no output rows for (``ValueError`` naming the weight)."""
        for name, row in (
            ("w_position_log", task.rows.position_log),
            ("w_position_lin", task.rows.position_lin),
        ):
            if getattr(self, name) > 0 and row is None:
                raise ValueError(
                    f"RewardConfig.{name} needs a task with a target position (the move), not {task.name!r}"
                )


#: The weights of the ``v0`` reward's terms (:func:`reward`).
LEGACY_TERMS = (
    "w_speed_log",
    "w_speed_lin",
    "w_oscillation",
    "w_oscillation_lin",
    "w_offset",
    "w_torque_rate",
    "w_elastic",
    "w_torque_reserve",
    "w_position_log",
    "w_position_lin",
    "w_overspeed",
    "bonus_speed",
    "bonus_still",
    "bonus_usable",
)


def reward(y: Any, m_prev: Any, cfg: RewardConfig, task: Task = START) -> Any:
    """The per-step reward in ``[0, 1]`` from the outputs ``y`` after a step that started at
    ``M/M_max = m_prev``: the reward's one definition.

    ``y``: the output rows of :func:`~crane_env.core.layout.outputs`, one env's (a vector) or rows
    ``(n_outputs, N)`` of ``N`` envs (``m_prev`` then one per env). Evaluated by the compiled
    :func:`crane_env.core.kernels.legacy_reward` (the envs call it through their step's program,
    :func:`fill_program`). With ``z_s, z_g, z_p`` the speed
    error and offsets over their tolerances (1 = the band's edge), ``z_o`` the oscillation amplitude
    over a 5 cm payload swing (the norm of the oscillation coordinates), ``e = |beta'/w - f|``,
    ``L(z) = log(1 + |z|) / log_norm``, ``dm`` the change of ``M/M_max`` over the step,
    ``z_c = (Mc - M0)/M_max`` and ``r = max(|M|/M_max - torque_reserve, 0) / (1 - torque_reserve)``::

        cost   = min(cap, w_speed_log L(z_s) + w_speed_lin e + w_oscillation L(z_o)
                          + w_oscillation_lin z_o / OSC_LIN_SCALE
                          + w_offset (L(z_g) + L(z_p)) + w_torque_rate |dm| + w_elastic z_c^2
                          + w_torque_reserve r
                          + w_position_log L(z_j) + w_position_lin |theta - beta|/pi + w_overspeed o)
        bonus  = bonus_speed [|z_s| <= 1] + bonus_still [|z_g| <= 1 and |z_p| <= 1] (1 - min(e, 1))
                 + bonus_usable [|z_s| <= 1 and |z_g| <= 1 and |z_p| <= 1 and the task's bands]
        reward = (cap - cost + bonus) / (cap + bonus_speed + bonus_still + bonus_usable)

    The position terms exist for tasks with a target position (the move: ``z_j`` the jib head's
    distance to the target over 5 cm; its bands the jib head's, gripper's and payload's distances
    to the target), ``o = max(beta'/w - 1, 0) / SPEED_TOL`` the overspeed. Terms of zero weight
    are not computed.
    """
    R = np.asarray(y, dtype=np.float64)
    rows = R[:, None] if R.ndim == 1 else R
    out = np.zeros(rows.shape[1])
    if cfg.legacy:
        m = np.ascontiguousarray(np.broadcast_to(np.asarray(m_prev, np.float64), out.shape))
        kernels.legacy_rewards(rows, m, reward_program(cfg, task), out)
    return float(out[0]) if R.ndim == 1 else out


def reward_program(cfg: RewardConfig, task: Task = START) -> np.ndarray:
    """A step program (:data:`~crane_env.core.program.PROGRAM`) holding the ``v0`` terms of ``cfg``
    for ``task`` (cached: do not write to it)."""
    key = (cfg, task)
    p = _PROGRAMS.get(key)
    if p is None:
        if len(_PROGRAMS) > 256:
            _PROGRAMS.clear()
        p = _PROGRAMS[key] = new_program()
        fill_program(cfg, task, p)
    return p


_PROGRAMS: dict[tuple[RewardConfig, Task], np.ndarray] = {}


def log_group(weights: tuple[float, ...]) -> tuple[float, tuple[int, ...]]:
    """The ``L`` terms' logarithm group (:func:`crane_env.core.kernels.legacy_reward`) of their weights
    ``weights``: the smallest nonzero weight ``w_log`` (0 if none) and each weight's power of it, its
    exact multiple 1-4 (0 outside the group: a zero weight, or one of its own ``log1p``)."""
    w_log = min((w for w in weights if w > 0.0), default=0.0)
    powers = []
    for w in weights:
        k = w / w_log if w_log else 0.0
        powers.append(int(k) if k in (1.0, 2.0, 3.0, 4.0) and k * w_log == w else 0)
    return w_log, tuple(powers)


def fill_program(cfg: RewardConfig, task: Task, p: np.ndarray) -> None:
    """Write the ``v0`` terms of ``cfg`` for ``task`` into the step program ``p``: each weight as
    :func:`reward` applies it (the ``L`` terms' over ``log_norm``; 0 leaves a term out)."""
    c, rows, norm = cfg, task.rows, cfg.log_norm
    band = band_rows(task)
    if len(band) > MAX_BAND:
        raise ValueError(f"task {task.name!r} has {len(band)} band rows, more than {MAX_BAND}")
    p["legacy"] = int(cfg.legacy)
    p["w_s"], p["w_g"], p["w_o"], p["w_j"] = (
        c.w_speed_log / norm,
        c.w_offset / norm,
        c.w_oscillation / norm,
        c.w_position_log / norm,
    )
    p["w_log"], powers = log_group((p["w_s"][0], p["w_g"][0], p["w_o"][0], p["w_j"][0]))
    p["k_s"], p["k_g"], p["k_o"], p["k_j"] = powers
    p["w_e"], p["w_ol"], p["w_dm"], p["w_c"] = (
        c.w_speed_lin,
        c.w_oscillation_lin / OSC_LIN_SCALE,
        c.w_torque_rate,
        c.w_elastic,
    )
    p["w_tr"], p["level"] = c.w_torque_reserve / (1.0 - c.torque_reserve), c.torque_reserve
    p["w_lin"], p["w_os"], p["over"] = c.w_position_lin, c.w_overspeed / SPEED_TOL, 1.0 - task.final_speed
    p["b_speed"], p["b_still"], p["b_usable"] = c.bonus_speed, c.bonus_still, c.bonus_usable
    p["cap"], p["scale"] = c.cost_cap, c.scale
    if rows.position_log is not None:
        p["r_j"] = N_OUT + rows.position_log
    if rows.position_lin is not None:
        p["r_lin"] = N_OUT + rows.position_lin
    p["n_band"] = len(band)
    p["band"][0, : len(band)] = band


def reward_rows_read(cfg: RewardConfig, task: Task = START) -> tuple[int, ...]:
    """The output rows :func:`reward` reads with the weights ``cfg`` (the vector env computes these;
    the aligned part's: :meth:`~crane_env.core.account.Account.rows_read`)."""
    if not cfg.legacy:
        return ()
    rows = {O_ZS}
    if cfg.w_offset or cfg.bonus_still or cfg.bonus_usable:
        rows |= {O_ZG, O_ZP}
    if cfg.w_oscillation or cfg.w_oscillation_lin:
        rows |= set(range(O_OSC, O_OSC + N_OSC))
    if cfg.w_speed_lin or cfg.bonus_still or cfg.w_overspeed:
        rows.add(O_SPEED)
    if cfg.w_torque_rate or cfg.w_torque_reserve:
        rows.add(O_M)
    if cfg.w_elastic:
        rows.add(O_ZC)
    if cfg.w_position_log:
        rows.add(N_OUT + task.rows.position_log)
    if cfg.w_position_lin:
        rows.add(N_OUT + task.rows.position_lin)
    if cfg.bonus_usable:
        rows |= {N_OUT + i for i in task.rows.bands}
    return tuple(sorted(rows))


def reward_from_outputs(
    y: np.ndarray, m_prev: np.ndarray, cfg: RewardConfig, task: Task = START
) -> np.ndarray:
    """:func:`reward` of outputs ``y`` ``(..., n_outputs(task))`` after steps that started at
    ``M/M_max = m_prev`` (batched over the leading axes)."""
    y = np.asarray(y, dtype=np.float64)
    shape = y.shape[:-1]
    m = np.broadcast_to(np.asarray(m_prev, dtype=np.float64), shape).reshape(-1)
    return np.asarray(reward(output_rows(y), m, cfg, task), dtype=np.float64).reshape(shape)
