"""The benchmark across algorithms (``bench/bench_algorithms.py``): per algorithm, env and seed one
training from scratch at a fixed budget of env steps, scored by its optimality gap.

Every episode has a known optimum, its LP limit (:func:`agents.baselines.lp_limit`; 3.95 s on the
nominal start-up), so a trained policy is scored by ``ratio = time_to_usable / limit`` (``inf`` when
never usable; an env that states its own ``ratio`` in its last ``info``, the ``-v1`` ids, is taken at
its word: :func:`agents.reporting.episode_ratio`). The pieces:

==================================  ==========================================================
:class:`EnvSpec`                    an env id with its task and sensing arguments (``ID:key=value,...``)
:class:`RunSpec`, :func:`plan`      the run list: (algorithm, env, seed, budget)
:func:`train_config`                a run as a :class:`~agents.rl.config.TrainConfig`, from scratch
:func:`run_one`                     one training through :func:`agents.rl.train`, its result row
:func:`execute`                     the runs as Ray tasks on a cluster, or in a local process pool
:func:`baseline_row`                a classical controller's ratio on an env's evaluation cases
:func:`load_results`, ...           ``bench/results_algorithms.json``, kept after every run
==================================  ==========================================================

From scratch (spec §11): only the algorithm and the env take part. :func:`train_config` turns off the
trainer's demonstration starts, kick-start and residual base (:data:`FROM_SCRATCH`) and leaves the
env's reward as the env defines it (no ``reward_config``); :func:`check_from_scratch` refuses a
resolved configuration that has any of them. Normalisation, frame stacking and the initial action
bias (``hold_load_init``) are the algorithm's own set-up and stay as its hyperparameter file has them.

The table and the figure are :mod:`agents.benchmark_report`'s.
"""

from __future__ import annotations

import csv
import json
import math
import re
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: Env steps per training when ``--budget`` does not say (on-policy: a few minutes at their 3-6 k
#: steps/s; off-policy: a gradient step per env step, about 300 steps/s, so about ten minutes).
DEFAULT_BUDGETS = {
    "ppo": 1_000_000,
    "a2c": 1_000_000,
    "trpo": 1_000_000,
    "recurrentppo": 1_000_000,
    "sac": 200_000,
    "td3": 200_000,
    "tqc": 200_000,
}
#: The off-policy algorithm of the default plan's stop and move (the best of SAC and TD3 on the
#: start-up: 2.29x against 5.95x the LP limit, bench/results_train_others.json).
BEST_OFF_POLICY = "sac"
#: The default plan's envs: the start-up, the stop, the 90-degree move, the blind start-up.
START, STOP, MOVE_90, BLIND = (
    "SlewCrane-v1",
    "SlewCraneStop-v1",
    "SlewCraneMove-v1:target_angle=90",
    "SlewCraneRandom-v1:sensors=realistic",
)
#: The classical baselines reported next to the default plan's envs.
DEFAULT_BASELINES = {BLIND: ("adaptive",)}
#: The trainer's options that bring a classical controller in (spec §11), all turned off.
FROM_SCRATCH = {"demo_starts": None, "kickstart": None, "residual": None}
#: Env arguments an env spec may not set: the reward and the demonstration starts' states.
REFUSED_ENV_ARGS = ("reward_config", "start_states", "start_fraction", "start_plants")
#: Periodic evaluations per training (the learning curve's points; the last one scores the run).
DEFAULT_EVALS = 10
#: The columns of a run's ``eval_yardsticks.csv`` that make its learning curve.
CURVE_COLUMNS = {"steps": "timesteps", "wall_s": "wall_time_s", "ratio": "ratio"}


@dataclass(frozen=True)
class EnvSpec:
    """An env of the benchmark: a registered SlewCrane id and its task and sensing arguments.

    Attributes:
        env_id: the Gymnasium id (``SlewCrane-v0``, a ``-v1`` id, ...).
        kwargs: env arguments (``target_angle``, ``sensors``, ...; never the reward's).
    """

    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str) -> EnvSpec:
        """``ID`` or ``ID:key=value,key=value`` (values as ``--hyperparams`` reads them).

        Raises:
            ValueError: for an unknown env id, a malformed argument, or a refused one
                (:data:`REFUSED_ENV_ARGS`).
        """
        from agents.evaluation import env_task
        from agents.rl.config import parse_value

        env_id, _, rest = text.partition(":")
        env_task(env_id)  # (a registered SlewCrane id)
        kwargs: dict[str, Any] = {}
        for item in filter(None, rest.split(",")):
            key, sep, value = item.partition("=")
            if not sep or not key.isidentifier():
                raise ValueError(f"env {text!r}: expected ID:key=value,..., got {item!r}")
            if key in REFUSED_ENV_ARGS:
                raise ValueError(f"env {text!r}: {key} is not allowed (from scratch, the env's own reward)")
            kwargs[key] = parse_value(value)
        return cls(env_id, kwargs)

    @property
    def label(self) -> str:
        """The spec as ``parse`` reads it (the tables' env column)."""
        args = ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.kwargs.items())
        return f"{self.env_id}:{args}" if args else self.env_id


