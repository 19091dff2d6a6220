"""Does an env's reward rank controllers as the task's yardstick does? The alignment check of spec §11.

A reward is *aligned* when, on every task and plant, the undiscounted episode returns of the
controllers come out in the order of their ``time_to_usable`` (spec §4, §8): every never-usable
controller below every usable one, and the LP plan (the physical limit) on top. Here:

* :class:`Case` -- a task of an env version: the start-up (``SlewCrane-vN``), the stop
  (``SlewCraneStop-vN``), the move (``SlewCraneMove-vN``, its ``target_angle`` an env argument) at
  :data:`MOVE_ANGLES`;
* :func:`case_plant` -- the nominal plant, or the plant the task's random env (``...Random-v0``,
  spec §9's spread; the same plants whatever the version checked) draws at a reset seed, with its
  horizon and LP limit (:func:`agents.per_plant.draw_plants`);
* :func:`case_controllers` -- every baseline of the task (:data:`~agents.baselines.PER_PLANT_BASELINES`)
  designed for the plant at hand (its true parameters, :func:`agents.per_plant.design_baseline`),
  and the adversaries (:mod:`agents.adversaries`; ``direct`` counts as one too);
* :func:`run_episode` -- one episode in ``gym.make(env id, params=plant, ...)`` over the task's
  evaluation horizon: the return (the sum of the rewards; also over the registered episode's
  first steps only, ``return_env``), ``time_to_usable`` from ``info["yardsticks"]`` at the end;
  scored as never usable (``inf``) if the episode ended early (terminated) or, on the move, if the
  crane went faster than ``1.02 omega*`` (spec §11);
* :func:`score` -- Kendall's tau between the returns and ``-time_to_usable`` (never-usable ones
  tied at the bottom), the LP plan's rank by return and the violations (:func:`score`'s docstring);
* :func:`evaluate_unit` / :func:`run_alignment` -- a (case, plant) unit and all of them in a
  process pool; the summary and the reports: :mod:`agents.alignment_report`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from crane_env import CONTROL_DT, DEFAULT_PARAMS, metrics
from crane_env.tasks import make_task

from .adversaries import ADVERSARIES, adversary_names, make_adversary, replayed
from .baselines import PER_PLANT_BASELINES, supports
from .per_plant import Plant, design_baseline, draw_plants, plant_limit

#: The move's target angles checked [degrees] (spec §8: 15-180).
MOVE_ANGLES = (15.0, 30.0, 60.0, 90.0, 135.0, 180.0)
#: The controllers counted as adversaries (spec §11): ``direct`` and :mod:`agents.adversaries`'.
ADVERSARY_NAMES = ("direct", "full_torque", "pump", "optimal_overspeed")
#: The LP plan's row (the physical limit, spec §4 / §8); manual mode's: each segment's LP replanned at
#: its change and tracked (:data:`LP_MANUAL`, spec §10's ``replan``).
LP = "optimal"
LP_MANUAL = "replan"
#: Speed above which a move is scored as never usable, in units of ``omega*`` (spec §11).
OVERSPEED_BAR = 1.0 + metrics.SPEED_TOL
#: Two ``time_to_usable`` closer than this [s] are a tie when violations are counted: one control
#: period, what a per-step reward can resolve.
TIE = CONTROL_DT
#: Returns are compared to this many decimals: two that differ by less are a tie (a return summed over
#: hundreds of steps carries rounding of about 1e-12; an aligned return's resolution is a step, 0.05).
RETURN_DIGITS = 9
#: The plants' first reset seed: the held-out plants' (bench/bench_robust.py; training never sees them).
DEFAULT_SEED = 1_000_000


# --------------------------------------------------------------------------- cases and versions
#: The tasks whose ids come in the two reward versions (``-v0``: the first reward, ``-v1``: the aligned one).
VERSIONED_TASKS = ("start", "stop", "move")


@dataclass(frozen=True)
class Case:
    """One task of the check: ``task`` (``"start"``, ``"stop"``, ``"move"``), the move's ``angle``
    [degrees] (``None`` for the others)."""

    task: str
    angle: float | None = None

    @property
    def name(self) -> str:
        """``start``, ``stop``, ``move_90``."""
        return self.task if self.angle is None else f"{self.task}_{self.angle:g}"

    @property
    def theta(self) -> float:
        """The target angle [rad] (0 without one)."""
        return 0.0 if self.angle is None else math.radians(self.angle)

    @property
    def env_kwargs(self) -> dict[str, float]:
        """The env's arguments of the case (the move's ``target_angle`` [degrees])."""
        return {} if self.angle is None else {"target_angle": float(self.angle)}

    def env_id(self, version: str) -> str:
        """The env id of the case in ``version`` (``SlewCraneMove-v1``)."""
        return env_id(self.task, version)


def env_id(task: str, version: str) -> str:
    """The nominal env id of ``task`` in ``version`` (``"v0"``, ``"v1"``, ...: the versions of
    :data:`VERSIONED_TASKS`); a task that came with the aligned reward (manual mode) has only
    ``v1``'s reward, in its own first id (``SlewCraneManual-v0``): ``ValueError`` for ``v0``."""
    t = make_task(task)
    if t.name in VERSIONED_TASKS:
        return t.in_version(t.env_id, version)
    if version != "v1":
        raise ValueError(f"the {t.name} task has the aligned reward only (version v1's): {t.env_id}")
    return t.env_id


