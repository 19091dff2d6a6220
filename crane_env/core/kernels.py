"""The step's per-env definitions: the reward's ``v0`` terms, the aligned reward's account, the
observation and the terminations, written once for both shells and compiled for one env and for rows.

Each definition is a function of the step's outputs ``y`` (the rows of
:func:`~crane_env.core.layout.outputs`, then the task's extra and signal rows) and of the step's
*program* ``p`` (:data:`crane_env.core.program.PROGRAM`, one record: the reward's weights, the
account's constants, the observation's table, the trip; made by
:meth:`crane_env.core.config.EnvConfig.program`), written in numpy's functions and a few primitives
of this module (:func:`select`, :func:`at_most`, :func:`at_least`, :func:`norm`, :func:`largest_abs`,
:func:`put_clipped`, :func:`put_tanh`; on rows, some are compiled loops along the rows), with no
branch on a value of the outputs. So each definition runs three ways:

* **compiled, for one env** (numba's ``register_jitable``; ``y`` one env's float64 vector, the
  primitives' compiled overloads): the single env (:class:`~crane_env.env.SlewCraneEnv`) calls
  :func:`step_env`, its whole step's definitions in one call. A numpy call on a tiny array costs
  about a microsecond (spec §5); the compiled step a fraction of one.
* **compiled, for ``N`` envs** (``y`` rows ``(k, N)``; the primitives' overloads for arrays): numba's
  array expressions, a loop over all envs per operation, no Python call per operation.
  :class:`crane_env.core.program.Rows` evaluates the reward and the account so for the vector env
  (:class:`~crane_env.vector_env.SlewCraneVectorEnv`) above ``Rows.LOOP_MAX`` envs, and compiled env
  by env up to it (each operation on rows allocates its array, which costs more than a few envs'
  loop).
* **in numpy, for ``N`` envs** (``y`` rows, ``p`` a dict of the record's fields): the observation (the
  vector env's float32 ``tanh``, as it always was) and the sway limit; the others' Python form, which
  the tests compare.

They agree to rounding (``tests/test_core.py``; the compiled ``tanh`` in float64, numpy's in
float32). The formulas are documented by :func:`crane_env.core.reward.reward` (the ``v0`` terms,
spec §6) and :mod:`crane_env.core.account` (the aligned reward, spec §11), which also write their
parts of the program. The functions compile at their first call and are cached on disk beside this
module (``cache=True``); :func:`crane_env.core.program.warm_up` compiles them ahead. Everything the
compiled code inlines is in this file (numba's cache is renewed only when the file of the function
it caches changes); so are the output rows it reads, mirrored as literals and checked against
:mod:`~crane_env.core.layout` at import.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload, register_jitable

from .. import metrics
from . import layout

# the output rows the definitions read (crane_env.core.layout; checked below)
O_SPEED, O_M, O_NU1, O_NU, O_ZS, O_ZG, O_ZP, O_OSC, N_OSC, O_ZC = 0, 2, 4, 5, 8, 9, 10, 11, 8, 19
SPEED_TOL = 0.02
SWAY_BOUND = 5.0  # SWAY_LIMIT / NU_SCALE: the sway limit in the observation's units of the rope angles
_MIRRORED = (
    (O_SPEED, layout.O_SPEED),
    (O_M, layout.O_M),
    (O_NU1, layout.O_NU1),
    (O_NU, layout.O_NU),
    (O_ZS, layout.O_ZS),
    (O_ZG, layout.O_ZG),
    (O_ZP, layout.O_ZP),
    (O_OSC, layout.O_OSC),
    (N_OSC, layout.N_OSC),
    (O_ZC, layout.O_ZC),
    (SPEED_TOL, metrics.SPEED_TOL),
    (SWAY_BOUND, layout.SWAY_LIMIT / layout.NU_SCALE),
)
if any(a != b for a, b in _MIRRORED):  # pragma: no cover (a layout change must be made here too)
    raise ImportError("crane_env.core.kernels: its mirrored output rows differ from crane_env.core.layout's")

#: The account's constants (crane_env.core.account): each potential term's cap, ``L``'s normaliser
#: ``1 / log(50)``, the linear oscillation term's cap [1 m swings] and scale.
CAP, INV_LOG_NORM, CAP_LIN, INV_OSC_LIN = 2.0, 1.0 / math.log(50.0), 5.0, 1.0 / layout.OSC_LIN_SCALE
INV_SPEED_TOL = 1.0 / SPEED_TOL

#: The account's kinds (``account`` field): none, one per episode, one per segment (manual mode).
NO_ACCOUNT, EPISODE_ACCOUNT, SEGMENT_ACCOUNT = 0, 1, 2
#: The carry's entries (per env): the charge of a step from the last outputs, their potential, the
#: steps charged, the last step outside the band, the progress scale ``T_r``; a segment account's:
#: the step its segment started at and the episode's length [steps]. The single env keeps the last
#: step's ``M / M_max`` after them (``C_M``).
C_OUT, C_PHI, C_CHARGED, C_LAST_OUT, C_TR, C_SEG, C_HORIZON, C_M = range(8)
CARRY = 7


def select(cond, a, b):
    """``a`` where ``cond``, else ``b``: ``np.where`` on rows; in compiled code ``a if cond else b``."""
    return np.where(cond, a, b)


@overload(select)
def _select_compiled(cond, a, b):
    if isinstance(cond, types.Array):  # (rows)
        return lambda cond, a, b: np.where(cond, a, b)

    def impl(cond, a, b):
        return a if cond else b

    return impl


def norm(y, a, b):
    """The Euclidean norm of rows ``a..b-1`` of ``y`` (per env): a sum of squares by BLAS on rows; in
    compiled code a loop."""
    block = y[a:b]
    return np.sqrt(np.ones(b - a) @ np.square(block))


@overload(norm)
def _norm_compiled(y, a, b):
    if y.ndim == 2:  # (rows: one pass over each)

        def rows_impl(y, a, b):
            s = np.zeros(y.shape[1])
            for i in range(a, b):
                r = y[i]
                for j in range(r.shape[0]):
                    s[j] += r[j] * r[j]
            for j in range(s.shape[0]):
                s[j] = math.sqrt(s[j])
            return s

        return rows_impl

    def impl(y, a, b):
        s = 0.0
        for i in range(a, b):
            s += y[i] * y[i]
        return math.sqrt(s)

    return impl


def at_most(x, c):
    """``min(x, c)`` of values ``x`` and a number ``c``."""
    return np.minimum(x, c)


@overload(at_most)
def _at_most_compiled(x, c):
    if isinstance(x, types.Array):
        return lambda x, c: np.minimum(x, c)

    def impl(x, c):
        return c if c < x else x

    return impl


def at_least(x, c):
    """``max(x, c)`` of values ``x`` and a number ``c``."""
    return np.maximum(x, c)


@overload(at_least)
def _at_least_compiled(x, c):
    if isinstance(x, types.Array):
        return lambda x, c: np.maximum(x, c)

    def impl(x, c):
        return c if c > x else x

    return impl


@register_jitable
def clip(v, h):
    """``v`` clipped to ``[-h, h]`` (a NaN stays NaN)."""
    return h if v > h else (-h if v < -h else v)


def put_clipped(out, a, b, y, row, bounds):
    """``out[a:b]`` = rows ``row..`` of ``y`` clipped to ``[-bounds[i], bounds[i]]``, rounded to
    ``out``'s float32 (on rows: a compiled loop along each row, one pass)."""
    _clipped_rows(out, a, b, y, row, bounds)