@dataclass(frozen=True)
class RunSpec:
    """One training of the benchmark."""

    algo: str
    env: str  # an EnvSpec's label
    seed: int
    budget: int  # env steps

    @property
    def key(self) -> str:
        """The run's key in the results file."""
        return f"{self.algo}|{self.env}|{self.seed}|{self.budget}"

    @property
    def folder(self) -> str:
        """The run folder's name (under the benchmark's runs folder)."""
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{self.algo}_{self.env}_{self.seed}_{self.budget}")


def default_pairs(trainable: Sequence[str]) -> list[tuple[str, str]]:
    """The default plan's (algorithm, env) pairs: every trainable algorithm on the start-up; PPO and
    :data:`BEST_OFF_POLICY` on the stop and the 90-degree move; RecurrentPPO on the blind start-up."""
    pairs = [(a, START) for a in trainable]
    pairs += [(a, e) for e in (STOP, MOVE_90) for a in ("ppo", BEST_OFF_POLICY) if a in trainable]
    return pairs + ([("recurrentppo", BLIND)] if "recurrentppo" in trainable else [])


def plan(
    pairs: Iterable[tuple[str, str]], seeds: Sequence[int], budgets: Mapping[str, int] | None = None
) -> list[RunSpec]:
    """The run list: each (algorithm, env spec) pair at each seed, at the algorithm's budget
    (``budgets``, else :data:`DEFAULT_BUDGETS`).

    Raises:
        ValueError: for an algorithm that does not train, a bad env spec, or no budget.
    """
    from agents.rl.algos import TRAINABLE

    unknown = sorted(set(budgets or {}) - set(TRAINABLE))
    if unknown:
        raise ValueError(f"--budget for unknown algo {unknown[0]!r}; choose from {', '.join(TRAINABLE)}")
    budgets = {**DEFAULT_BUDGETS, **(budgets or {})}
    runs = []
    for algo, env in pairs:
        if algo not in TRAINABLE:
            raise ValueError(f"unknown algo {algo!r}; choose from {', '.join(TRAINABLE)}")
        if algo not in budgets:
            raise ValueError(f"no budget for {algo}: give --budget {algo}=STEPS")
        label = EnvSpec.parse(env).label
        runs += [RunSpec(algo, label, int(s), int(budgets[algo])) for s in seeds]
    return list(dict.fromkeys(runs))


def parse_budget(text: str) -> tuple[str, int]:
    """``ALGO=STEPS`` (``1e6`` too) as ``(algo, steps)``; ``ValueError`` unless steps >= 1."""
    algo, sep, steps = text.partition("=")
    try:
        value = float(steps)
    except ValueError:
        value = math.nan
    if not sep or not algo or not math.isfinite(value) or not value.is_integer() or value < 1:
        raise ValueError(f"--budget expects ALGO=STEPS with STEPS >= 1, got {text!r}")
    return algo.lower(), int(value)


# ----------------------------------------------------------------------------- one run
def check_from_scratch(hp: Mapping[str, Any]) -> None:
    """Refuse hyperparameters that bring a classical controller in or replace the env's reward.

    Raises:
        ValueError: naming the key.
    """
    for key in FROM_SCRATCH:
        if hp.get(key):
            raise ValueError(f"not from scratch: the configuration has {key} (spec §11)")
    env_kwargs = hp.get("env_kwargs") or {}
    for key in REFUSED_ENV_ARGS:
        if env_kwargs.get(key) is not None:
            raise ValueError(f"not from scratch: env_kwargs has {key} (the benchmark keeps the env's reward)")