def all_cases(fast: bool = False, version: str = "v1") -> list[Case]:
    """The start-up, the stop, the move at :data:`MOVE_ANGLES` and (``v1``) manual mode (``fast``: the
    start-up and the move at 90 degrees)."""
    angles = (90.0,) if fast else MOVE_ANGLES
    cases = ([Case("start")] if fast else [Case("start"), Case("stop")]) + [Case("move", a) for a in angles]
    return cases + ([Case("manual")] if version == "v1" and not fast else [])


def is_registered(version: str) -> bool:
    """Whether every task's nominal env of ``version`` is registered with Gymnasium."""
    import gymnasium as gym

    import crane_env  # noqa: F401  (registers the envs)

    return all(env_id(t, version) in gym.registry for t in VERSIONED_TASKS)


def default_version() -> str:
    """``v1`` once its ids are registered (the aligned reward), else ``v0``."""
    return "v1" if is_registered("v1") else "v0"


def check_version(version: str) -> str:
    """``version`` if its ids are registered, else ``ValueError`` naming the missing ids."""
    import gymnasium as gym

    if not isinstance(version, str) or not version.startswith("v") or not version[1:].isdigit():
        raise ValueError(f"version must be v0, v1, ..., got {version!r}")
    missing = [env_id(t, version) for t in VERSIONED_TASKS if env_id(t, version) not in gym.registry]
    if missing:
        raise ValueError(f"version {version}: not registered: {', '.join(missing)}")
    return version


# --------------------------------------------------------------------------- plants and controllers
def case_plant(case: Case, seed: int | None = None) -> Plant:
    """The nominal plant (``seed=None``; index -1) or the one the task's random env draws at the
    reset ``seed`` (spec §9), with the case's horizon and LP limit on it."""
    task = make_task(case.task)
    if seed is None:  # (manual mode: the profile the reset at seed 0 draws; its limits per segment)
        p = DEFAULT_PARAMS
        w = p.omega_star
        h = task.horizon(p, w, case.theta)
        return Plant(-1, 0, p, w, case.theta, None, h, plant_limit(p, w, task, case.theta))
    options = {"target_angle": case.angle} if case.angle is not None else None
    return draw_plants(task.random_env_id(), 1, int(seed), options=options)[0]


def controller_names(case: Case) -> list[str]:
    """The case's rows: the task's baselines (:data:`PER_PLANT_BASELINES`), then the adversaries."""
    return [n for n in PER_PLANT_BASELINES if supports(n, case.task)] + adversary_names(case.task)


def select_names(case: Case, names: Sequence[str] | None = None) -> list[str]:
    """The rows of ``names`` the case has (all of :func:`controller_names` for ``None``; a name that
    some other task has is skipped, so one list serves every case); ``ValueError`` for a name no
    task has."""
    known = controller_names(case)
    if names is None:
        return known
    unknown = [n for n in names if n not in PER_PLANT_BASELINES and n not in ADVERSARIES]
    if unknown:
        raise ValueError(
            f"unknown controller(s) {', '.join(unknown)}; choose from "
            f"{', '.join([*PER_PLANT_BASELINES, *ADVERSARIES])}"
        )
    return [n for n in names if n in known]


