"""What every task shares as an RL task: outputs, observation, reward, termination, randomisation.

One definition, batched over leading axes, shared by :class:`crane_env.env.SlewCraneEnv` and
:class:`crane_env.vector_env.SlewCraneVectorEnv` (SPEC §4, §6, §8), for every task of
:mod:`crane_env.tasks` (which contributes its start, its final speed, its extra outputs and its
yardsticks). Everything an env reads from the plant is an affine function of the 9-entry state
(:func:`outputs`), so it is folded with RK4's affine map over a control step into one matrix
(:class:`TaskMaps`): a control step costs one matrix-vector product that yields the next state
*and* every output the observation, the reward and the info need.

Observation (float32, the 11 shared entries, then the task's extra ones; ``w`` is the task's
reference speed, ``omega*`` by default, and ``f w`` the speed it ends at: ``f = 1`` for the
start-up, 0 for the stop and the move; the table shows the start-up's):

===  ======================  ==================================  =========  =============
idx  name                    definition                          scale      bounds
===  ======================  ==================================  =========  =============
0    ``speed_error``         ``beta'/w - 1``                     1          [-50, 50]
1    ``motor_speed_error``   ``alpha'/w - 1``                    1          [-50, 50]
2    ``drive_torque``        ``M / M_max``                       M_max      [-1, 1]
3    ``elastic_torque``      ``Mc / M_max``                      M_max      [-20, 20]
4    ``gripper_rope``        ``nu1 / 0.1 rad``                   0.1 rad    [-10, 10]
5    ``payload_rope``        ``nu / 0.1 rad``                    0.1 rad    [-10, 10]
6    ``gripper_rope_rate``   ``nu1' / 0.2 rad/s``                0.2 rad/s  [-50, 50]
7    ``payload_rope_rate``   ``nu' / 0.2 rad/s``                 0.2 rad/s  [-50, 50]
8    ``speed_zoom``          ``tanh((beta'/w - 1) / 0.02)``      2 %        [-1, 1]
9    ``gripper_offset_zoom`` ``tanh(d_g / 0.05 m)``              5 cm       [-1, 1]
10   ``payload_offset_zoom`` ``tanh(d_p / 0.05 m)``              5 cm       [-1, 1]
===  ======================  ==================================  =========  =============

In general entries 0, 1 and 8 are ``beta'/w - f``, ``alpha'/w - f`` and ``tanh((beta'/w - f)/0.02)``.
Entries 0-7 are clipped to their bounds (reached only far outside any sensible start); inside
them the relative plant state is recoverable exactly (:func:`state_from_observation`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any

import numpy as np

from . import dynamics as dyn
from .metrics import OFFSET_TOL, SPEED_TOL
from .params import CraneParams
from .simulate import TorqueDrivePlant, torque_drive_plant
from .tasks import START, Task

#: Scale of the rope angles ``nu1``, ``nu`` in the observation [rad].
NU_SCALE = 0.1
#: Scale of the rope-angle rates ``nu1'``, ``nu'`` in the observation [rad/s].
NU_RATE_SCALE = 0.2
#: ``|nu1|`` or ``|nu|`` above this ends the episode: the small-angle model (eq. 16) no longer holds [rad].
SWAY_LIMIT = 0.5

#: Observation entries: name, bound (the entry lies in ``[-bound, bound]``).
OBS_ENTRIES: tuple[tuple[str, float], ...] = (
    ("speed_error", 50.0),
    ("motor_speed_error", 50.0),
    ("drive_torque", 1.0),
    ("elastic_torque", 20.0),
    ("gripper_rope", 10.0),
    ("payload_rope", 10.0),
    ("gripper_rope_rate", 50.0),
    ("payload_rope_rate", 50.0),
    ("speed_zoom", 1.0),
    ("gripper_offset_zoom", 1.0),
    ("payload_offset_zoom", 1.0),
)
OBS_NAMES = tuple(name for name, _ in OBS_ENTRIES)
OBS_DIM = len(OBS_ENTRIES)
OBS_HIGH = np.array([b for _, b in OBS_ENTRIES], dtype=np.float32)
OBS_HIGH.setflags(write=False)
#: Number of linear (clipped, invertible) entries; the rest are tanh zoom copies.
N_LINEAR = 8

# Rows of :func:`outputs` (the task's affine outputs of the state).
(O_SPEED, O_MOTOR, O_M, O_MC, O_NU1, O_NU, O_NU1D, O_NUD,  # observation entries 0-7
 O_ZS, O_ZG, O_ZP) = range(11)  # speed error / 2 %, d_g / 5 cm, d_p / 5 cm (reward; tanh'd into obs 8-10)
#: Rows 11-18: the oscillation coordinates ``v`` of :func:`oscillation_coordinates` (reward),
#: right after the observation's rows (the vector env computes rows 0-16 in one block).
O_OSC = 11
N_OSC = 8
(O_ZC,  # (Mc - M0) / M_max (reward)
 O_DG, O_DP, O_MCN) = range(O_OSC + N_OSC, O_OSC + N_OSC + 4)  # d_g [m], d_p [m], Mc [N m] (info)
N_OUT = O_MCN + 1
#: Scale of the reward's linear oscillation term: ``z_o = 20`` is a 1 m payload swing.
OSC_LIN_SCALE = 20.0
assert (O_ZS, O_ZG, O_ZP) == tuple(range(N_LINEAR, OBS_DIM))  # output rows 0-10 = observation entries
assert O_OSC == OBS_DIM and N_OUT == 23


def obs_dim(task: Task = START) -> int:
    """The observation's length for ``task``: the shared 11 entries and the task's extra ones."""
    return OBS_DIM + len(task.extra_obs)


def obs_high(task: Task = START) -> np.ndarray:
    """The observation's bounds (float32) for ``task``."""
    if not task.extra_obs:
        return OBS_HIGH
    return np.concatenate([OBS_HIGH, np.array([e.bound for e in task.extra_obs], dtype=np.float32)])


def n_outputs(task: Task = START) -> int:
    """The number of output rows for ``task``: the shared :data:`N_OUT`, then the task's extra ones."""
    return N_OUT + task.n_extra


# --------------------------------------------------------------------------- outputs
def oscillation_reference_energy(p: CraneParams) -> float:
    """The energy unit of :func:`oscillation_coordinates` [J]: the payload rope's potential
    energy (eq. 3, quadratic) at a payload offset of ``OFFSET_TOL`` (5 cm) from the gripper,
    ``m g OFFSET_TOL^2 / (2 l)``."""
    return 0.5 * p.m * p.g * OFFSET_TOL**2 / p.l


