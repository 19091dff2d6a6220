"""Physics of the slewing mechanism: invariants, equilibria, integrator order, cross-checks (spec §1-3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crane_env
from crane_env import CraneParams, rk4_integrate, simulate_commands, simulate_direct_start
from crane_env import dynamics as dyn
from crane_env.simulate import Rollout, torque_drive_plant

P = CraneParams()
#: spec §2: linear natural frequencies at the defaults, drive torque held constant [rad/s].
SPEC_FREQUENCIES = np.array([0.0, 1.080, 3.761, 4.976])
#: A direct start long enough to contain every peak of the paper's start (the last, motor speed, is at
#: ~7.6 s).
T_REF = 10.0
#: The torque-drive plant's default RK4 substep [s] (CONTROL_DT / N_SUBSTEPS).
H_SUB = 0.005


def _states(r: Rollout) -> np.ndarray:
    """The 9 shared states (q, q', M) of a rollout, time on axis 0."""
    names = ("alpha", "beta", "phi", "psi", "alpha_d", "beta_d", "phi_d", "psi_d", "M")
    return np.stack([getattr(r, n) for n in names], axis=-1)


def _assert_close(actual: np.ndarray, desired: np.ndarray, rel: float, axis=0) -> None:
    """``|actual - desired| <= rel * (peak of |desired| per channel)``, channels on the last axis."""
    tol = rel * np.abs(desired).max(axis=axis)
    err = np.abs(actual - desired)
    assert np.all(err <= tol), (
        f"max error {np.max(err / np.where(tol > 0, tol, 1.0)) * rel:.3g} (relative to peak) > {rel}"
    )


def _perturbed_state(rng: np.random.Generator, batch: tuple[int, ...] = ()) -> np.ndarray:
    """A torque-drive state away from rest: strained transmission, swinging ropes, moving crane."""
    x = np.zeros((*batch, dyn.N_TORQUE))
    x[..., :4] = rng.normal(0.0, 0.01, (*batch, 4))
    x[..., 4:8] = 0.09 + rng.normal(0.0, 0.02, (*batch, 4))
    x[..., 8] = rng.uniform(-P.M_max, P.M_max, batch)
    return x


@pytest.fixture(scope="module")
def dop853_direct_start():
    """Reference direct start over T_REF s: scipy's DOP853 at tight tolerances on the batched rhs."""
    x0 = dyn.initial_state(P, "direct")
    scale = np.array([1.0] * 4 + [0.1] * 4 + [1e5, 1e5])  # rad, rad/s, N m
    sol = solve_ivp(
        lambda t, y: dyn.direct_start_rhs(y, P),
        (0.0, T_REF),
        x0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-12 * scale,
        dense_output=True,
    )
    assert sol.success, sol.message
    return sol


# --------------------------------------------------------------------------- invariants
def test_energy_conserved_without_damping_and_drive():
    """M = M0 = 0, no damping: T + Pi stays constant to 1e-8 over 60 s at the plant's RK4 substep."""
    p = CraneParams(M0=0.0)  # b = b1 = b2 = 0 by default
    plant = torque_drive_plant(p)
    assert plant.affine.h == H_SUB
    x = np.zeros(dyn.N_TORQUE)  # drive torque M = 0, commanded 0: it stays 0
    x[:4] = [0.012, 0.010, 0.0, -0.004]  # strained transmission, both ropes deflected
    x[4:8] = [0.0, 0.01, -0.02, 0.03]
    e0 = dyn.energy(x[:4], x[4:8], p)
    energies, kinetic = [], []
    for _ in range(round(60.0 / plant.dt)):
        subs = plant.substeps(x, 0.0)
        energies.append(dyn.energy(subs[:, :4], subs[:, 4:8], p))
        kinetic.append(0.5 * np.sum(np.diag(p.matrices()[0]) * subs[:, 4:8] ** 2, axis=-1))
        x = subs[-1]
    energies, kinetic = np.concatenate(energies), np.concatenate(kinetic)
    assert np.all(x[8] == 0.0)
    assert np.max(np.abs(energies - e0)) / e0 <= 1e-8
    # not trivially constant: energy keeps moving between T and Pi
    assert np.ptp(kinetic) > 0.5 * e0


def test_work_energy_balance_with_damping_and_drive():
    """E(t) - E(0) = ∫ (M alpha' - M0 beta' - 2R) dt with damping and a varying torque command.

    The work integrals are integrated with the state by the same RK4; the residual of the
    balance is RK4's O(h^4) error: small at the plant's 5 ms substep and ~16x smaller at 2.5 ms.
    """
    p = CraneParams(b=4000.0, b1=3000.0, b2=2.0e5)
    rng = np.random.default_rng(0)
    commands = np.repeat(rng.uniform(-p.M_max, p.M_max, 20), 5)  # 100 control steps = 5 s

    def rhs(y, m_cmd):  # the 9-state plus the external work and the dissipated energy
        x = y[: dyn.N_TORQUE]
        qd, M = x[dyn.QD], x[dyn.I_M]
        work = [dyn.external_power(qd, M, p), dyn.dissipated_power(qd, p)]
        return np.concatenate([dyn.torque_drive_rhs(x, m_cmd, p), work])

    residuals = []
    for n_sub in (10, 20):
        chunks = [np.concatenate([dyn.initial_state(p, "torque"), [0.0, 0.0]])[None]]
        for u in commands:
            chunks.append(rk4_integrate(rhs, chunks[-1][-1], 0.05 / n_sub, n_sub, u)[1:])
        Y = np.concatenate(chunks)
        X, w_ext, w_diss = Y[:, : dyn.N_TORQUE], Y[:, -2], Y[:, -1]
        E = dyn.energy(X[:, dyn.Q], X[:, dyn.QD], p)
        scale = np.max(np.abs(w_ext))
        residuals.append(np.max(np.abs((E - E[0]) - (w_ext - w_diss))) / scale)
        assert w_diss[-1] > 0.3 * scale  # the damping term really is in the balance
        if n_sub == 10:  # the product's rollout is the same trajectory
            _assert_close(_states(simulate_commands(p, commands)), X, 1e-9)
    assert residuals[0] < 1e-5
    assert residuals[0] / residuals[1] > 12.0, residuals


# --------------------------------------------------------------------------- equilibria
@pytest.mark.parametrize(
    "changes", [{}, {"M0": 60000.0, "c": 3.0e6}, {"m": 500.0, "l": 12.0, "b": 100.0, "b1": 50.0, "b2": 1e4}]
)
def test_eq17_is_equilibrium_under_M0(changes):
    """Eq. 17 (alpha = M0/c, rest) with the drive holding M = M0 is at rest for good."""
    p = P.replace(**changes)
    x0 = dyn.initial_state(p, "torque")
    assert x0[0] == p.M0 / p.c and np.all(x0[1:8] == 0.0) and x0[8] == p.M0
    np.testing.assert_allclose(dyn.torque_drive_rhs(x0, p.M0, p), 0.0, atol=1e-15)
    np.testing.assert_allclose(dyn.elastic_torque(x0[dyn.Q], x0[dyn.QD], p), p.M0, rtol=1e-14)
    r = simulate_commands(p, np.full(400, p.M0))  # 20 s
    assert np.max(np.abs(_states(r)[:, 4:8])) < 1e-14
    np.testing.assert_allclose(_states(r), np.broadcast_to(x0, (len(r.t), dyn.N_TORQUE)), atol=1e-12)


@pytest.mark.parametrize("s", [1.0, 0.5, 0.29, 0.05, 0.0196, -0.03])
def test_kloss_is_the_motor_steady_state(s):
    """With the slip held, the two-state motor's fixed point is Kloss's torque (spec §3)."""
    M = dyn.kloss_torque(s, P)
    U = -s * M / P.sk  # from U' = 0
    dM, dU = dyn.induction_motor_rates(M, U, P.omega0 * (1.0 - s), P)
    assert abs(dM) <= 1e-9 * P.Omega * P.Mk and abs(dU) <= 1e-9 * P.Omega * P.Mk
    assert dyn.kloss_torque(P.sk, P) == pytest.approx(P.Mk)  # the breakdown torque at the critical slip


def test_target_speed_is_kloss_root():
    """omega* = omega0 (1 - s*) with Kloss(s*) = M0, the small root (spec §3)."""
    assert P.omega_star == pytest.approx(0.094693, abs=1e-6)
    assert dyn.kloss_torque(P.slip_star, P) == pytest.approx(P.M0, rel=1e-12)
    assert 0.0 < P.slip_star < P.sk


# --------------------------------------------------------------------------- integrator
def test_rk4_is_fourth_order(dop853_direct_start):
    """Halving RK4's step cuts the direct start's global error ~16x (h = 1, 0.5, 0.25 ms)."""
    t_end, t_eval = 2.0, np.linspace(0.0, 2.0, 201)
    ref = dop853_direct_start.sol(t_eval).T
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        r = simulate_direct_start(P, t_end, h)
        X = _states(r)[:: round(0.01 / h)]
        errors.append(np.max(np.abs(X - ref[:, :9]) / np.abs(ref[:, :9]).max(axis=0)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 14.0) & (ratios < 18.0)), ratios


def test_direct_start_matches_dop853(dop853_direct_start):
    """The paper's start at h = 1 ms agrees with scipy's DOP853 (rtol 1e-10) over its first 10 s."""
    r = simulate_direct_start(P, T_REF, 1e-3)
    ref = dop853_direct_start.sol(r.t).T
    err = np.abs(_states(r) - ref[:, :9]) / np.abs(ref[:, :9]).max(axis=0)  # relative to each channel's peak
    assert err[:, :8].max() < 2e-6  # positions and speeds
    assert err[:, 8].max() < 2e-4  # motor torque (the stiff ~50 Hz electromagnetic state)
    assert np.abs(r.M).max() == pytest.approx(np.abs(ref[:, 8]).max(), rel=1e-4)


def test_fast_direct_start_equals_batched_rhs():
    """simulate_direct_start's specialised loop gives the batched direct_start_rhs's RK4 numbers."""
    h, n = 1e-3, 2000
    x0 = dyn.initial_state(P, "direct")
    X = rk4_integrate(dyn.direct_start_rhs, x0, h, n, P)
    r = simulate_direct_start(P, n * h, h)
    _assert_close(_states(r), X[:, :9], 1e-12)
    np.testing.assert_allclose(r.t, np.arange(n + 1) * h)


# --------------------------------------------------------------------------- linear model
def test_eigenfrequencies_match_spec():
    """spec §2's frequencies from the generalised eigenproblem, the rhs's A matrix and the affine map."""
    np.testing.assert_allclose(P.natural_frequencies, SPEC_FREQUENCIES, atol=5e-4)
    A, _, _ = dyn.linear_torque_drive_system(P)
    w = np.sort(np.abs(np.linalg.eigvals(A[:8, :8]).imag))[::2]  # M held: the mechanical block
    np.testing.assert_allclose(w, P.natural_frequencies, atol=1e-6)
    plant = torque_drive_plant(P)
    lam = np.linalg.eigvals(plant.affine.Phi[:8, :8])
    w_rk4 = np.sort(np.abs(np.angle(lam)))[::2] / plant.dt
    np.testing.assert_allclose(w_rk4, P.natural_frequencies, rtol=1e-5, atol=1e-6)
    assert np.all(np.abs(lam) <= 1.0 + 1e-12)  # RK4 at 5 ms is stable (slightly dissipative) on every mode
    # the drive's current loop is the extra mode, -1/tau_M
    assert np.linalg.eigvals(A).real.min() == pytest.approx(-1.0 / P.tau_M)


# --------------------------------------------------------------------------- batching and the affine map
def test_batched_commands_equal_one_by_one():
    """A batch of command sequences gives the same rollouts as each sequence on its own."""
    rng = np.random.default_rng(1)
    p = P.replace(b=200.0, b2=1e4)
    commands = rng.uniform(-1.2 * p.M_max, 1.2 * p.M_max, (60, 2, 3))  # some beyond the limit
    x0 = _perturbed_state(rng, (2, 3))
    batched = simulate_commands(p, commands, x0=x0)
    for i in range(2):
        for j in range(3):
            single = simulate_commands(p, commands[:, i, j], x0=x0[i, j])
            for name, series in single.as_dict().items():
                if name == "t":
                    continue
                ref = getattr(batched, name)[:, i, j]
                np.testing.assert_allclose(
                    series, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max(), err_msg=name
                )


def test_batched_direct_start_equals_one_by_one():
    """The batched direct-start rhs under RK4 gives each member's own trajectory."""
    rng = np.random.default_rng(2)
    x0 = np.broadcast_to(dyn.initial_state(P, "direct"), (3, dyn.N_DIRECT)).copy()
    x0[:, 4:8] += rng.normal(0.0, 0.01, (3, 4))
    X = rk4_integrate(dyn.direct_start_rhs, x0, 1e-3, 500, P)
    for k in range(3):
        Xk = rk4_integrate(dyn.direct_start_rhs, x0[k], 1e-3, 500, P)
        np.testing.assert_allclose(X[:, k], Xk, rtol=1e-13, atol=1e-13 * np.abs(Xk).max())


@pytest.mark.parametrize("dt,n_sub", [(0.05, 10), (0.1, 4)])
def test_affine_map_equals_rk4_substeps(dt, n_sub):
    """The precomputed affine map gives plain RK4's substeps on torque_drive_rhs (clipped command)."""
    rng = np.random.default_rng(3)
    p = P.replace(b=300.0, b1=100.0, b2=5e4)
    plant = torque_drive_plant(p, dt, n_sub)
    x = _perturbed_state(rng, (4,))
    for _ in range(20):
        u = rng.uniform(-1.5 * p.M_max, 1.5 * p.M_max, 4)
        subs = plant.substeps(x, u)
        ref = rk4_integrate(dyn.torque_drive_rhs, x, dt / n_sub, n_sub, dyn.clip_command(u, p), p)[1:]
        _assert_close(subs, ref, 1e-12, axis=(0, 1))
        _assert_close(plant.step(x, u), subs[-1], 1e-14)
        x = subs[-1]
    # the command limit binds: the drive torque never leaves +-M_max
    assert np.all(np.abs(x[:, 8]) <= p.M_max * (1 + 1e-12))


def test_rollout_channels_follow_spec_definitions():
    """Derived channels: nu1, nu (eq. 5), offsets, Mc and P (spec §1) agree with their definitions."""
    p = P.replace(b2=1e4)
    r = simulate_commands(p, np.full(40, 0.8 * p.M_max), n_sub=50)  # 1 ms samples, no command steps
    np.testing.assert_allclose(r.nu1, (r.beta - r.phi) * p.rho / p.l1)
    np.testing.assert_allclose(r.nu, (r.phi - r.psi) * p.rho / p.l)
    np.testing.assert_allclose(r.d_g, p.l1 * r.nu1, atol=1e-12)
    np.testing.assert_allclose(r.d_p, p.l1 * r.nu1 + p.l * r.nu, atol=1e-12)
    np.testing.assert_allclose(r.Mc, p.c * (r.alpha - r.beta) + p.b2 * (r.alpha_d - r.beta_d))
    np.testing.assert_allclose(r.P, r.M * r.alpha_d)
    # accelerations are the time derivatives of the speeds (central differences)
    h = r.t[1] - r.t[0]
    for name in ("alpha", "beta", "phi", "psi"):
        v, a = getattr(r, name + "_d"), getattr(r, name + "_dd")
        np.testing.assert_allclose((v[2:] - v[:-2]) / (2 * h), a[1:-1], atol=2e-3 * np.abs(a).max())


def test_feedback_rollout_equals_the_same_commands_replayed():
    """simulate_feedback (closed loop) and simulate_commands (open loop) share the plant."""
    p = CraneParams()

    def controller(t, x):  # a state feedback: damp the payload's swing around a constant torque
        return 0.6 * p.M_max - 2e6 * (x[5] - x[7])

    roll, cmds = crane_env.simulate_feedback(p, controller, 5.0)
    ref = simulate_commands(p, cmds)
    assert cmds.shape == (100,) and np.all(np.abs(cmds) <= p.M_max)
    for name in ("beta_d", "d_p", "M", "Mc"):
        np.testing.assert_array_equal(getattr(roll, name), getattr(ref, name))
