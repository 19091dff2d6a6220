"""Property-based tests (Hypothesis) of the single and the vector env.

Random parameters inside and outside their valid ranges, actions of every dtype and shape,
reset options and seeds. Invariants: a valid input steps to a finite observation inside the
observation space and a reward within its bounds (``[0, 1]`` for ``-v0``'s); an invalid one raises
``ValueError`` naming what is wrong; the same seed gives the same trajectory; a copy or a pickle
continues exactly as the original. Examples are few and small so that the suite stays quick.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from crane_env import DEFAULT_PARAMS, CraneParams, SlewCraneEnv, SlewCraneVectorEnv
from crane_env.core.episode import DEFAULT_PARAM_RANGES

FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FIELDS = [f.name for f in dataclasses.fields(CraneParams)]
#: Fields a plant may vary over in the valid strategy (factors on the nominal values).
VARIED = ("m", "m1", "l", "l1", "rho", "c", "J", "J0", "b", "b1", "b2")
N_VEC = 3


def valid_params() -> st.SearchStrategy[CraneParams]:
    """Plants around the nominal one (the randomised env's spread and a little more)."""
    factors = st.fixed_dictionaries({k: st.floats(0.5, 1.6) for k in VARIED})
    m0 = st.floats(0.0, 0.9)  # M0 as a share of M_max

    def build(f, share):
        changes = {k: getattr(DEFAULT_PARAMS, k) * v for k, v in f.items() if getattr(DEFAULT_PARAMS, k) > 0}
        changes["b"], changes["b1"], changes["b2"] = (1e3 * f["b"], 1e3 * f["b1"], 1e4 * f["b2"])
        return DEFAULT_PARAMS.replace(**changes, M0=share * DEFAULT_PARAMS.M_max)

    return st.builds(build, factors, m0)


BAD_VALUES = st.sampled_from([-1.0, 0.0, math.nan, math.inf, -math.inf, "abc", None])


def _step_ok(env, obs_space, action, vector: bool):
    obs, r, term, trunc, _info = env.step(action)
    assert np.isfinite(obs).all() and obs_space.contains(obs)
    r = np.atleast_1d(r)
    cfg = env.unwrapped.config if hasattr(env, "unwrapped") else env.config
    low, high = reward_bounds(cfg)
    assert np.isfinite(r).all() and (r >= low).all() and (r <= high).all()
    return obs, r, term, trunc


def reward_bounds(cfg) -> tuple[float, float]:
    """The per-step reward's bounds: ``[0, 1]`` for the ``v0`` reward; for the aligned one (spec §11)
    a step's charge ``dt`` and the potential's change (at most its range, ``-lowest``), and an end's
    settlement (the rest of the horizon and the never-usable charge, ``2 T``, and the potential's drop)."""
    if cfg.reward == "v0":
        return 0.0, 1.0
    acct, p = cfg.account(), cfg.params
    w = p.omega_star if cfg.target_speed is None else cfg.target_speed
    span = -acct.lowest(acct.time_scale(p, w))
    c, T = cfg.reward_config.w_outside, cfg.episode_seconds
    return -(2.0 * T + cfg.dt) * c - 2.0 * span - 1e-9, span + 1e-9


#: Every task (crane_env.tasks): the properties hold for each.
TASK = st.sampled_from(["start", "stop", "move"])
#: Every sensing (crane_env.sensors): ideal or realistic sensors, blind or informed.
SENSING = st.fixed_dictionaries(
    {"sensors": st.sampled_from(["ideal", "realistic"]), "informed": st.booleans()}
)


# --------------------------------------------------------------------------- parameters
@FAST
@given(
    params=valid_params(),
    seed=st.integers(0, 2**32 - 1),
    task=TASK,
    sensing=SENSING,
    actions=st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=8),
)
def test_valid_plants_step_to_finite_observations_in_the_space(params, seed, task, sensing, actions):
    env = SlewCraneEnv(params=params, task=task, **sensing)
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    venv = SlewCraneVectorEnv(N_VEC, params=params, task=task, **sensing)
    venv.reset(seed=seed)
    for a in actions:
        _step_ok(env, env.observation_space, np.array([a]), False)
        _step_ok(venv, venv.observation_space, np.full((N_VEC, 1), a), True)


@FAST
@given(name=st.sampled_from(FIELDS), value=BAD_VALUES)
def test_invalid_plant_parameters_raise_a_value_error_naming_the_field(name, value):
    if value == 0.0 and name in ("b", "b1", "b2", "M0"):  # zero damping, zero load are valid
        return
    with pytest.raises(ValueError, match=rf"CraneParams\.{name}|CraneParams\.M0"):
        DEFAULT_PARAMS.replace(**{name: value})
    with pytest.raises(ValueError, match=rf"{name}|M0"):
        SlewCraneEnv().reset(options={name: value})