def oscillation_coordinates(x: np.ndarray, p: CraneParams) -> np.ndarray:
    """Coordinates ``v`` ``(..., 8)`` whose squared norm is the oscillation energy over its unit.

    The drive torque ``M`` (held) accelerates the whole crane rigidly at ``a = (M - M0)/J_tot``
    (``J_tot = J0 + J + (m1 + m) rho^2``), with every rate equal, the ropes deflected by
    ``nu1 = a rho / g``, ``nu = a rho / g`` (``beta - phi = a l1/g``, ``phi - psi = a l/g``) and the
    transmission strained by ``Mc = M0 + (J_tot - J0) a`` (eq. 16 with all accelerations
    equal). The oscillation energy is the energy of the motion relative to that quasi-static
    state: the kinetic energy (eq. 2) of the rates relative to the centre-of-momentum rate, plus
    the potential (eq. 3, quadratic, ``Kq``) of the positions' deviation from it::

        E_osc = 1/2 (q' - v_cm)^T Mq (q' - v_cm) + 1/2 dq^T Kq dq = |v|^2 E_ref

    with ``E_ref`` from :func:`oscillation_reference_energy`. It is zero while the crane
    accelerates without swinging, and at the end (``M = M0``: ``a = 0``) it is zero only when
    the crane turns steadily with the ropes vertical and no oscillation in the transmission:
    the anti-sway start penalises what is left to oscillate, not the sway an acceleration needs.
    Affine in ``x`` (so it folds into :class:`TaskMaps`).
    """
    from scipy.linalg import sqrtm

    x = np.asarray(x, dtype=np.float64)
    q, qd, M = x[..., dyn.Q], x[..., dyn.QD], x[..., dyn.I_M]
    Mq, _, Kq = p.matrices()
    inertia = np.diag(Mq)
    J_tot = inertia.sum()
    a = (M - p.M0) / J_tot  # rigid-body acceleration under the held torque
    beta = q[..., 1]
    ab = (p.M0 + (J_tot - p.J0) * a) / p.c  # alpha - beta: Mc / c (rates equal: no b2 term)
    bp = a * p.l1 / p.g  # beta - phi: k1 (beta - phi) = (m1 + m) rho^2 a
    pp = a * p.l / p.g  # phi - psi: k2 (phi - psi) = m rho^2 a
    dq = q - np.stack([beta + ab, beta, beta - bp, beta - bp - pp], axis=-1)
    dqd = qd - ((qd @ inertia) / J_tot)[..., None]
    scale = np.sqrt(0.5 / oscillation_reference_energy(p))
    K_half = np.real(sqrtm(Kq))  # symmetric square root: dq^T Kq dq = |K_half dq|^2
    return scale * np.concatenate([np.sqrt(inertia) * dqd, dq @ K_half], axis=-1)


def outputs(x: np.ndarray, p: CraneParams, target_speed: float, task: Task = START) -> np.ndarray:
    """Every quantity an env reads from the (task-frame) state ``x`` ``(..., 9)``, shape
    ``(..., n_outputs(task))``.

    Affine in ``x``; see the module table for rows 0-7, then ``(beta'/w - f)/SPEED_TOL``,
    ``d_g/OFFSET_TOL``, ``d_p/OFFSET_TOL``, the 8 oscillation coordinates of
    :func:`oscillation_coordinates`, ``(Mc - M0)/M_max``, ``d_g``, ``d_p``, ``Mc`` (rows ``O_*``), then
    the task's :meth:`~crane_env.tasks.base.Task.extra_outputs`.
    """
    x = np.asarray(x, dtype=np.float64)
    y, (d_g, d_p, Mc) = _observed_outputs(x, p, target_speed, task)
    info = np.stack([(Mc - p.M0) / p.M_max, d_g, d_p, Mc], axis=-1)
    return np.concatenate([y, oscillation_coordinates(x, p), info, task.extra_outputs(x, p, target_speed)], axis=-1)


def observed_outputs(x: np.ndarray, p: CraneParams, target_speed: float, task: Task = START) -> np.ndarray:
    """Rows 0-10 of :func:`outputs` ``(..., 11)``, the observation's shared entries before clipping
    (without the oscillation coordinates: what a model of the readings needs, cheaply)."""
    return _observed_outputs(np.asarray(x, dtype=np.float64), p, target_speed, task)[0]


def _observed_outputs(x: np.ndarray, p: CraneParams, target_speed: float, task: Task):
    q, qd, M = x[..., dyn.Q], x[..., dyn.QD], x[..., dyn.I_M]
    nu1, nu = dyn.rope_deviations(q, p)  # eq. 5
    nu1_d, nu_d = dyn.rope_deviations(qd, p)  # eq. 5 differentiated (it is linear)
    d_g, d_p = dyn.offsets(q, p)  # SPEC §1
    Mc = dyn.elastic_torque(q, qd, p)  # SPEC §1
    f = task.final_speed
    e_speed = qd[..., 1] / target_speed - f
    y = np.stack(
        [
            e_speed,
            qd[..., 0] / target_speed - f,
            M / p.M_max,
            Mc / p.M_max,
            nu1 / NU_SCALE,
            nu / NU_SCALE,
            nu1_d / NU_RATE_SCALE,
            nu_d / NU_RATE_SCALE,
            e_speed / SPEED_TOL,
            d_g / OFFSET_TOL,
            d_p / OFFSET_TOL,
        ],
        axis=-1,
    )
    return y, (d_g, d_p, Mc)


def output_rows(y: np.ndarray) -> np.ndarray:
    """Outputs ``y`` ``(..., k)`` as contiguous rows ``(k, prod(...))``: the layout of the batched
    definitions below (one contiguous row per quantity; the vector env keeps its outputs so)."""
    y = np.asarray(y)
    return np.ascontiguousarray(np.moveaxis(y, -1, 0).reshape(y.shape[-1], -1))