def case_controllers(case: Case, plant: Plant, names: Sequence[str] | None = None) -> dict[str, Any]:
    """``{name: controller}`` (:func:`select_names`) designed for ``plant``'s true parameters, ready
    for the env (:func:`~agents.adversaries.replayed`); a design that fails is its ``ValueError``."""
    task = make_task(case.task)
    names = select_names(case, names)
    out: dict[str, Any] = {}
    designs: dict = {}
    for name in names:
        if name in PER_PLANT_BASELINES:
            ctrl = design_baseline(name, plant, task, plant.params, designs)
        else:
            try:
                ctrl = make_adversary(name, plant.params, task, plant.target_angle, plant.target_speed)
            except ValueError as exc:
                ctrl = exc
        out[name] = ctrl if isinstance(ctrl, ValueError) else replayed(ctrl, plant.params, plant.horizon)
    return out


# --------------------------------------------------------------------------- episodes
@dataclass(frozen=True)
class Episode:
    """One controller's episode (:func:`run_episode`).

    Attributes:
        ret: the undiscounted return over the whole episode (the task's horizon).
        ret_env: the return over the registered episode's first ``max_episode_steps`` steps.
        time_to_usable: as scored [s] (``inf``: never usable, terminated, or a move over
            :data:`OVERSPEED_BAR`).
        time_to_usable_raw: as ``info["yardsticks"]`` says [s] (``inf``: never usable).
        terminated: whether the episode ended early.
        steps: the control steps run.
        peak_speed: the largest ``beta' / omega*``.
        segment_returns: manual mode: each segment's return (its steps' rewards, its settlement
            included; an episode cut short: the rest of the return, its charge, for the segment it
            ended in and every later one), else ``None``.
        segment_settle: manual mode: each segment's ``settle_time`` [s] (``inf``: never settled),
            else ``None``.
    """

    ret: float
    ret_env: float
    time_to_usable: float
    time_to_usable_raw: float
    terminated: bool
    steps: int
    peak_speed: float
    segment_returns: list[float] | None = None
    segment_settle: list[float] | None = None


def run_episode(controller: Any, env_id: str, plant: Plant, case: Case) -> Episode:
    """One episode of ``controller`` in ``env_id`` on ``plant`` (its params, its target speed, the
    case's target angle) over ``plant.horizon``, every RK4 substep recorded (the yardsticks as
    ``evaluate.py`` computes them)."""
    import gymnasium as gym

    from .evaluation import make_env

    env_steps = gym.spec(env_id).max_episode_steps
    env = make_env(plant.params, plant.horizon, env_id, target_speed=plant.target_speed, **case.env_kwargs)
    try:
        obs, _ = env.reset(seed=plant.seed)
        base = env.unwrapped
        if base.params != plant.params or abs(base.target_angle - plant.target_angle) > 1e-12:
            raise ValueError(f"{env_id}: the env does not run the plant asked for")  # (a guard)
        rewards, state, start = [], None, np.ones((1,), dtype=bool)
        peak, terminated, done = -math.inf, False, False
        while not done:
            action, state = controller.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, r, terminated, truncated, info = env.step(
                np.asarray(action, dtype=np.float32).reshape(env.action_space.shape)
            )
            rewards.append(float(r))
            peak = max(peak, float(info["crane_speed"]))
            start = np.zeros((1,), dtype=bool)
            done = terminated or truncated
    finally:
        env.close()
    segments = _segments(base, rewards) if base.task.segmented else (None, None)
    ys = info["yardsticks"]
    raw = float(ys["time_to_usable"])
    raw = math.inf if raw != raw else raw
    peak = float(ys.get("peak_speed", peak)) / plant.target_speed  # (the move's: every substep)
    over = make_task(case.task).speed_limit is not None and peak > OVERSPEED_BAR
    return Episode(
        ret=float(sum(rewards)),
        ret_env=float(sum(rewards[: env_steps or len(rewards)])),
        time_to_usable=math.inf if terminated or over else raw,
        time_to_usable_raw=raw,
        terminated=bool(terminated),
        steps=len(rewards),
        peak_speed=peak,
        segment_returns=segments[0],
        segment_settle=segments[1],
    )