@njit(cache=True)
def _clipped_rows(out, a, b, y, row, bounds):
    for i in range(a, b):
        h, src, dst = bounds[i], y[row + i - a], out[i]
        for j in range(src.shape[0]):
            dst[j] = clip(src[j], h)


@overload(put_clipped)
def _put_clipped_compiled(out, a, b, y, row, bounds):
    def impl(out, a, b, y, row, bounds):
        for i in range(a, b):
            out[i] = clip(y[row + i - a], bounds[i])

    return impl


def put_tanh(out, a, b, y, row):
    """``out[a:b] = tanh`` of rows ``row..`` of ``y``, rounded to ``out``'s float32 (on rows: ``tanh`` in
    float32, in place, the block at once: to a rounding the same)."""
    o = out[a:b]
    np.copyto(o, y[row : row + b - a], casting="unsafe")
    np.tanh(o, out=o)


@overload(put_tanh)
def _put_tanh_compiled(out, a, b, y, row):
    def impl(out, a, b, y, row):
        for i in range(a, b):
            out[i] = math.tanh(y[row + i - a])

    return impl


def largest_abs(y, rows, n):
    """The largest ``|y[r]|`` of the first ``n`` rows ``rows`` (the band's level: ``<= 1`` inside); on
    rows ``(k, N)`` a compiled loop along the rows (a NaN propagates, as in ``np.maximum``)."""
    out = np.empty(y.shape[1])
    _largest_abs_rows(y, rows, n, out)
    return out