class RowsWork:
    """Reusable buffers of :func:`reward_rows`, :func:`reward_sway_rows` and
    :func:`observation_rows` for ``n`` envs (the vector env allocates them once; the functions
    allocate them when not given).

    ``terms`` holds the reward's quantities in rows ``_K_*``: ``|nu1|``, ``|nu|``, ``|nu1'|``,
    ``|nu'|``, ``|z_s|``, ``|z_g|``, ``|z_p|`` (the absolute output rows ``O_NU1``-``O_ZP``, one call),
    ``z_o``, ``|dm|``, ``z_c^2``, ``e``, ``max(|m| - torque_reserve, 0)``, then the log groups (rows ``z_o``.. the last group: the
    cost's terms, one dot product), then a task's position rows (the move's: ``|z_j|``, ``|z_gt|``,
    ``|z_pt|`` in band units, the linear position term and the overspeed, :class:`~crane_env.tasks.base.TaskRows`). ``bonus`` holds the speed-in-band flag, ``still``,
    ``still x min(e, 1)``, ``usable``, the capped cost and ones (one dot product over the rows
    from the first one a weight needs). Rows a reward does not use stay zero (or finite), so that
    their zero weights add nothing: use one ``RowsWork`` per :class:`RewardConfig`. ``n_osc``: the
    number of oscillation rows that :func:`reward_rows` sums (the vector env computes the 8
    coordinates' norm from 6 rotated ones).
    """

    def __init__(self, n: int, n_osc: int = N_OSC) -> None:
        self.n = n
        self.n_osc = n_osc
        self.ones_osc = np.ones(n_osc)
        self.terms = np.zeros((_K_OS + 1, n))
        self.bonus = np.ones((6, n))
        self.flags = np.empty((3, n), dtype=bool)  # |z_s|, |z_g|, |z_p| <= 1
        self.flag = np.empty(n, dtype=bool)
        self.flag2 = np.empty(n, dtype=bool)
        self.prod = np.empty((_K_J - _K_S + 1, n))  # the factors 1 + |z| of a log group
        self.squares = np.empty((n_osc, n))
        self.tmp = np.empty(n)
        # the observation's bounds, full rows (np.minimum is twice as fast without broadcasting)
        self.obs_hi = np.repeat(_OBS_HI_COL, n, axis=1)
        self.obs_lo = -self.obs_hi


_OBS_HI_COL = np.ascontiguousarray(OBS_HIGH[:N_LINEAR, None])
_OBS_LO_COL = -_OBS_HI_COL
# rows of RowsWork.terms: |output rows O_NU1..O_ZP| (one abs), then z_o (so that the log groups'
# sources |z_s|, |z_g|, |z_p|, z_o are rows _K_S.._K_ZO), |dm|, z_c^2, e, the torque reserve's
# excess max(|m| - level, 0), the log groups (at most 4), then a task's position rows: |z_j|, |z_gt|,
# |z_pt| (the move's bands, z_j also a log source), the linear position term, the overspeed
_K_NU1, _K_NU, _K_S, _K_G, _K_P = 0, 1, O_ZS - O_NU1, O_ZG - O_NU1, O_ZP - O_NU1
_K_ZO, _K_DM, _K_ZC, _K_E, _K_TR, _K_LOG = range(_K_P + 1, _K_P + 7)
_MAX_GROUPS = 4
_K_J, _K_GT, _K_PT, _K_EP, _K_OS = range(_K_LOG + _MAX_GROUPS, _K_LOG + _MAX_GROUPS + 5)
# rows of RowsWork.bonus
_B_SPEED, _B_STILL, _B_PROGRESS, _B_USABLE, _B_COST, _B_ONES = range(6)
_ONE = np.array(1.0)  # (a 0-d array: cheaper than a python float in a ufunc call)
_ZERO = np.array(0.0)
_SWAY_BOUND = np.array(SWAY_LIMIT / NU_SCALE)


def observation_rows(
    R: np.ndarray, contiguous: bool = True, work: RowsWork | None = None, task: Task = START
) -> np.ndarray:
    """The observations ``(n, obs_dim(task))`` float32 (a new array) from output rows ``R``.

    Output rows 0-10 are the shared entries in order, rows 8-10 before their tanh; the task's
    extra entries are its first extra output rows (from :data:`N_OUT` on). The entries are rounded
    to float32 first, then clipped to their bounds (0-7 and the extra linear ones) or tanh'd
    (8-10 and the extra zoom ones). ``contiguous=False`` returns the transpose of the rows it
    computes (F-ordered, as Gymnasium's CartPole vector env returns its observations) rather than
    a C-ordered copy. ``work``: a :class:`RowsWork` of ``n`` envs (its full-size bounds).
    """
    k = len(task.extra_obs)
    O = np.empty((OBS_DIM + k, R.shape[1]), np.float32)
    np.copyto(O[:OBS_DIM] if k else O, R[:OBS_DIM], casting="unsafe")
    lin = O[:N_LINEAR]
    hi, lo = (_OBS_HI_COL, _OBS_LO_COL) if work is None else (work.obs_hi, work.obs_lo)
    np.minimum(lin, hi, out=lin)  # clip (np.clip is slower with per-entry bounds)
    np.maximum(lin, lo, out=lin)
    zoom = O[N_LINEAR:OBS_DIM] if k else O[N_LINEAR:]
    np.tanh(zoom, out=zoom)
    if k:
        np.copyto(O[OBS_DIM:], R[N_OUT : N_OUT + k], casting="unsafe")
        for i, entry in enumerate(task.extra_obs):
            row = O[OBS_DIM + i]
            if entry.zoom:
                np.tanh(row, out=row)
            else:
                np.clip(row, -entry.bound, entry.bound, out=row)
    return O.T.copy() if contiguous else O.T


def observation(y: np.ndarray, task: Task = START) -> np.ndarray:
    """The observation ``(..., obs_dim(task))`` float32 from the outputs ``y`` of :func:`outputs`
    (batched; :func:`observation_rows` on their rows)."""
    y = np.asarray(y)
    n = N_OUT + len(task.extra_obs) if task.extra_obs else OBS_DIM
    return observation_rows(output_rows(y[..., :n]), task=task).reshape(y.shape[:-1] + (obs_dim(task),))