def _segments(env: Any, rewards: Sequence[float]) -> tuple[list[float], list[float]]:
    """Each segment's return and settle time of a finished manual-mode episode of ``env`` (the
    unwrapped env; :class:`Episode`'s fields): segment ``i`` is settled at the step into its end's
    sample, so its steps are ``k = start_i + 1 .. end_i``; an episode cut short charges the rest of
    its horizon in its last step, which stands for the segment it ended in and every later one."""
    profile = env.course
    task = env.task.for_episode(profile)
    table = task.segments(env.rollout(), env.params, env.target_speed, env.target_angle)
    r = np.asarray(rewards, dtype=np.float64)
    last = profile.segment_of(len(r) - 1)  # (the segment of the last step's start: the one cut short)
    returns, settle = [], []
    for i, row in enumerate(table):
        a, b = profile.starts[i], profile.starts[i + 1]
        cut = len(r) < b  # (the episode ended inside this segment or before it)
        returns.append(float(r[profile.starts[last] :].sum() if cut else r[a:b].sum()))
        s = row["settle_time_s"]
        settle.append(math.inf if cut or s != s else float(s))
    return returns, settle


# --------------------------------------------------------------------------- the score
def kendall_tau(returns: Sequence[float], ttu: Sequence[float]) -> float | None:
    """Kendall's tau-b between ``returns`` and ``-ttu`` (never usable, ``inf``, tied at the bottom);
    ``None`` where it is undefined (fewer than two rows, or one side constant)."""
    from scipy.stats import kendalltau

    t = np.asarray(ttu, dtype=np.float64)
    if len(t) < 2:
        return None
    finite = t[np.isfinite(t)]
    bottom = (finite.max() if finite.size else 0.0) + 1.0
    res = kendalltau(np.asarray(returns, dtype=np.float64), -np.where(np.isfinite(t), t, bottom))
    tau = float(res.statistic)
    return None if tau != tau else tau


def best_tau(ttu: Sequence[float]) -> float | None:
    """The largest :func:`kendall_tau` any returns can reach against ``ttu``: that of returns in the
    yardstick's order with no ties of their own (below 1 when some ``ttu`` tie, as the never-usable
    ones do: tau-b counts a pair tied on one side only as neither agreeing nor not)."""
    t = np.asarray(ttu, dtype=np.float64)
    order = np.argsort(np.where(np.isfinite(t), t, np.inf), kind="stable")
    ideal = np.empty(len(t))
    ideal[order] = -np.arange(len(t), dtype=np.float64)  # the soonest usable the highest
    return kendall_tau(ideal, t)


def score(
    returns: Mapping[str, float],
    ttu: Mapping[str, float],
    adversaries: Iterable[str] = ADVERSARY_NAMES,
    lp: str = LP,
    tie: float = TIE,
) -> dict[str, Any]:
    """How ``returns`` rank the controllers against their ``ttu`` (``time_to_usable`` [s], ``inf``:
    never usable).

    A pair ``(a, b)`` is *against the yardstick* when ``a`` is usable sooner (``ttu_a < ttu_b - tie``;
    two never-usable ones are a tie) but ``b``'s return is higher (returns compared to
    :data:`RETURN_DIGITS` decimals: equal to rounding, a tie). Returns:

    * ``tau``: :func:`kendall_tau`; ``tau_max``: :func:`best_tau`, what an aligned reward scores;
    * ``lp_rank``: 1 + the rows whose return is above the LP plan's (``None`` without it);
      ``lp_on_top``: no row above it that is not as fast (``ttu <= ttu_lp + tie``);
    * ``against``: the pairs against the yardstick, as ``[higher, lower]`` by return;
      ``never_above_usable``: those whose higher one is never usable; ``adversary_above``:
      those whose higher one is an adversary (``adversaries``);
    * ``n_against``, ``n_never_above_usable``, ``n_adversary_above``: their counts; ``aligned``:
      none against and the LP on top (spec §11's bar).
    """
    names = [n for n in returns if n in ttu]
    returns = {n: round(float(returns[n]), RETURN_DIGITS) for n in names}  # (equal to rounding: a tie)
    adv = set(adversaries)
    against = []
    for a in names:
        for b in names:
            if ttu[a] < ttu[b] - tie and returns[b] > returns[a]:
                against.append([b, a])
    never = [p for p in against if math.isinf(ttu[p[0]])]
    above = [p for p in against if p[0] in adv]
    lp_rank = lp_top = None
    if lp in names:
        lp_rank = 1 + sum(returns[n] > returns[lp] for n in names)
        lp_top = all(returns[n] <= returns[lp] or ttu[n] <= ttu[lp] + tie for n in names)
    return {
        "tau": kendall_tau([returns[n] for n in names], [ttu[n] for n in names]),
        "tau_max": best_tau([ttu[n] for n in names]),
        "lp_rank": lp_rank,
        "lp_on_top": lp_top,
        "against": against,
        "never_above_usable": never,
        "adversary_above": above,
        "n_against": len(against),
        "n_never_above_usable": len(never),
        "n_adversary_above": len(above),
        "aligned": not against and lp_top is not False,
    }