@njit(cache=True)
def _largest_abs_rows(y, rows, n, out):
    first = y[rows[0]]
    for i in range(first.shape[0]):
        out[i] = abs(first[i])
    for k in range(1, n):
        r = y[rows[k]]
        for i in range(r.shape[0]):
            v, o = abs(r[i]), out[i]
            out[i] = v if (v > o or v != v) else o


@overload(largest_abs)
def _largest_abs_compiled(y, rows, n):
    def impl(y, rows, n):
        level = np.abs(y[rows[0]])
        for j in range(1, n):
            level = np.maximum(level, np.abs(y[rows[j]]))
        return level

    return impl


# --------------------------------------------------------------------------- the definitions
# Each is written once for one env's outputs (compiled, scalars) and for rows of N envs (compiled or
# numpy, rows): numpy's functions, `select` for a choice per env, no branch on a value of the outputs.
@register_jitable
def oscillation(y, p):
    """``z_o``: the norm of the oscillation coordinates (rows ``O_OSC..O_OSC + p["n_osc"]``: all
    :data:`N_OSC`, or the vector env's rotated rows, the same norm in fewer)."""
    return norm(y, O_OSC, O_OSC + p["n_osc"])


@register_jitable
def sway(y):
    """Whether ``|nu1|`` or ``|nu|`` is past the sway limit (the small-angle model no longer holds)."""
    return np.maximum(np.abs(y[O_NU1]), np.abs(y[O_NU])) > SWAY_BOUND


@register_jitable
def log_term(cost, f, x, w, k):
    """One ``L`` term ``w log(1 + x)`` of the ``v0`` reward: into the product ``f`` as ``(1 + x)^k`` if
    it is in the logarithm group (``k = w / w_log``, 1-4: :func:`crane_env.core.reward.fill_program`),
    else into ``cost`` with its own ``log1p``."""
    if k:
        g = 1.0 + x
        for _ in range(k):
            f = f * g
    elif w:
        cost = cost + w * np.log1p(x)
    return cost, f


@register_jitable
def legacy_reward(y, m_prev, p):
    """The ``v0`` reward's terms (:func:`crane_env.core.reward.reward`) of outputs ``y`` after a step
    that started at ``M/M_max = m_prev``; the terms of zero weight left out. The ``L`` terms whose
    weights are 1-4 times the smallest share one logarithm: ``w log(1 + a) + 2 w log(1 + b) =
    w log((1 + a)(1 + b)^2)`` (a logarithm costs as much as ten products). (``cost`` and ``r`` are
    values the function made: summed into in place on rows.)"""
    a_s = np.abs(y[O_ZS])
    e = np.abs(y[O_SPEED])
    z_o = oscillation(y, p) if p["w_o"] or p["w_ol"] else e
    cost, f = log_term(0.0 * e, 1.0 + 0.0 * e, a_s, p["w_s"], p["k_s"])
    if p["w_g"]:
        cost, f = log_term(cost, f, np.abs(y[O_ZG]), p["w_g"], p["k_g"])
        cost, f = log_term(cost, f, np.abs(y[O_ZP]), p["w_g"], p["k_g"])
    if p["w_o"]:
        cost, f = log_term(cost, f, z_o, p["w_o"], p["k_o"])
    if p["w_j"]:
        cost, f = log_term(cost, f, np.abs(y[p["r_j"]]), p["w_j"], p["k_j"])
    if p["w_log"]:
        cost += p["w_log"] * np.log(f)
    if p["w_e"]:
        cost += p["w_e"] * e
    if p["w_ol"]:
        cost += p["w_ol"] * z_o
    if p["w_dm"]:
        cost += p["w_dm"] * np.abs(y[O_M] - m_prev)
    if p["w_c"]:
        cost += p["w_c"] * y[O_ZC] * y[O_ZC]
    if p["w_tr"]:
        cost += p["w_tr"] * at_least(np.abs(y[O_M]) - p["level"], 0.0)
    if p["w_lin"]:
        cost += p["w_lin"] * np.abs(y[p["r_lin"]])
    if p["w_os"]:
        cost += p["w_os"] * at_least(y[O_SPEED] - p["over"], 0.0)
    r = p["cap"] - at_most(cost, p["cap"])
    if p["b_speed"]:
        r += select(a_s <= 1.0, p["b_speed"], 0.0)
    if p["b_still"]:  # (both offsets in their band)
        still = np.maximum(np.abs(y[O_ZG]), np.abs(y[O_ZP])) <= 1.0
        r += p["b_still"] * still * (1.0 - at_most(e, 1.0))
    if p["b_usable"]:
        r += select(largest_abs(y, p["band"], p["n_band"]) <= 1.0, p["b_usable"], 0.0)
    r /= p["scale"]
    return r