def state_from_observation(
    obs: np.ndarray, params: CraneParams, target_speed: float | None = None, task: Task = START
) -> np.ndarray:
    """The (task-frame) plant state ``(..., 9)`` reconstructed from observations of ``task`` (batched).

    The absolute slewing angle is unobservable and fixed by ``beta = 0``, unless the task observes
    it (the move's remaining distance: ``beta`` from the target); everything else
    inverts the observation's linear entries exactly (up to float32 rounding): ``alpha - beta``
    from ``Mc`` (``Mc = c (alpha-beta) + b2 (alpha'-beta')``), ``beta - phi`` and ``phi - psi``
    from ``nu1``, ``nu`` (eq. 5), the rates from ``nu1'``, ``nu'``, ``beta'``, ``alpha'``, and ``M``.

    Args:
        obs: observations of :class:`~crane_env.env.SlewCraneEnv`.
        params: the parameters the observation was made with.
        target_speed: the env's target speed (``params.omega_star`` by default).
        task: the env's task.
    """
    o = np.asarray(obs, dtype=np.float64)
    n = obs_dim(task)
    if o.shape[-1:] != (n,):
        raise ValueError(f"obs must have shape (..., {n}), got {np.shape(obs)}")
    w = params.omega_star if target_speed is None else float(target_speed)
    f = task.final_speed
    beta_d = w * (f + o[..., 0])
    alpha_d = w * (f + o[..., 1])
    M = o[..., 2] * params.M_max
    Mc = o[..., 3] * params.M_max
    nu1, nu = o[..., 4] * NU_SCALE, o[..., 5] * NU_SCALE
    nu1_d, nu_d = o[..., 6] * NU_RATE_SCALE, o[..., 7] * NU_RATE_SCALE
    beta = task.beta_from_extra(o[..., OBS_DIM:], params) if task.extra_obs else np.zeros_like(beta_d)
    phi = beta - nu1 * params.l1 / params.rho  # eq. 5 inverted
    psi = phi - nu * params.l / params.rho
    phi_d = beta_d - nu1_d * params.l1 / params.rho
    psi_d = phi_d - nu_d * params.l / params.rho
    alpha = beta + (Mc - params.b2 * (alpha_d - beta_d)) / params.c  # Mc (SPEC §1) inverted
    return np.stack([alpha, beta, phi, psi, alpha_d, beta_d, phi_d, psi_d, M], axis=-1)


# --------------------------------------------------------------------------- reward
@dataclass(frozen=True)
class _RewardPlan:
    """How :func:`reward_rows` evaluates a :class:`RewardConfig`'s formula (unchanged): the weights
    over the scale, zero-weight terms skipped, and the log terms whose weights are 1-4 times the
    smallest one summed as one log: ``w (k1 log(1 + |z1|) + k2 log(1 + |z2|)) = w log((1 + |z1|)^k1
    (1 + |z2|)^k2)`` (with the default weights, one log per step).

    Attributes:
        groups: per log term, its row in ``RowsWork.terms``, its sources' rows (``_K_S``..``_K_ZO``)
            and their powers.
        src: the rows ``[a, b)`` of ``RowsWork.terms`` that hold all the groups' sources.
        dm, zc, osc, e, tr: whether the torque change, ``z_c^2``, ``z_o``, ``e``, the torque
            reserve's excess are needed; tr_level: ``torque_reserve`` (0-d).
        speed, still, usable, progress: which flags the bonus needs (``still x min(e, 1)`` for the
            progress).
        cost_w: the weights of ``terms[_K_ZO : cost_hi]`` over the scale (the log ones over
            ``log_norm`` too); cost_hi: the end of the group rows, or of the task's position rows
            when the linear position or the overspeed term has a weight.
        pos: the task's position rows in use: ``(first extra band row, number of band rows, the
            linear position row, the overspeed level 1 - final_speed)`` in output rows, or ``None``.
        ep, os: whether the linear position term, the overspeed are needed.
        bonus_lo: the first row of ``RowsWork.bonus`` with a weight.
        bonus_w: the weights of the ``bonus`` rows from ``bonus_lo``: of ``(bonus_speed,
            bonus_still, -bonus_still, bonus_usable)`` over the scale, -1 (the capped cost) and
            ``cost_cap`` over the scale.
        cap: ``cost_cap`` over the scale (0-d).
        rows: the output rows the reward reads.
    """

    groups: tuple[tuple[int, tuple[int, ...], tuple[int, ...]], ...]
    src: tuple[int, int]
    dm: bool
    zc: bool
    osc: bool
    e: bool
    tr: bool
    tr_level: np.ndarray
    speed: bool
    still: bool
    usable: bool
    progress: bool
    cost_w: np.ndarray
    bonus_lo: int
    bonus_w: np.ndarray
    cap: np.ndarray
    rows: tuple[int, ...]
    cost_hi: int = _K_LOG
    pos: tuple[int, int, int, np.ndarray] | None = None
    ep: bool = False
    os: bool = False

    @classmethod
    def of(cls, cfg: "RewardConfig", task: Task = START) -> "_RewardPlan":
        s = cfg.scale
        tr_ = task.rows
        for name in ("w_position_log", "w_position_lin"):
            if getattr(cfg, name) > 0 and getattr(tr_, name[2:]) is None:
                raise ValueError(f"RewardConfig.{name} needs a task with a target position (the move), not {task.name!r}")
        sources = [(_K_ZO, cfg.w_oscillation), (_K_S, cfg.w_speed_log), (_K_G, cfg.w_offset), (_K_P, cfg.w_offset),
                   (_K_J, cfg.w_position_log)]  # fmt: skip
        terms = sorted(((w, src) for src, w in sources if w > 0), key=lambda t: (t[0], t[1]))
        by_base: dict[float, dict[int, int]] = {}  # base weight -> {source: power}
        for w, src in terms:
            base = next((b for b in by_base if w / b in (1.0, 2.0, 3.0, 4.0) and (w / b) * b == w), w)
            by_base.setdefault(base, {})[src] = round(w / base)
        groups = tuple(
            (_K_LOG + i, tuple(sorted(g)), tuple(g[k] for k in sorted(g)))
            for i, g in enumerate(by_base.values())
        )
        sources = [i for _, src, _ in groups for i in src]
        span = (min(sources), max(sources) + 1) if sources else (_K_S, _K_S)
        linear = [cfg.w_oscillation_lin / OSC_LIN_SCALE, cfg.w_torque_rate, cfg.w_elastic, cfg.w_speed_lin,
                  cfg.w_torque_reserve / (1.0 - cfg.torque_reserve)]  # fmt: skip
        logs = [b / cfg.log_norm for b in by_base]
        ep, os_ = cfg.w_position_lin > 0, cfg.w_overspeed > 0
        cost_hi = _K_LOG + len(logs)
        if ep or os_:  # the task's rows: zeros for the unused group slots and the bands
            logs += [0.0] * (_K_J - _K_LOG - len(logs)) + [0.0] * (_K_EP - _K_J) + [cfg.w_position_lin, cfg.w_overspeed / SPEED_TOL]
            cost_hi = _K_OS + 1
        cost_w = np.array(linear + logs) / s
        # the bonus rows: speed, still, progress, usable, the capped cost, ones
        bonus_w = np.array([cfg.bonus_speed, cfg.bonus_still, -cfg.bonus_still, cfg.bonus_usable, -s, cfg.cost_cap]) / s
        bonus_lo = next(i for i, w in enumerate(bonus_w) if w != 0.0)
        osc = cfg.w_oscillation > 0 or cfg.w_oscillation_lin > 0
        rows = [O_SPEED, O_M, O_ZS, O_ZG, O_ZP]
        rows += range(O_OSC, O_OSC + N_OSC) if osc else []
        rows += [O_ZC] if cfg.w_elastic > 0 else []
        pos = None
        if (tr_.bands or tr_.position_log is not None) and (cfg.bonus_usable > 0 or cfg.w_position_log > 0 or ep):  # the move's rows (bands: contiguous, the log source first)
            first = N_OUT + (tr_.bands[0] if tr_.bands else tr_.position_log)
            n_bands = len(tr_.bands) if tr_.bands else 1
            if tr_.bands and (tuple(tr_.bands) != tuple(range(tr_.bands[0], tr_.bands[0] + n_bands))
                              or (tr_.position_log is not None and tr_.position_log != tr_.bands[0])):  # fmt: skip
                raise ValueError(f"task {task.name!r}: band rows must be contiguous, the position's log row first")
            lin = N_OUT + tr_.position_lin if tr_.position_lin is not None else -1
            pos = (first, n_bands, lin, np.array(1.0 - task.final_speed))
            rows += range(first, first + n_bands)
            rows += [lin] if ep else []
        plan = cls(groups, span, cfg.w_torque_rate > 0, cfg.w_elastic > 0, osc,
                   cfg.w_speed_lin > 0 or cfg.bonus_still > 0, cfg.w_torque_reserve > 0, np.array(cfg.torque_reserve),
                   cfg.bonus_speed > 0, cfg.bonus_still > 0,
                   cfg.bonus_usable > 0, cfg.bonus_still > 0, cost_w, bonus_lo, bonus_w[bonus_lo:],
                   np.array(cfg.cost_cap / s), tuple(sorted(rows)), cost_hi, pos, ep, os_)  # fmt: skip
        for a in (plan.cost_w, plan.bonus_w, plan.cap, plan.tr_level):
            a.setflags(write=False)
        return plan