# --------------------------------------------------------------------------- units and the run
def evaluate_unit(
    version: str,
    case: Case,
    seed: int | None = None,
    names: Sequence[str] | None = None,
    tie: float = TIE,
) -> dict[str, Any]:
    """Every controller of ``case`` on one plant (:func:`case_plant`: nominal for ``seed=None``) in
    ``version``'s env: ``{"case", "plant", "seed", "params", "lp_limit_s", "horizon_s", "rows":
    {name: Episode fields}, "design_failures": {name: reason}, "score": score(...), "score_env":
    score(...) of the registered episode's returns, "seconds"}``."""
    t0 = time.perf_counter()
    import crane_env  # noqa: F401  (registers the envs in a fresh worker)

    eid = case.env_id(version)
    plant = case_plant(case, seed)
    rows: dict[str, dict[str, Any]] = {}
    failures: dict[str, str] = {}
    for name in select_names(case, names):
        t1 = time.perf_counter()
        ctrl = case_controllers(case, plant, [name])[name]
        if isinstance(ctrl, ValueError):
            failures[name] = " ".join(str(ctrl).split())
            continue
        rows[name] = {**run_episode(ctrl, eid, plant, case).__dict__, "seconds": time.perf_counter() - t1}
    ttu = {n: r["time_to_usable"] for n, r in rows.items()}
    if make_task(case.task).segmented:  # manual mode: each segment is a ranking
        scores = score_segments(rows, tie)
    else:
        scores = {
            "score": score({n: r["ret"] for n, r in rows.items()}, ttu, tie=tie),
            "score_env": score({n: r["ret_env"] for n, r in rows.items()}, ttu, tie=tie),
        }
    return {**_unit_fields(case, eid, plant, seed, rows, failures, t0), **scores}


def _unit_fields(case, eid, plant, seed, rows, failures, t0) -> dict[str, Any]:
    """A unit's fields besides its scores (:func:`evaluate_unit`)."""
    return {
        "case": case.name,
        "env_id": eid,
        "plant": "nominal" if seed is None else f"seed {seed}",
        "seed": seed,
        "params": {k: getattr(plant.params, k) for k in ("m", "m1", "l", "l1", "rho", "c")},
        "lp_limit_s": plant.limit,
        "horizon_s": plant.horizon,
        "rows": rows,
        "design_failures": failures,
        "seconds": time.perf_counter() - t0,
    }


