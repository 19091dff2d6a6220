"""The core's interfaces (issue 21): the plant interface, one env class for every task, task
arguments through the env's constructor, the two evaluations of one definition."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crane_env  # noqa: F401  (registers the envs)
from crane_env import DEFAULT_PARAMS as P
from crane_env import dynamics as dyn
from crane_env.core.layout import outputs
from crane_env.core.maps import task_maps
from crane_env.core.observation import ObservationSpec, observe
from crane_env.core.ops import ROWS, SCALAR
from crane_env.core.plant import Plant
from crane_env.core.step import step_info, sway_exceeded
from crane_env.env import SlewCraneEnv
from crane_env.tasks import TASKS, make_task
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


@pytest.mark.parametrize("task", ["start", "move"])
def test_the_two_evaluations_of_each_definition_agree(task):
    t = make_task(task)
    spec = ObservationSpec.of(t)
    rng = np.random.default_rng(1)
    y = rng.normal(size=(500, 23 + t.n_extra)) * 3
    y[::3] *= 30  # past the bounds too
    rows = np.ascontiguousarray(y.T)
    one = np.stack([observe(list(r), spec, SCALAR) for r in y])  # (the rows' tanh in float32: to a rounding)
    np.testing.assert_allclose(observe(rows, spec, ROWS), one, rtol=0, atol=1.2e-7)
    np.testing.assert_array_equal(sway_exceeded(rows, ROWS), [sway_exceeded(list(r)) for r in y])
    info = step_info(rows, P.M_max, P.omega_star, t.final_speed, 0.5, False, False, ROWS)
    for i in (0, 7, 99):
        one = step_info(list(y[i]), P.M_max, P.omega_star, t.final_speed, 0.5, False, False)
        for key in ("d_g", "d_p", "M", "Mc", "crane_speed"):
            assert info[key][i] == pytest.approx(one[key], rel=1e-15)