def train_config(
    run: RunSpec, runs_dir: Path, n_evals: int = DEFAULT_EVALS, eval_horizon: float | None = None
):
    """The :class:`~agents.rl.config.TrainConfig` of ``run``: its hyperparameter file's configuration
    from scratch (:data:`FROM_SCRATCH`, the env's own reward, the spec's env arguments), evaluated
    ``n_evals`` times at equal steps, the last at the end of the budget (the budget is rounded to a
    multiple of ``n_evals`` times the number of envs; an on-policy run trains on to the end of its
    last rollout, where it may be evaluated again). ``eval_horizon`` [s]: the evaluation episodes'
    length (``None``: the task's horizon; shorter ones for a quick look). No checkpoints, no final
    evaluation against the baselines (the curve's last point scores the run).

    Raises:
        ValueError: if the resolved configuration is not from scratch (:func:`check_from_scratch`), or
            for what :func:`agents.rl.trainer.resolve` refuses.
    """
    from agents.rl.config import TrainConfig, load_hyperparams
    from agents.rl.trainer import resolve

    spec = EnvSpec.parse(run.env)
    n_envs = int(load_hyperparams(run.algo, spec.env_id).get("n_envs", 1))
    every = max(n_envs, run.budget // max(1, n_evals) // n_envs * n_envs)
    cfg = TrainConfig(
        algo=run.algo,
        env_id=spec.env_id,
        n_timesteps=every * max(1, n_evals),
        seed=run.seed,
        eval_freq=every,
        save_freq=0,
        out=Path(runs_dir) / run.folder,
        hyperparams={**FROM_SCRATCH, "env_kwargs": {"reward_config": None, **spec.kwargs}},
        eval_horizon=eval_horizon,
        final_evaluation=False,
        overwrite=True,
    )
    check_from_scratch(resolve(cfg)[0])
    return cfg


def read_curve(run_dir: Path) -> dict[str, list[float]]:
    """The learning curve of a run folder's ``eval_yardsticks.csv``: env ``steps``, ``wall_s`` since
    training started, ``ratio`` (``inf``: never usable) at each evaluation."""
    curve: dict[str, list[float]] = {k: [] for k in CURVE_COLUMNS}
    path = Path(run_dir) / "eval_yardsticks.csv"
    if path.is_file():
        with path.open(newline="") as fh:
            for row in csv.DictReader(fh):
                for k, col in CURVE_COLUMNS.items():
                    curve[k].append(float(row[col]))
    return curve


def first_usable(curve: Mapping[str, Sequence[float]]) -> tuple[float | None, float | None]:
    """The env steps and wall time [s] of the curve's first usable policy (finite ratio); ``None``s
    if none was."""
    for steps, wall, ratio in zip(curve["steps"], curve["wall_s"], curve["ratio"], strict=True):
        if math.isfinite(ratio):
            return steps, wall
    return None, None


def run_one(
    run: Mapping[str, Any], runs_dir: str, n_evals: int = DEFAULT_EVALS, eval_horizon: float | None = None
) -> dict[str, Any]:
    """Train ``run`` (a :class:`RunSpec` as a dict) through :func:`agents.rl.train`; its result row.

    The worker of :func:`execute` (a Ray task or a pool process): one CPU, one torch thread.

    Returns:
        the run's fields and ``key``, ``env_id``, ``env_kwargs``, ``timesteps``, ``n_envs``, ``ratio``
        (the last evaluation's), ``usable``, ``best_ratio``, ``wall_time_s``, ``steps_per_s``,
        ``first_usable_steps``, ``first_usable_wall_s``, ``curve`` (:func:`read_curve`), ``run_dir``.
    """
    import yaml

    from agents.rl.trainer import train

    spec = RunSpec(**run)
    cfg = train_config(spec, Path(runs_dir), n_evals, eval_horizon)
    summary = train(cfg)
    run_dir = Path(summary["run_dir"])
    curve = read_curve(run_dir)
    ratios = curve["ratio"]
    ratio = ratios[-1] if ratios else math.inf
    steps, wall = first_usable(curve)
    return {
        "key": spec.key,
        **asdict(spec),
        "env_id": cfg.env_id,
        "env_kwargs": EnvSpec.parse(spec.env).kwargs,
        "timesteps": summary["timesteps"],
        "n_envs": int(yaml.safe_load((run_dir / "config.yml").read_text())["n_envs"]),
        "ratio": ratio,
        "usable": math.isfinite(ratio),
        "best_ratio": min(ratios, default=math.inf),
        "wall_time_s": summary["wall_time_s"],
        "steps_per_s": summary["steps_per_s"],
        "first_usable_steps": steps,
        "first_usable_wall_s": wall,
        "curve": curve,
        "run_dir": summary["run_dir"],
    }


def baseline_row(name: str, env: str, eval_horizon: float | None = None) -> dict[str, Any]:
    """The classical controller ``name`` on the evaluation cases of ``env`` (the trainings' own:
    plants, target angles, sensors and noise seeds, over ``eval_horizon`` s or the task's horizon),
    designed for the nominal plant.

    Returns:
        ``baseline``, ``env``, ``ratio`` (IQM over the cases), ``usable_fraction``, ``n_cases``.
    """
    from agents.baselines import lp_limit, make_baseline
    from agents.evaluation import env_task, evaluate_controller
    from agents.reporting import episode_ratio, iqm
    from agents.rl.config import EVAL_NOISE_SEED, default_eval_episodes, eval_cases, sensing_kwargs
    from crane_env import CraneParams

    spec = EnvSpec.parse(env)
    task = env_task(spec.env_id)
    cases = eval_cases(spec.env_id, default_eval_episodes(spec.env_id), 0, spec.kwargs)
    sensing = sensing_kwargs(spec.env_id, spec.kwargs)
    horizon = eval_horizon or max(task.horizon(c.plant, c.plant.omega_star, c.theta) for c in cases)
    ratios = []
    for k, c in enumerate(cases):
        controller = make_baseline(
            name, CraneParams(), task=task, theta=c.theta, sensors=sensing.get("sensors")
        )
        _, m = evaluate_controller(
            controller,
            c.plant,
            horizon=horizon,
            env_id=task.env_id,
            options=c.options,
            seed=EVAL_NOISE_SEED + k,
            **sensing,
        )
        ratios.append(episode_ratio(m, lp_limit(c.plant, task=task, theta=c.theta)[0]))
    finite = [r for r in ratios if math.isfinite(r)]
    return {
        "baseline": name,
        "env": spec.label,
        "ratio": iqm(ratios),
        "usable_fraction": len(finite) / len(ratios),
        "n_cases": len(ratios),
    }


# ----------------------------------------------------------------------------- fan-out
def execute(
    runs: Sequence[RunSpec],
    runs_dir: Path,
    on_result: Callable[[dict[str, Any]], None],
    *,
    n_evals: int = DEFAULT_EVALS,
    eval_horizon: float | None = None,
    ray_address: str | None = None,
    workers: int = 1,
) -> list[str]:
    """Train ``runs``: each a Ray task (``num_cpus=1``) on the cluster at ``ray_address``
    (``ray.init(address=...)``), else in a local pool of ``workers`` processes (:func:`run_one` with
    ``n_evals`` and ``eval_horizon``). ``on_result`` gets
    each result row as its run ends (in the order they end).

    Returns:
        the keys of the runs that failed (each reported on stderr; the others go on).
    """
    args = [(asdict(r), str(Path(runs_dir).resolve()), n_evals, eval_horizon) for r in runs]
    failed: list[str] = []

    def fail(run: RunSpec, exc: BaseException) -> None:
        print(f"run {run.key} failed: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        failed.append(run.key)

    if not runs:
        return failed
    if ray_address:
        import ray

        root = str(Path(__file__).resolve().parents[1])  # (the workers import this checkout's agents)
        ray.init(address=ray_address, runtime_env={"env_vars": {"PYTHONPATH": root}}, log_to_driver=False)
        try:
            task = ray.remote(num_cpus=1)(run_one)
            pending = {task.remote(*a): r for a, r in zip(args, runs, strict=True)}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                run = pending.pop(done[0])
                try:
                    row = ray.get(done[0])
                except Exception as exc:  # noqa: BLE001 - a task's error is reported, the others go on
                    fail(run, exc)
                    continue
                on_result(row)
        finally:
            ray.shutdown()
        return failed
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(run_one, *a): r for a, r in zip(args, runs, strict=True)}
        for future in as_completed(futures):
            try:
                row = future.result()
            except Exception as exc:  # noqa: BLE001 - a run's error is reported, the others go on
                fail(futures[future], exc)
                continue
            on_result(row)
    return failed


# ----------------------------------------------------------------------------- the results file
#: The fields of a result row that may be infinite (``null`` in the JSON file).
INFINITE_FIELDS = ("ratio", "best_ratio")


def load_results(path: Path) -> dict[str, Any]:
    """The results file (``{"runs": {key: row}, "baselines": {key: row}}``; empty if missing), its
    ``null`` ratios read back as ``inf``."""
    path = Path(path)
    if not path.is_file():
        return {"runs": {}, "baselines": {}}
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a results file ({exc})") from None
    for row in [*data.get("runs", {}).values(), *data.get("baselines", {}).values()]:
        for k in INFINITE_FIELDS:
            if k in row and row[k] is None:
                row[k] = math.inf
        row.pop("infinite", None)
        if "curve" in row:
            row["curve"]["ratio"] = [math.inf if r is None else r for r in row["curve"]["ratio"]]
    return {"runs": data.get("runs", {}), "baselines": data.get("baselines", {})}


def save_results(path: Path, results: Mapping[str, Any]) -> None:
    """Write the results file (``inf`` as ``null``, listed under ``"infinite"``), atomically."""
    from agents.reporting import json_row

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(json_row(dict(results)), indent=1) + "\n")
    tmp.replace(path)