@lru_cache(maxsize=256)
def reward_plan(cfg: "RewardConfig", task: Task = START) -> _RewardPlan:
    """The (cached) :class:`_RewardPlan` of ``cfg`` for ``task``; ``ValueError`` for weights the task
    has no rows for."""
    return _RewardPlan.of(cfg, task)


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (one place to tune them; see :func:`reward_from_outputs`).

    The errors are normalised by the usable band's tolerances (``SPEED_TOL`` = 2 % of the
    target speed, ``OFFSET_TOL`` = 5 cm, SPEC §4); ``L(z) = log(1 + |z|) / log_norm``.

    Attributes:
        w_speed_log: weight of ``L`` of the speed error (log-shaped, steep near the band).
        w_speed_lin: weight of ``|beta'/w - 1|`` (a direct speed-error term: no stalling short).
        w_oscillation: weight of ``L(z_o)``, ``z_o = sqrt(E_osc / E_ref)`` the oscillation left in
            the ropes and the transmission relative to the quasi-static accelerating state
            (:func:`oscillation_coordinates`; ``z_o = 1`` is a 5 cm payload swing).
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
        bonus_usable: extra bonus while usable (speed and offsets, SPEC §4).
        cost_cap: the cost is capped at this value (keeps the reward bounded).
        log_norm: normaliser of ``L``: ``log(1 + 1/SPEED_TOL)``, so ``L = 1`` at standstill.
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

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"RewardConfig.{f.name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("cost_cap", "log_norm"):
            if getattr(self, name) <= 0:
                raise ValueError(f"RewardConfig.{name} must be positive, got {getattr(self, name)!r}")
        if not 0.0 < self.torque_reserve < 1.0:
            raise ValueError(f"RewardConfig.torque_reserve must be in (0, 1), got {self.torque_reserve!r}")

    @property
    def scale(self) -> float:
        """The normaliser that maps the reward into ``[0, 1]``."""
        return self.cost_cap + self.bonus_speed + self.bonus_still + self.bonus_usable

    @classmethod
    def coerce(cls, value: "RewardConfig | Mapping[str, float] | None", base: "RewardConfig | None" = None) -> "RewardConfig":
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


def reward_rows(
    R: np.ndarray, m_prev: np.ndarray, cfg: RewardConfig, work: RowsWork | None = None, task: Task = START
) -> np.ndarray:
    """The per-step reward in ``[0, 1]`` (a new ``(n,)`` array) from output rows ``R`` ``(n_outputs(task), n)``
    after a step that started at ``M/M_max = m_prev``: the reward's definition.

    With ``z_s, z_g, z_p`` the speed error and offsets over their tolerances (1 = the band's
    edge), ``z_o`` the oscillation amplitude over a 5 cm payload swing (the norm of the
    :func:`oscillation_coordinates`), ``e = |beta'/w - 1|``, ``L(z) = log(1 + |z|) / log_norm``,
    ``dm`` the change of ``M/M_max`` over the step, ``z_c = (Mc - M0)/M_max`` and
    ``r = max(|M|/M_max - torque_reserve, 0) / (1 - torque_reserve)``::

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
    to the target), ``o = max(beta'/w - 1, 0) / SPEED_TOL`` the overspeed. Reads only the rows :func:`reward_output_rows` (the vector env computes no others). Written for speed
    on contiguous rows (see :class:`_RewardPlan`); :func:`reward_scalar` is the same formula on
    floats, and a test checks that they agree.
    """
    return reward_sway_rows(R, m_prev, cfg, work, task)[0]