@register_jitable
def excess_log(z, cap):
    """``min(log(1 + max(z - 1, 0)) / log(50), cap)``, as ``log(max(z, 1))`` (the same value: a
    logarithm costs half a ``log1p``)."""
    return at_most(np.log(at_least(z, 1.0)) * INV_LOG_NORM, cap)


@register_jitable
def lowest(t_r, p):
    """The lowest potential of an episode of progress scale ``t_r``."""
    return -CAP * (t_r + p["t_band"] + p["t_osc"]) - CAP_LIN * p["t_osc_lin"]


@register_jitable
def potential(y, t_r, p):
    """``Phi(y)`` (:mod:`crane_env.core.account`) of an episode of progress scale ``t_r``."""
    a_lin = np.abs(y[p["lin_row"]])
    if p["log_row"] < 0:
        z = a_lin * INV_SPEED_TOL
    else:
        z = np.abs(y[p["log_row"]])
    z_o = oscillation(y, p)
    phi = at_most(a_lin, CAP) * t_r  # (a new value: summed into in place on rows)
    phi += excess_log(z, CAP) * p["t_band"]
    phi += excess_log(z_o, CAP) * p["t_osc"]
    if p["t_osc_lin"]:
        phi += at_most(at_least(z_o - 1.0, 0.0) * INV_OSC_LIN, CAP_LIN) * p["t_osc_lin"]
    return -phi


@register_jitable
def outside(level, p):
    """The charge, in steps, of a step that starts at the band level ``level``: 1 outside, 0 inside;
    ``graded``: ``min(L(level), 1)``."""
    if p["graded"]:
        return excess_log(level, 1.0)
    return (level > 1.0) * 1.0


@register_jitable
def account_begin(y, t_r, p):
    """The carry (:data:`CARRY` values) of an account opened at an episode's first outputs ``y``:
    ``Phi(y_0) := 0``; a segment account's segment start and horizon (else 0)."""
    level = largest_abs(y, p["yband"], p["n_yband"])
    horizon = y[p["horizon_row"]] * 1.0 if p["account"] == SEGMENT_ACCOUNT else 0.0 * level
    zero = 0.0 * level
    return outside(level, p), zero, zero, select(level <= 1.0, -1.0, 0.0), t_r + zero, zero, horizon


@register_jitable
def _settled(last_out, seg, charged, k, p):
    """A segment's settlement at step ``k`` (:class:`crane_env.core.account.SegmentAccount`): usable at
    its last sample, its in-band time before its final entry; else its duration."""
    if not p["settles"]:
        return 0.0 * charged
    ch = p["charge"]
    return select(last_out < k - 1.0, -ch * (last_out + 1.0 - seg - charged), -ch * (k - seg))