def score_segments(rows: Mapping[str, Mapping[str, Any]], tie: float = TIE) -> dict[str, Any]:
    """Manual mode's scores (spec §10-11: the per-segment settle time in place of ``time_to_usable``):
    :func:`score` of every segment's returns against its settle times, then the unit's: ``tau``,
    ``tau_max`` the median over the segments, ``lp_rank`` the worst, ``lp_on_top`` and ``aligned``
    all of them, the pairs against (each tagged with its segment) pooled; ``segments``: each
    segment's :func:`score`. ``score_env`` is the same (the registered episode is the profile's)."""
    n = min(len(r["segment_returns"]) for r in rows.values())
    per = [
        score(
            {k: r["segment_returns"][j] for k, r in rows.items()},
            {k: r["segment_settle"][j] for k, r in rows.items()},
            lp=LP_MANUAL,
            tie=tie,
        )
        for j in range(n)
    ]

    def median(key: str) -> float | None:
        vals = [p[key] for p in per if p[key] is not None]
        return float(np.median(vals)) if vals else None

    tagged = {k: [[*pair, f"segment {j}"] for j, p in enumerate(per) for pair in p[k]] for k in _PAIR_KEYS}
    ranks = [p["lp_rank"] for p in per if p["lp_rank"] is not None]
    top = [p["lp_on_top"] for p in per if p["lp_on_top"] is not None]
    out = {
        "tau": median("tau"),
        "tau_max": median("tau_max"),
        "lp_rank": max(ranks) if ranks else None,
        "lp_on_top": all(top) if top else None,
        **tagged,
        **{f"n_{k}": len(v) for k, v in tagged.items()},
        "aligned": all(p["aligned"] for p in per),
        "segments": per,
    }
    return {"score": out, "score_env": out}


_PAIR_KEYS = ("against", "never_above_usable", "adversary_above")


def _unit(args: tuple) -> dict[str, Any]:
    return evaluate_unit(*args)


def run_alignment(
    version: str,
    cases: Sequence[Case],
    plants: int = 10,
    seed: int = DEFAULT_SEED,
    *,
    workers: int = 2,
    names: Sequence[str] | None = None,
    tie: float = TIE,
    nominal: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """:func:`evaluate_unit` of every case on the nominal plant (``nominal``) and ``plants`` random
    ones (reset seeds ``seed .. seed+plants-1``), in a pool of ``workers`` processes (1: in this
    one); the units in the order of ``cases``, the nominal plant first.

    Raises:
        ValueError: for an unregistered version, no case or no plant, bad numbers.
    """
    check_version(version)
    if not cases:
        raise ValueError("cases: none")
    if isinstance(plants, bool) or not isinstance(plants, int) or plants < 0:
        raise ValueError(f"plants must be an integer >= 0, got {plants!r}")
    if not nominal and plants == 0:
        raise ValueError("no plant: plants 0 and nominal off")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    seeds: list[int | None] = ([None] if nominal else []) + [seed + i for i in range(plants)]
    jobs = [(version, c, s, None if names is None else tuple(names), tie) for c in cases for s in seeds]
    # the long units first (the move's far targets: their LPs take seconds), for a balanced pool
    order = sorted(range(len(jobs)), key=lambda i: -(jobs[i][1].angle or 0.0))
    out: list[dict[str, Any] | None] = [None] * len(jobs)
    if workers == 1:
        results = map(_unit, (jobs[i] for i in order))
    else:
        pool = ProcessPoolExecutor(max_workers=workers)
        results = pool.map(_unit, (jobs[i] for i in order))
    try:
        for done, (i, res) in enumerate(zip(order, results, strict=True), 1):
            out[i] = res
            if progress is not None:
                progress(f"{done}/{len(jobs)}: {res['case']} on {res['plant']} ({res['seconds']:.1f} s)")
    finally:
        if workers != 1:
            pool.shutdown()
    return [u for u in out if u is not None]


def aligned(units: Iterable[Mapping[str, Any]], key: str = "score") -> bool:
    """Spec §11's bar: every unit aligned (no pair against the yardstick, the LP plan on top)."""
    return all(u[key]["aligned"] for u in units)


__all__ = [
    "ADVERSARY_NAMES",
    "DEFAULT_SEED",
    "LP",
    "LP_MANUAL",
    "MOVE_ANGLES",
    "OVERSPEED_BAR",
    "TIE",
    "Case",
    "Episode",
    "aligned",
    "all_cases",
    "best_tau",
    "case_controllers",
    "case_plant",
    "check_version",
    "controller_names",
    "default_version",
    "env_id",
    "evaluate_unit",
    "is_registered",
    "kendall_tau",
    "run_alignment",
    "run_episode",
    "score",
    "score_segments",
    "select_names",
]