def reward_sway_rows(
    R: np.ndarray, m_prev: np.ndarray, cfg: RewardConfig, work: RowsWork | None = None, task: Task = START
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`reward_rows` and :func:`sway_rows` of output rows ``R`` (new ``(n,)`` arrays), sharing
    their absolute values: :func:`reward_program` run once."""
    calls, reward, sway = reward_program(R, m_prev, cfg, RowsWork(R.shape[1]) if work is None else work, task)
    for f in calls:
        f()
    return reward(), sway()


def reward_program(
    R: np.ndarray, m_prev: np.ndarray, cfg: RewardConfig, w: RowsWork, task: Task = START
) -> tuple[tuple[Callable[[], Any], ...], Callable[[], np.ndarray], Callable[[], np.ndarray]]:
    """The reward and the sway check of output rows ``R`` as bound numpy calls on fixed views (the
    vector env builds one per step buffer and runs it every step, :func:`reward_sway_rows` once).

    Returns ``(calls, reward, sway)``: run ``calls`` in order (they write the buffers of ``w``), then
    ``reward()`` and ``sway()`` return new ``(n,)`` arrays. ``R`` and ``m_prev`` are read when the
    calls run (views: refill them, run again). Positional outputs save some call overhead
    (``fmin``/``fmax`` where their NaN handling is :func:`reward_scalar`'s).
    """
    plan = reward_plan(cfg, task)
    K, B, F = w.terms, w.bonus, w.flags
    calls: list[Callable[[], Any]] = []

    def call(f: Callable[..., Any], *args: Any) -> None:
        calls.append(partial(f, *args))

    call(np.absolute, R[O_NU1 : O_ZP + 1], K[: _K_P + 1])  # |nu1|, |nu| (sway), |nu1'|, |nu'|, |z_s..z_p|
    if plan.pos is not None:  # the task's bands (z_j first), the linear position term, the overspeed
        first, n_bands, lin, level = plan.pos
        call(np.absolute, R[first : first + n_bands], K[_K_J : _K_J + n_bands])
        if plan.ep:
            call(np.absolute, R[lin], K[_K_EP])
    if plan.os:
        call(np.subtract, R[O_SPEED], np.array(1.0 - task.final_speed), K[_K_OS])
        call(partial(np.maximum, out=K[_K_OS]), K[_K_OS], _ZERO)
    if plan.e:
        call(np.absolute, R[O_SPEED], K[_K_E])
    if plan.dm:
        call(np.subtract, R[O_M], m_prev, K[_K_DM])
        call(np.absolute, K[_K_DM], K[_K_DM])
    if plan.zc:
        call(np.square, R[O_ZC], K[_K_ZC])
    if plan.tr:
        call(np.absolute, R[O_M], K[_K_TR])
        call(np.subtract, K[_K_TR], plan.tr_level, K[_K_TR])
        call(partial(np.maximum, out=K[_K_TR]), K[_K_TR], _ZERO)
    if plan.osc:
        call(np.square, R[O_OSC : O_OSC + w.n_osc], w.squares)
        call(np.dot, w.ones_osc, w.squares, K[_K_ZO])
        call(np.sqrt, K[_K_ZO], K[_K_ZO])
    if plan.groups:
        a, b = plan.src
        P = w.prod
        call(np.add, K[a:b], _ONE, P[: b - a])  # the factors 1 + |z| (one call for all sources)
        for row, src, powers in plan.groups:  # the product of the group's (1 + |z|)^k
            fs = [P[i - a] for i in src]
            for f, k in zip(fs, powers):
                if k == 3:
                    call(np.multiply, f, f, w.tmp)
                    call(np.multiply, f, w.tmp, f)
                elif k > 1:
                    call(np.square, f, f)
                    if k == 4:
                        call(np.square, f, f)
            if len(fs) == 1:
                call(np.copyto, K[row], fs[0])
            else:
                call(np.multiply, fs[0], fs[1], K[row])
                for f in fs[2:]:
                    call(np.multiply, K[row], f, K[row])
        logs = K[_K_LOG : _K_LOG + len(plan.groups)]
        call(np.log, logs, logs)
    cost = B[_B_COST]
    call(np.dot, plan.cost_w, K[_K_ZO : plan.cost_hi], cost)  # cost / scale
    call(np.fmin, cost, plan.cap, cost)
    if plan.usable and not (plan.speed or plan.still):  # (the default) max(|z_s|, |z_g|, |z_p|) <= 1
        call(partial(np.maximum, out=w.tmp), K[_K_S], K[_K_G])  # (NaN: not usable, as reward_scalar)
        call(partial(np.maximum, out=w.tmp), w.tmp, K[_K_P])
        for i in range(plan.pos[1] if plan.pos is not None else 0):  # the task's bands
            call(partial(np.maximum, out=w.tmp), w.tmp, K[_K_J + i])
        call(np.less_equal, w.tmp, _ONE, B[_B_USABLE])
    elif plan.speed or plan.still or plan.usable:  # (rows zero weights skip keep a flag or a one: finite)
        call(np.less_equal, K[_K_S : _K_P + 1], _ONE, F)  # in the band: speed, gripper, payload
        if plan.speed:
            call(np.copyto, B[_B_SPEED], F[0])
        call(np.logical_and, F[1], F[2], F[1])  # still
        if plan.still:
            call(np.copyto, B[_B_STILL], F[1])
        if plan.usable:
            call(np.logical_and, F[0], F[1], w.flag)
            if plan.pos is not None:  # and the task's bands
                call(partial(np.max, axis=0, out=w.tmp), K[_K_J : _K_J + plan.pos[1]])
                call(np.less_equal, w.tmp, _ONE, w.flag2)
                call(np.logical_and, w.flag, w.flag2, w.flag)
            call(np.copyto, B[_B_USABLE], w.flag)
    if plan.progress:
        call(np.fmin, K[_K_E], _ONE, B[_B_PROGRESS])
        call(np.multiply, B[_B_PROGRESS], B[_B_STILL], B[_B_PROGRESS])  # still x min(e, 1)
    call(np.fmax, K[_K_NU1], K[_K_NU], w.tmp)
    reward = partial(np.dot, plan.bonus_w, B[plan.bonus_lo :])  # (cap - capped cost + bonus) / scale
    return tuple(calls), reward, partial(np.greater, w.tmp, _SWAY_BOUND)


def reward_output_rows(cfg: RewardConfig, task: Task = START) -> tuple[int, ...]:
    """The output rows that :func:`reward_rows` reads with the weights ``cfg`` (it ignores the others)."""
    return reward_plan(cfg, task).rows


def reward_from_outputs(y: np.ndarray, m_prev: np.ndarray, cfg: RewardConfig, task: Task = START) -> np.ndarray:
    """:func:`reward_rows` of outputs ``y`` ``(..., n_outputs(task))`` of :func:`outputs` after steps
    that started at ``M/M_max = m_prev`` (batched over the leading axes)."""
    y = np.asarray(y, dtype=np.float64)
    shape = y.shape[:-1]
    m = np.broadcast_to(np.asarray(m_prev, dtype=np.float64), shape).reshape(-1)
    return reward_rows(output_rows(y), m, cfg, task=task).reshape(shape)


def reward_scalar(f: list[float], m_prev: float, cfg: RewardConfig, task: Task | None = None) -> float:
    """:func:`reward_rows` of one step's outputs as python floats (the single env's fast path).

    ``task``: the task whose position rows and overspeed the reward charges; ``None`` when there
    are none to charge (:func:`scalar_reward_task` picks it once per env).
    """
    a_s, a_g, a_p = abs(f[O_ZS]), abs(f[O_ZG]), abs(f[O_ZP])
    e, dm, zc = abs(f[O_SPEED]), abs(f[O_M] - m_prev), f[O_ZC]
    excess = max(abs(f[O_M]) - cfg.torque_reserve, 0.0) / (1.0 - cfg.torque_reserve)
    z_o = math.hypot(*f[O_OSC : O_OSC + N_OSC])
    log_cost = (
        cfg.w_speed_log * math.log1p(a_s)
        + cfg.w_offset * (math.log1p(a_g) + math.log1p(a_p))
        + cfg.w_oscillation * math.log1p(z_o)
    ) / cfg.log_norm
    cost = min(
        cfg.cost_cap,
        log_cost + cfg.w_speed_lin * e + cfg.w_oscillation_lin * z_o / OSC_LIN_SCALE
        + cfg.w_torque_rate * dm + cfg.w_elastic * zc * zc + cfg.w_torque_reserve * excess
        + (0.0 if task is None else _position_cost(f, cfg, task)),
    )
    speed_ok, still = a_s <= 1.0, a_g <= 1.0 and a_p <= 1.0
    usable = speed_ok if task is None else speed_ok and all(abs(f[N_OUT + i]) <= 1.0 for i in task.rows.bands)
    bonus = cfg.bonus_speed * speed_ok + still * (cfg.bonus_still * (1.0 - min(e, 1.0)) + cfg.bonus_usable * usable)
    return (cfg.cost_cap - cost + bonus) / cfg.scale


def scalar_reward_task(cfg: RewardConfig, task: Task) -> Task | None:
    """The ``task`` argument of :func:`reward_scalar` for an env: ``task`` if it has position rows or
    ``cfg`` charges the overspeed, else ``None`` (the start-up's step skips those terms)."""
    rows = task.rows
    has_rows = rows.bands or rows.position_log is not None or rows.position_lin is not None
    return task if has_rows or cfg.w_overspeed > 0 else None


def _position_cost(f: list[float], cfg: RewardConfig, task: Task) -> float:
    """:func:`reward_scalar`'s position and overspeed terms (tasks with a target position, the speed limit)."""
    rows = task.rows
    cost = cfg.w_overspeed * max(f[O_SPEED] - (1.0 - task.final_speed), 0.0) / SPEED_TOL
    if rows.position_log is not None:
        cost += cfg.w_position_log * math.log1p(abs(f[N_OUT + rows.position_log])) / cfg.log_norm
    if rows.position_lin is not None:
        cost += cfg.w_position_lin * abs(f[N_OUT + rows.position_lin])
    return cost


def sway_rows(R: np.ndarray) -> np.ndarray:
    """``|nu1|`` or ``|nu|`` above :data:`SWAY_LIMIT` (a new ``(n,)`` array) from output rows ``R``
    (:func:`reward_sway_rows` computes it with the reward)."""
    S = np.abs(R[O_NU1 : O_NU + 1])
    np.maximum(S[0], S[1], out=S[0])
    return np.greater(S[0], _SWAY_BOUND)


def sway_exceeded(y: np.ndarray) -> np.ndarray:
    """:func:`sway_rows` of outputs ``y`` ``(..., 23)`` (batched)."""
    y = np.asarray(y)
    return sway_rows(output_rows(y[..., : O_NU + 1])).reshape(y.shape[:-1])


# --------------------------------------------------------------------------- the step as one matrix
@dataclass(frozen=True)
class TaskMaps:
    """A control step and a task's outputs as one matrix, for given parameters (SPEC §3).

    With ``z = (x, M_cmd, 1)`` (11 entries), ``G @ z`` is ``(x_next, outputs(x_next))`` (``9 +
    n_outputs(task)`` entries, 32 for the start-up): RK4's affine map over ``n_sub`` substeps
    (:func:`~crane_env.simulate.torque_drive_plant`) followed by the affine :func:`outputs`.
    ``M_cmd`` must already be clipped to ``M_max``.

    Attributes:
        params, target_speed, task: what the maps were built for.
        plant: the cached :class:`~crane_env.simulate.TorqueDrivePlant` (its substeps, for recording).
        G: ``(9 + n_out, 11)`` the step map; ``H``, ``h0``: ``outputs(x) = H @ x + h0``.
        y0: the task's initial state (``theta = 0``: eq. 17 for the start-up, ``M = M0``) and its outputs.
    """

    params: CraneParams
    target_speed: float
    task: Task
    plant: TorqueDrivePlant
    G: np.ndarray
    H: np.ndarray
    h0: np.ndarray
    y0: np.ndarray

    def rows(self, x: np.ndarray) -> np.ndarray:
        """``(x, outputs(x))`` ``(32,)`` of a plant state ``x`` ``(9,)``: the layout of ``y0`` and of ``G``'s product."""
        return _state_rows(x, self.H, self.h0)


def _state_rows(x: np.ndarray, H: np.ndarray, h0: np.ndarray) -> np.ndarray:
    return np.concatenate([x, H @ x + h0])


def task_maps(p: CraneParams, target_speed: float, dt: float, n_sub: int, task: Task = START) -> TaskMaps:
    """Build (and cache) the :class:`TaskMaps` for parameters ``p`` and ``task`` (cached per task
    class: the maps do not depend on a task's options, e.g. the move's target).

    Raises:
        ValueError: if RK4 is unstable at substep ``dt/n_sub`` for these parameters (the
            spectral radius of the step exceeds 1): use more substeps; or if the parameters are so
            extreme (e.g. a length of 1e-200 m) that the model is not finite.
    """
    return _task_maps(p, float(target_speed), dt, n_sub, type(task))


@lru_cache(maxsize=512)
def _task_maps(p: CraneParams, target_speed: float, dt: float, n_sub: int, kind: type[Task]) -> TaskMaps:
    from scipy.linalg import LinAlgWarning

    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"), warnings.catch_warnings():
            warnings.simplefilter("error", LinAlgWarning)
            return _build_maps(p, target_speed, dt, n_sub, kind())
    except (FloatingPointError, ZeroDivisionError, np.linalg.LinAlgError, LinAlgWarning) as exc:
        raise ValueError(f"these CraneParams give no finite model ({type(exc).__name__}: {exc}): {p}") from None


def _build_maps(p: CraneParams, target_speed: float, dt: float, n_sub: int, task: Task) -> TaskMaps:
    plant = torque_drive_plant(p, dt, n_sub)
    radius = float(np.max(np.abs(np.linalg.eigvals(plant.affine.Phi))))
    aff = plant.affine
    n = dyn.N_TORQUE
    if not radius <= 1.0 + 1e-6:  # (the rigid-body mode is a Jordan block at 1: eigvals jitter by ~1e-8)
        raise ValueError(
            f"n_substeps={n_sub}: RK4 at h={dt / n_sub:g} s is unstable for these parameters "
            f"(spectral radius {radius:.6g} > 1); increase n_substeps"
        )
    # outputs() is affine: read H and h0 off it by probing (one source of truth)
    probes = np.vstack([np.zeros((1, n)), np.eye(n)])
    out = outputs(probes, p, target_speed, task)
    h0 = out[0]
    H = (out[1:] - h0).T
    step = np.column_stack([aff.Phi, aff.gamma_u, aff.gamma_c])  # x_next = step @ (x, u, 1)
    out_map = H @ step
    out_map[:, -1] += h0
    G = np.ascontiguousarray(np.vstack([step, out_map]))
    y0 = _state_rows(task.initial_state(p, target_speed), H, h0)
    for a in (G, H, h0, y0):
        a.setflags(write=False)
    return TaskMaps(p, float(target_speed), task, plant, G, H, h0, y0)


# --------------------------------------------------------------------------- reset options, randomisation
#: Ranges of the parameters drawn at each reset by ``SlewCraneRandom-v0`` (``c``: +-20 % of the base value).
DEFAULT_PARAM_RANGES: dict[str, tuple[float, float]] = {
    "m": (1000.0, 3000.0),
    "m1": (250.0, 1000.0),
    "l": (3.0, 8.0),
    "l1": (6.0, 15.0),
    "rho": (15.0, 35.0),
}
C_SPREAD = 0.2
_FIELDS = tuple(f.name for f in dataclasses.fields(CraneParams))
#: Keys of ``reset(options=...)`` besides the CraneParams fields.
OPTION_KEYS = ("target_speed", "param_ranges")


def default_param_ranges(base: CraneParams) -> dict[str, tuple[float, float]]:
    """:data:`DEFAULT_PARAM_RANGES` plus ``c`` within +-20 % of ``base.c``."""
    return {**DEFAULT_PARAM_RANGES, "c": ((1.0 - C_SPREAD) * base.c, (1.0 + C_SPREAD) * base.c)}


def merge_param_ranges(ranges: Mapping[str, tuple[float, float]], overrides: Mapping[str, Any] | None):
    """``ranges`` updated with ``overrides`` (``{field: (low, high)}``; ``None`` stops drawing a field).

    Raises:
        ValueError: for an unknown field, or a range that is not two finite numbers ``low <= high``.
    """
    if overrides is None:
        return dict(ranges)
    if not isinstance(overrides, Mapping):
        raise ValueError(f"param_ranges must be a mapping {{field: (low, high)}}, got {overrides!r}")
    out = dict(ranges)
    for name, rng in overrides.items():
        if name not in _FIELDS:
            raise ValueError(f"param_ranges: unknown CraneParams field {name!r}")
        if rng is None:
            out.pop(name, None)
            continue
        try:
            lo, hi = (float(v) for v in rng)
        except (TypeError, ValueError):
            raise ValueError(f"param_ranges[{name!r}] must be (low, high), got {rng!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"param_ranges[{name!r}] must be finite with low <= high, got {rng!r}")
        out[name] = (lo, hi)
    return out


def check_param_ranges(base: CraneParams, ranges: Mapping[str, tuple[float, float]]) -> None:
    """Refuse ``ranges`` (over ``base``) if some plant they can draw is invalid, before any draw.

    CraneParams' constraints are positivity (worst at the ranges' lows) and ``M0`` below ``Mk``
    and ``M_max`` (worst at the highest ``M0``, the lowest ``Mk`` and ``M_max``): the plant at
    that corner is valid if and only if every drawable plant is.

    Raises:
        ValueError: naming the range and the constraint it breaks.
    """
    if not ranges:
        return
    corner = {name: (hi if name == "M0" else lo) for name, (lo, hi) in ranges.items()}
    try:
        base.replace(**corner)
    except ValueError as exc:
        raise ValueError(f"param_ranges can draw an invalid plant: {exc}") from None


def real_array(value: Any, what: str, shape: str) -> np.ndarray:
    """``value`` as a float64 array, if it holds real numbers (bool, int or float dtype).

    Complex numbers, strings, dates and objects are refused rather than cast (numpy would drop
    an imaginary part, parse ``"0.5"`` or count days).

    Raises:
        ValueError: naming ``what`` and the expected ``shape``, for anything else.
    """
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a float array of shape {shape}, got {value!r}") from None
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{what} must be real numbers (a float array of shape {shape}), got dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)


def positive(name: str, value: Any) -> float:
    """``value`` as a positive finite float; else ``ValueError`` naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return v


def check_target_speed(value: Any) -> float | None:
    """``None`` or a positive finite target speed [rad/s]; else ``ValueError``."""
    return None if value is None else positive("target_speed", value)


def episode_setup(
    options: Mapping[str, Any] | None,
    base: CraneParams,
    target_speed: float | None,
    ranges: Mapping[str, tuple[float, float]] | None,
    rng: np.random.Generator,
    task: Task = START,
) -> tuple[CraneParams, float, float]:
    """Parameters, reference speed and target angle of one episode, from the env's configuration
    and ``reset`` options.

    Randomised fields (``ranges`` not ``None``) are drawn uniformly with ``rng`` in the ranges'
    order; CraneParams fields in ``options`` override both the base and the drawn values;
    ``options["param_ranges"]`` updates the ranges for this reset; ``options["target_speed"]``
    the target (``None``: the episode's ``omega*``); the task's own keys (the move's
    ``target_angle``) its target angle (:meth:`~crane_env.tasks.base.Task.episode_angle`, drawn
    with ``rng`` after the parameters).

    Raises:
        ValueError: for an unknown option, a bad value, or ``param_ranges`` without randomisation.
    """
    options = {} if options is None else options
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict or None, got {options!r}")
    unknown = sorted(set(options) - set(_FIELDS) - set(OPTION_KEYS) - set(task.option_keys))
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {', '.join(map(repr, unknown))}; "
            f"allowed: CraneParams fields, {', '.join(OPTION_KEYS + task.option_keys)}"
        )
    changes: dict[str, float] = {}
    if "param_ranges" in options:
        if ranges is None:
            raise ValueError("options['param_ranges'] needs a randomised env (randomize=True, SlewCraneRandom-v0)")
        ranges = merge_param_ranges(ranges, options["param_ranges"])
        check_param_ranges(base, ranges)
    if ranges is not None:
        for name, (lo, hi) in ranges.items():
            changes[name] = float(rng.uniform(lo, hi))
    changes.update({k: v for k, v in options.items() if k in _FIELDS})
    params = base.replace(**changes) if changes else base
    if "target_speed" in options:
        target_speed = check_target_speed(options["target_speed"])
    theta = task.episode_angle(options, rng)
    return params, params.omega_star if target_speed is None else target_speed, theta