@register_jitable
def account_step(y, p, c, k):
    """The aligned reward of step ``k`` (1 on the episode's first) that ended at outputs ``y``; the
    carry ``c`` (one env's, or ``(CARRY, N)``) updated in place."""
    level = largest_abs(y, p["yband"], p["n_yband"])
    phi = potential(y, c[C_TR], p)
    ch, g = p["charge"], p["gamma"]
    inside = level <= 1.0
    if p["account"] == SEGMENT_ACCOUNT:
        out_prev, phi_prev = c[C_OUT] * 1.0, c[C_PHI] * 1.0  # (copies: the carry is written below)
        c[C_OUT] = outside(level, p)
        charged = c[C_CHARGED] + out_prev
        end = y[p["end_row"]] > 0.5  # a new segment starts at sample k: settle the last, potential 0
        ended = -phi_prev - out_prev * ch + _settled(c[C_LAST_OUT], c[C_SEG], charged, k, p)
        r = select(end, ended, phi * g - phi_prev - out_prev * ch)
        c[C_LAST_OUT] = select(inside, select(end, k - 1.0, c[C_LAST_OUT]), k)
        c[C_PHI] = select(end, 0.0, phi)
        c[C_CHARGED] = select(end, 0.0, charged)
        c[C_SEG] = select(end, k, c[C_SEG])
        return r
    r = phi * g - c[C_PHI] - c[C_OUT] * ch  # (from the carry before this step's)
    c[C_CHARGED] = c[C_CHARGED] + c[C_OUT]
    c[C_OUT] = outside(level, p)
    c[C_PHI] = phi
    c[C_LAST_OUT] = select(inside, c[C_LAST_OUT], k)
    return r


@register_jitable
def account_settle(p, c, k, cut, at_horizon):
    """What an episode's last step ``k`` adds (``0`` unless ``settles``): cut short (``cut``), the rest
    of the horizon outside the band, never usable, the potential dropped to its lowest; at the horizon,
    the in-band time before the final entry and the last potential's refund if usable, else the
    never-usable charge (a segment account: every segment was settled where it ended)."""
    zero = 0.0 * c[C_PHI]
    if not p["settles"]:
        return zero
    ch, g, phi = p["charge"], p["gamma"], c[C_PHI]
    if p["account"] == SEGMENT_ACCOUNT:
        h = c[C_HORIZON]
        crashed = -ch * (h - k) - ch * (h - c[C_SEG]) + g * (lowest(c[C_TR], p) - phi)
        return select(cut, crashed, zero)
    crashed = -ch * (p["n_steps"] - k) - p["never"] + g * (lowest(c[C_TR], p) - phi)
    start = c[C_LAST_OUT] + 1.0
    ended = select(start <= p["last_start"], -ch * (start - c[C_CHARGED]) - g * phi, -p["never"] + zero)
    return select(cut, crashed, select(at_horizon, ended, zero))


@register_jitable
def observe_into(y, p, out):
    """The observation of outputs ``y`` (:class:`~crane_env.core.observation.ObservationSpec`) into
    ``out`` (float32; rows ``(obs_dim, N)`` for rows): each entry its row clipped to its bound, or
    ``tanh`` of its row, rounded to float32."""
    runs = p["obs_runs"]
    for j in range(p["n_runs"]):  # (runs of entries of one kind that read consecutive rows)
        a, b, row = runs[j, 0], runs[j, 1], runs[j, 2]
        if runs[j, 3]:
            put_tanh(out, a, b, y, row)
        else:
            put_clipped(out, a, b, y, row, p["obs_bound"])


# --------------------------------------------------------------------------- one env, compiled
@njit(cache=True)
def step_env(row, prog, c, k, obs):
    """One env's step from its recorded row ``row`` (its outputs from ``p.f_col`` on, the task's signal
    rows after them), the carry ``c`` (``C_M``: the last step's ``M / M_max``) and the step's index
    ``k``: ``(reward, sway, tripped, finite)``, the observation written into ``obs`` (if
    ``p.observe``), the carry updated. A non-finite row gives reward 0 and leaves the carry and
    ``obs`` as they were (``prog``: the program, an array of one record)."""
    p = prog[0]
    s = 0.0
    for i in range(row.shape[0]):  # (finite: the sum, as the state's blow-up shows in it)
        s += row[i]
    y = row[p.f_col :]
    over = sway(y)
    trip = p.trip != 0 and y[O_SPEED] > p.trip_level
    if not math.isfinite(s):
        return 0.0, over, trip, False
    r = legacy_reward(y, c[C_M], p) if p.legacy else 0.0
    c[C_M] = y[O_M]
    if p.observe:
        observe_into(y, p, obs)
    if p.account:
        r += account_step(y, p, c, float(k))
    return r, over, trip, True


