"""The core's interfaces (issue 21): the plant interface, one env class for every task, task
arguments through the env's constructor, the two evaluations of one definition."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crane_env  # noqa: F401  (registers the envs)
from crane_env import DEFAULT_PARAMS as P
from crane_env import dynamics as dyn
from crane_env.core import kernels, program
from crane_env.core.config import EnvConfig
from crane_env.core.layout import N_OUT, O_SPEED, outputs
from crane_env.core.maps import task_maps
from crane_env.core.observation import ObservationSpec, observe
from crane_env.core.ops import ROWS
from crane_env.core.plant import Plant
from crane_env.core.reward import reward
from crane_env.core.step import step_info, sway_exceeded
from crane_env.env import SlewCraneEnv
from crane_env.tasks import TASKS, ObsEntry, make_task
from crane_env.tasks.start import StartTask
from crane_env.vector_env import SlewCraneVectorEnv


def test_task_maps_are_the_folded_affine_plant_and_agree_with_an_independent_integrator():
    maps = task_maps(P, P.omega_star, 0.05, 10)
    assert isinstance(maps, Plant)
    rng = np.random.default_rng(0)
    x = dyn.initial_state(P) + rng.normal(scale=[1e-3] * 8 + [1e3], size=(4, 9))
    u = rng.uniform(-P.M_max, P.M_max, 4)
    nxt = maps.step(x, u)
    for i in range(4):  # the held command over one period, integrated by scipy (eq. 16 and the drive)
        rhs = lambda t, s, ui=u[i]: dyn.torque_drive_rhs(s, ui, P)  # noqa: E731
        ref = solve_ivp(rhs, (0.0, 0.05), x[i], method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        np.testing.assert_allclose(
            nxt[i], ref, rtol=2e-4, atol=1e-8
        )  # (RK4 at h = 5 ms against tau_M = 20 ms)
    np.testing.assert_allclose(maps.outputs(nxt), outputs(nxt, P, P.omega_star), rtol=1e-12, atol=1e-9)


def test_every_id_is_one_env_class_with_its_task_and_task_arguments_go_through_the_constructor():
    for name, task in TASKS.items():
        for env_id in task.env_variants():
            spec = gym.spec(env_id)
            assert spec.entry_point == "crane_env.env:SlewCraneEnv" and spec.kwargs["task"] == name
    env = gym.make("SlewCraneMove-v0", target_angle=45).unwrapped
    assert type(env) is SlewCraneEnv and env.task == make_task("move", target_angle=45)
    vec = SlewCraneVectorEnv(2, task="move", target_angle=45)
    assert vec.task == env.task
    for make in (lambda: SlewCraneEnv(task="move", target_angel=45), lambda: SlewCraneVectorEnv(2, foo=1)):
        with pytest.raises(ValueError, match="unknown argument"):
            make()
    with pytest.raises(ValueError, match="'target_angle' for task 'start'; it takes none"):
        SlewCraneEnv(target_angle=45)


@pytest.mark.parametrize("kind", ["aligned", "v0"])
@pytest.mark.parametrize("task", ["start", "move", "manual"])
def test_the_evaluations_of_each_definition_agree(task, kind):
    """core.kernels: each definition compiled for one env, compiled env by env (few envs), compiled on
    rows (many envs) and in numpy on rows (the observation; the others' Python form) gives the same
    observation, reward, account and ends, to a rounding."""
    t = make_task(task)
    cfg = EnvConfig.of(task=task, reward=kind)
    spec = ObservationSpec.of(t)
    rng = np.random.default_rng(1)
    n_rows = N_OUT + t.n_extra + cfg.n_signal_rows
    y = rng.normal(size=(300, n_rows)) * 3
    y[::3] *= 30  # past the bounds too
    y[::4, :11] *= 0.1  # some inside the band
    if task == "manual":  # its signal rows: a segment ends at some steps, the horizon
        y[:, N_OUT + t.rows.segment_end] = rng.random(300) < 0.3
        y[:, N_OUT + t.rows.horizon] = 400.0
    rows = np.ascontiguousarray(y.T)
    m_prev, steps = rng.normal(size=300), rng.integers(1, 400, 300).astype(float)
    cut, end = rng.random(300) < 0.3, rng.random(300) < 0.5
    # one env at a time: the single env's compiled functions
    one = np.stack([observe(r, spec) for r in y])
    r_one = np.array([reward(r, m, cfg.reward_config, t) for r, m in zip(y, m_prev, strict=True)])
    acct = cfg.account()
    if acct is not None:
        t_r = acct.time_scale(P, P.omega_star)
        carries = [acct.begin(r, t_r) for r in y]
        begins = np.array(carries)  # (a copy: the steps update the carries in place)
        a_one = [acct.step(r, c, k)[0] for r, c, k in zip(y, carries, steps, strict=True)]
        s_one = [acct.settle(c, k, x, e) for c, k, x, e in zip(carries, steps, cut, end, strict=True)]
    p = program.fields(cfg.program())  # (the definitions' Python form, in numpy on rows)
    if p["legacy"]:
        np.testing.assert_allclose(kernels.legacy_reward(rows, m_prev, p), r_one, rtol=1e-12, atol=1e-12)
    for n in (300, program.Rows.LOOP_MAX):  # compiled on rows; compiled env by env
        ev = program.Rows(cfg.program(), n)
        assert ev.loop == (n <= program.Rows.LOOP_MAX)
        np.testing.assert_allclose(ev.observation(rows), one, rtol=0, atol=1.2e-7)  # (tanh in float32)
        np.testing.assert_allclose(ev.reward(rows, m_prev), r_one, rtol=1e-12, atol=1e-12)
        if acct is None:
            continue
        C, idx = np.zeros((kernels.CARRY, 300)), np.arange(300)
        ev.account_begin(rows, np.full(300, t_r), C, idx)
        np.testing.assert_allclose(C.T, begins, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(kernels.account_step(rows, p, C.copy(), steps), a_one, atol=1e-9)
        skip = np.zeros(300, bool)
        skip[::7] = True  # a blown-up state keeps its carry, reward 0
        before = C.copy()
        r = ev.account_step(rows, C, steps, skip)
        np.testing.assert_allclose(r, np.where(skip, 0.0, a_one), atol=1e-9)
        np.testing.assert_array_equal(C[:, skip], before[:, skip])
        np.testing.assert_allclose(C[:, ~skip].T, np.array(carries)[~skip], rtol=1e-12, atol=1e-9)
        settled = ev.account_settle(C, idx, steps, cut, end)
        np.testing.assert_allclose(settled[~skip], np.array(s_one)[~skip], atol=1e-9)
    np.testing.assert_array_equal(sway_exceeded(rows), [sway_exceeded(r) for r in y])
    info = step_info(rows, P.M_max, P.omega_star, t.final_speed, 0.5, False, False, ROWS)
    for i in (0, 7, 99):
        one = step_info(list(y[i]), P.M_max, P.omega_star, t.final_speed, 0.5, False, False)
        for key in ("d_g", "d_p", "M", "Mc", "crane_speed"):
            assert info[key][i] == pytest.approx(one[key], rel=1e-15)


def test_the_v0_log_terms_in_one_logarithm_equal_each_its_own():
    """core.reward.log_group: the L terms whose weights are 1-4 times the smallest share one logarithm
    (kernels.legacy_reward); the reward equals the one with every term's own log1p, to a rounding."""
    from crane_env.core.reward import log_group

    assert log_group((0.5, 0.0, 1.0, 0.0)) == (0.5, (1, 0, 2, 0))
    assert log_group((0.5, 0.0, 1.0, 0.3)) == (0.3, (0, 0, 0, 1))  # (5/3, 10/3: their own)
    assert log_group((0.0, 0.0, 0.0, 0.0)) == (0.0, (0, 0, 0, 0))
    rng = np.random.default_rng(2)
    for weights in ({}, {"w_offset": 1.5, "w_oscillation": 0.25}, {"w_offset": 0.7, "w_speed_log": 0.2}):
        cfg = EnvConfig.of(task="move", reward="v0", reward_config=weights)
        grouped = cfg.program()
        alone = grouped.copy()
        alone["w_log"] = alone["k_s"] = alone["k_g"] = alone["k_o"] = alone["k_j"] = 0
        n_rows = N_OUT + cfg.task.n_extra
        rows = np.ascontiguousarray((rng.normal(size=(n_rows, 200)) * 3) ** 3)
        m_prev = rng.normal(size=200)
        r = [program.Rows(p, 200).reward(rows, m_prev) for p in (grouped, alone)]
        np.testing.assert_allclose(r[0], r[1], rtol=1e-12, atol=1e-13)


def test_the_row_primitives_equal_their_compiled_one_env_forms_bit_for_bit():
    """kernels' primitives on rows (compiled loops along the rows) and compiled for one env give the
    same values, NaN and infinities included (and np.clip's, rounded to float32 after the clip)."""
    from numba import njit

    @njit
    def one_env(y, rows, bounds, out):
        kernels.put_clipped(out, 1, 4, y, 2, bounds)
        return kernels.largest_abs(y, rows, 3)

    rng = np.random.default_rng(3)
    y = rng.normal(size=(6, 500)) * 4
    y[1, ::11], y[2, 5::13], y[0, ::17], y[3, 3::7] = np.nan, np.inf, -np.inf, np.nan
    bounds, rows = np.array([0.5, 1.0, 2.0, 3.0, 4.0]), np.array([0, 2, 1])
    O = np.zeros((5, 500), np.float32)
    kernels.put_clipped(O, 1, 4, y, 2, bounds)
    level = kernels.largest_abs(y, rows, 3)
    out, levels = np.zeros(5, np.float32), np.zeros(500)
    for i in range(500):
        levels[i] = one_env(np.ascontiguousarray(y[:, i]), rows, bounds, out)
        np.testing.assert_array_equal(O[:, i], out)
    np.testing.assert_array_equal(levels, level)
    np.testing.assert_array_equal(
        O[1:4], np.clip(y[2:5], -bounds[1:4, None], bounds[1:4, None]).astype(np.float32)
    )
    np.testing.assert_array_equal(level, np.abs(y[rows]).max(axis=0))  # (NaN where a row is NaN)


def test_the_compiled_definitions_warm_up_and_mirror_the_layout():
    program.warm_up()  # (every compiled function, for the argument types the envs pass)
    from crane_env.core import layout

    assert all(a == b for a, b in kernels._MIRRORED)  # (the rows the compiled code embeds)
    assert kernels.O_OSC == layout.O_OSC and kernels.SWAY_BOUND == layout.SWAY_LIMIT / layout.NU_SCALE


@dataclass(frozen=True)
class _SetPointStart(StartTask):
    """A start-up with a signal per step: an operator's set-point, 1 (``omega*``) for the first
    ``switch`` steps, then a level drawn per episode; it observes the set-point and the speed error to it."""

    switch: int = 30
    signal_names: ClassVar[tuple[str, ...]] = ("set_point",)
    extra_obs: ClassVar[tuple[ObsEntry, ...]] = (
        ObsEntry("set_point", 2.0, row=0),
        ObsEntry("speed_error_to_set_point", 50.0, row=1),
    )

    def start_signals(self, options, rng, dt):
        return float(rng.uniform(0.4, 0.6))

    def signals(self, course, k):
        return (1.0 if k < self.switch else course,)

    def signal_rows(self, y, s, xp):
        return [s[0], y[O_SPEED] + 1.0 - s[0]]  # beta'/w - set-point (row 0 is beta'/w - 1)


def test_a_task_signal_per_step_reaches_the_observation_of_both_shells_alike():
    task = _SetPointStart()
    single = SlewCraneEnv(task=task, episode_seconds=2.5)  # 50 steps: the signal switches at 30
    vec = SlewCraneVectorEnv(3, task=task, episode_seconds=2.5)
    o_s, _ = single.reset(seed=3)
    o_v, _ = vec.reset(seed=3)
    level = single.unwrapped._ep.courses[0]
    assert 0.4 <= level <= 0.6 and vec._ep.courses[0] == level and len(set(vec._ep.courses)) == 3
    rng = np.random.default_rng(0)
    for k in range(1, 60):  # past the end: the vector env restarts (next-step autoreset), the single one too
        a = rng.uniform(-0.2, 0.6, (3, 1)).astype(np.float32)
        o_v, *_ = vec.step(a)
        o_s, _, term, trunc, _ = single.step(a[0])
        if k <= 50:
            np.testing.assert_allclose(o_v[0], o_s, rtol=1e-6, atol=1e-6)
            assert o_s[11] == pytest.approx(1.0 if k < 30 else level)
            assert o_s[12] == pytest.approx(o_s[0] + 1.0 - o_s[11], abs=1e-6)
        if term or trunc:
            o_s, _ = single.reset()
    assert o_v[0, 11] == 1.0  # restarted: the set-point's course from its start


def test_the_deprecated_task_module_keeps_its_batched_sway_check():
    from crane_env import task

    y = np.zeros((2, 3, 24))
    y[1, 2, 5] = 6.0  # payload rope at 0.6 rad: past the 0.5 rad limit
    np.testing.assert_array_equal(task.sway_exceeded(y), [[False] * 3, [False, False, True]])