@FAST
@given(
    name=st.sampled_from(sorted(DEFAULT_PARAM_RANGES)), lo=st.floats(-10.0, 50.0), width=st.floats(0.0, 50.0)
)
def test_param_ranges_are_refused_up_front_or_every_draw_is_valid(name, lo, width):
    nominal = getattr(DEFAULT_PARAMS, name)
    ranges = {name: (lo * nominal / 10.0, (lo + width) * nominal / 10.0)}
    try:
        env = SlewCraneEnv(randomize=True, param_ranges=ranges)
    except ValueError as exc:
        assert "param_ranges" in str(exc) or "n_substeps" in str(exc) or "no finite model" in str(exc)
        # ("param_ranges" only for a non-positive low, or a corner whose model is not finite)
        assert ranges[name][0] <= 0 or "param_ranges" not in str(exc) or "no finite model" in str(exc)
        return
    assert ranges[name][0] > 0
    for seed in range(3):  # a draw never fails (constructor checked the ranges)
        try:
            env.reset(seed=seed)
        except (
            ValueError
        ) as exc:  # left to the draw: RK4 stability, a model that is not finite (extreme values)
            assert "n_substeps" in str(exc) or "no finite model" in str(exc)


# --------------------------------------------------------------------------- actions
ACTION_DTYPES = st.one_of(
    hnp.floating_dtypes(),
    hnp.integer_dtypes(),
    hnp.unsigned_integer_dtypes(),
    hnp.boolean_dtypes(),
    hnp.complex_number_dtypes(),
    st.just(np.dtype(object)),
    st.just(np.dtype("U4")),
    st.just(np.dtype("datetime64[s]")),
)


@st.composite
def any_action(draw, shape_ok):
    dtype = draw(ACTION_DTYPES)
    shape = draw(st.one_of(st.just(shape_ok), hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)))
    if dtype.kind == "O":
        return np.array(draw(st.lists(st.floats(-2, 2), min_size=1, max_size=2)), dtype=object)
    if dtype.kind == "U":
        return np.full(shape, "0.5", dtype=dtype)
    if dtype.kind == "M":
        return np.zeros(shape, dtype=dtype)
    return draw(hnp.arrays(dtype, shape))


def _valid_action(a: np.ndarray, shape) -> bool:
    return a.shape == shape and a.dtype.kind in "biuf" and bool(np.isfinite(a.astype(np.float64)).all())


@FAST
@given(action=any_action((1,)))
def test_single_env_actions_of_any_dtype_and_shape(action):
    env = SlewCraneEnv()
    env.reset(seed=0)
    if _valid_action(action, (1,)):
        _step_ok(env, env.observation_space, action, False)
    else:
        with pytest.raises(ValueError, match="action"):
            env.step(action)


@FAST
@given(action=any_action((N_VEC, 1)))
def test_vector_env_actions_of_any_dtype_and_shape(action):
    env = SlewCraneVectorEnv(N_VEC)
    env.reset(seed=0)
    if _valid_action(action, (N_VEC, 1)):
        _step_ok(env, env.observation_space, action, True)
    else:
        with pytest.raises(ValueError, match="actions"):
            env.step(action)


# --------------------------------------------------------------------------- reset options, seeds, copies
OPTION = st.one_of(
    st.tuples(st.sampled_from(["m", "l", "rho", "c"]), st.floats(0.7, 1.4)).map(
        lambda kv: (kv[0], getattr(DEFAULT_PARAMS, kv[0]) * kv[1])
    ),
    st.tuples(st.just("target_speed"), st.floats(0.05, 0.095)),
    st.tuples(st.sampled_from(["m", "target_speed"]), BAD_VALUES),
    st.tuples(st.sampled_from(["bogus", "seed"]), st.just(1.0)),
    st.tuples(st.just("target_angle"), st.one_of(st.floats(1.0, 359.0), BAD_VALUES)),  # (the move's only)
)


@FAST
@given(
    options=st.lists(OPTION, max_size=3).map(dict),
    seed=st.integers(0, 2**32 - 1),
    vector=st.booleans(),
    task=TASK,
)
def test_reset_options_either_apply_or_raise_a_value_error_naming_them(options, seed, vector, task):
    env = SlewCraneVectorEnv(N_VEC, task=task) if vector else SlewCraneEnv(task=task)
    try:
        obs, _ = env.reset(seed=seed, options=options)
    except ValueError as exc:
        assert any(k in str(exc) for k in options), (options, exc)
        return
    assert env.observation_space.contains(obs)
    a = np.full((N_VEC, 1), 0.3) if vector else np.array([0.3])
    _step_ok(env, env.observation_space, a, vector)


@FAST
@given(
    seed=st.integers(0, 2**32 - 1),
    vector=st.booleans(),
    task=TASK,
    sensing=SENSING,
    actions=st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=10),
    n_copy=st.integers(0, 5),
)
def test_same_seed_same_trajectory_and_copies_continue_exactly(seed, vector, task, sensing, actions, n_copy):
    def make():
        if vector:
            return SlewCraneVectorEnv(N_VEC, randomize=True, task=task, **sensing)
        return SlewCraneEnv(randomize=True, task=task, **sensing)

    def act(a):
        return np.full((N_VEC, 1), a) if vector else np.array([a])

    a_env, b_env = make(), make()
    oa, _ = a_env.reset(seed=seed)
    ob, _ = b_env.reset(seed=seed)
    np.testing.assert_array_equal(oa, ob)
    copies = []
    for k, a in enumerate(actions):
        if k == n_copy:
            copies = [copy.deepcopy(a_env), pickle.loads(pickle.dumps(a_env))]
        ra = a_env.step(act(a))
        for other in [b_env, *copies]:
            rb = other.step(act(a))
            for x, y in zip(ra[:4], rb[:4], strict=True):
                np.testing.assert_array_equal(x, y)
        if not vector and (ra[2] or ra[3]):
            break