@njit(cache=True)
def begin_env(y, t_r, prog, c):
    """:func:`account_begin` of one env into its carry ``c``."""
    v = account_begin(y, t_r, prog[0])
    for i in range(CARRY):
        c[i] = v[i]


@njit(cache=True)
def settle_env(prog, c, k, cut, at_horizon):
    """:func:`account_settle` of one env."""
    return account_settle(prog[0], c, float(k), cut, at_horizon)


@njit(cache=True)
def account_env(y, prog, c, k):
    """:func:`account_step` of one env."""
    return account_step(y, prog[0], c, k)


@njit(cache=True)
def potential_env(y, t_r, prog):
    """:func:`potential` of one env."""
    return potential(y, t_r, prog[0])


@njit(cache=True)
def observe_env(y, prog, out):
    """:func:`observe_into` of one env's outputs ``y``."""
    observe_into(y, prog[0], out)


# --------------------------------------------------------------------------- N envs
@njit(cache=True)
def clip_unit(a, out):
    """The actions ``a`` ``(N,)`` clipped to ``[-1, 1]`` into ``out`` (float64): whether all are finite
    (one pass; a NaN or an infinite action is written, clipped, and reported)."""
    finite = True
    for i in range(a.shape[0]):
        v = a[i]
        finite &= math.isfinite(v)
        out[i] = clip(v, 1.0)
    return finite


@njit(cache=True)
def legacy_rewards(R, m_prev, prog, out):
    """:func:`legacy_reward` of each env (column) of rows ``R`` ``(k, N)`` into ``out`` (env by env)."""
    p = prog[0]
    for i in range(R.shape[1]):
        out[i] = legacy_reward(R[:, i], m_prev[i], p)


@njit(cache=True)
def legacy_reward_block(R, m_prev, prog, out):
    """:func:`legacy_reward` of the envs of rows ``R`` ``(k, N)`` compiled on the rows (numba's array
    expressions: a loop per operation over all envs) into ``out``."""
    out[:] = legacy_reward(R, m_prev, prog[0])


@njit(cache=True)
def account_begin_rows(R, t_r, prog, C, idx):
    """:func:`account_begin` of envs ``idx`` (their rows ``R[:, j]``, scales ``t_r[j]``) into
    ``C[:, idx]``."""
    p = prog[0]
    for j in range(idx.shape[0]):
        v = account_begin(R[:, j], t_r[j], p)
        for i in range(CARRY):
            C[i, idx[j]] = v[i]


@njit(cache=True)
def account_step_rows(R, prog, C, k, skip, out):
    """:func:`account_step` of each env of rows ``R`` (step ``k[i]``) into ``out`` (env by env); the envs
    ``skip`` (a blown-up state) keep their carry, their reward 0."""
    p = prog[0]
    for i in range(R.shape[1]):
        if skip[i]:
            out[i] = 0.0
        else:
            out[i] = account_step(R[:, i], p, C[:, i], float(k[i]))


@njit(cache=True)
def account_step_block(R, prog, C, k, skip, out):
    """:func:`account_step_rows` compiled on the rows (as :func:`legacy_reward_block`)."""
    skipped = np.flatnonzero(skip)
    kept = C[:, skipped]  # (a copy)
    out[:] = account_step(R, prog[0], C, k)
    for j in range(skipped.shape[0]):
        i = skipped[j]
        C[:, i] = kept[:, j]
        out[i] = 0.0


@njit(cache=True)
def account_settle_rows(prog, C, idx, k, cut, at_horizon, out):
    """:func:`account_settle` of envs ``idx`` (``k``, ``cut``, ``at_horizon``: of all envs) into ``out``."""
    p = prog[0]
    for j in range(idx.shape[0]):
        i = idx[j]
        out[j] = account_settle(p, C[:, i], float(k[i]), cut[i], at_horizon[i])
