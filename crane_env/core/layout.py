"""The output rows every env reads from the plant, and the observation's table (spec §4, §6, §8).

One definition, batched over leading axes, shared by :class:`crane_env.env.SlewCraneEnv` and
:class:`crane_env.vector_env.SlewCraneVectorEnv` (spec §4, §6, §8), for every task of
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

import numpy as np

from .. import dynamics as dyn
from ..metrics import OFFSET_TOL, SPEED_TOL
from ..params import CraneParams
from ..tasks import START, Task
from ..tasks.base import SPEED_ROW, VCM_ROW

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
(
    O_SPEED,
    O_MOTOR,
    O_M,
    O_MC,
    O_NU1,
    O_NU,
    O_NU1D,
    O_NUD,  # observation entries 0-7
    O_ZS,
    O_ZG,
    O_ZP,
) = range(11)  # speed error / 2 %, d_g / 5 cm, d_p / 5 cm (reward; tanh'd into obs 8-10)
#: Rows 11-18: the oscillation coordinates ``v`` of :func:`oscillation_coordinates` (reward),
#: right after the observation's rows (the vector env computes rows 0-16 in one block).
O_OSC = 11
N_OSC = 8
(
    O_ZC,  # (Mc - M0) / M_max (reward)
    O_DG,
    O_DP,
    O_MCN,
    O_VCM,
) = range(O_OSC + N_OSC, O_OSC + N_OSC + 5)  # d_g [m], d_p [m], Mc [N m] (info); v_cm / w - f (reward)
N_OUT = O_VCM + 1
#: Scale of the reward's linear oscillation term: ``z_o = 20`` is a 1 m payload swing.
OSC_LIN_SCALE = 20.0
assert (O_ZS, O_ZG, O_ZP) == tuple(range(N_LINEAR, OBS_DIM))  # output rows 0-10 = observation entries
assert O_OSC == OBS_DIM and N_OUT == 24
assert (SPEED_ROW, VCM_ROW) == (O_SPEED, O_VCM)  # (the rows a task's signal rows may read)
assert (
    O_NU == O_NU1 + 1 and O_MC == O_M + 1 and O_ZP == O_ZG + 1
)  # (pairs read as blocks: crane_env.core.step)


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
    :func:`oscillation_coordinates`, ``(Mc - M0)/M_max``, ``d_g``, ``d_p``, ``Mc``, ``v_cm/w - f`` (the
    centre-of-momentum rate's speed error: the speed without the swing) (rows ``O_*``), then
    the task's :meth:`~crane_env.tasks.base.Task.extra_outputs`.
    """
    x = np.asarray(x, dtype=np.float64)
    y, (d_g, d_p, Mc) = _observed_outputs(x, p, target_speed, task)
    inertia = np.diag(p.matrices()[0])
    v_cm = (x[..., dyn.QD] @ inertia) / inertia.sum()  # the centre-of-momentum rate (oscillation_coordinates)
    info = np.stack([(Mc - p.M0) / p.M_max, d_g, d_p, Mc, v_cm / target_speed - task.final_speed], axis=-1)
    return np.concatenate(
        [y, oscillation_coordinates(x, p), info, task.extra_outputs(x, p, target_speed)], axis=-1
    )


def observed_outputs(x: np.ndarray, p: CraneParams, target_speed: float, task: Task = START) -> np.ndarray:
    """Rows 0-10 of :func:`outputs` ``(..., 11)``, the observation's shared entries before clipping
    (without the oscillation coordinates: what a model of the readings needs, cheaply)."""
    return _observed_outputs(np.asarray(x, dtype=np.float64), p, target_speed, task)[0]


def _observed_outputs(x: np.ndarray, p: CraneParams, target_speed: float, task: Task):
    q, qd, M = x[..., dyn.Q], x[..., dyn.QD], x[..., dyn.I_M]
    nu1, nu = dyn.rope_deviations(q, p)  # eq. 5
    nu1_d, nu_d = dyn.rope_deviations(qd, p)  # eq. 5 differentiated (it is linear)
    d_g, d_p = dyn.offsets(q, p)  # spec §1
    Mc = dyn.elastic_torque(q, qd, p)  # spec §1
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
