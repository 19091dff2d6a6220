"""The benchmark across algorithms (agents.benchmark, bench/bench_algorithms.py): the run list, the
from-scratch configuration, the IQM and its bootstrap intervals on known numbers, the results file,
and the script itself on a tiny budget through a local Ray cluster and through the local pool."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from agents import benchmark as bm
from agents import benchmark_report as br
from agents.reporting import bootstrap_ci, episode_ratio, iqm, stratified_bootstrap_ci

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "bench" / "bench_algorithms.py"
#: The tiny run: two algorithms, one seed, a few hundred env steps, one short evaluation each.
TINY = ["--seeds", "0", "--evals", "1", "--eval-horizon", "5", "--budget", "a2c=300", "--budget", "sac=300"]


# ----------------------------------------------------------------------------- statistics
def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([1, 2, 3, 100]) == pytest.approx(2.5)  # the outliers cut
    assert iqm([1.0, 2.0, 3.0, math.inf]) == pytest.approx(2.5)  # an infinite tail is cut too
    assert iqm([1.0, math.inf, math.inf, math.inf]) == math.inf
    assert iqm([2.0, 4.0, 9.0]) == pytest.approx(5.0)  # 3 runs: nothing cut (rliable's trim_mean)


def test_bootstrap_interval_on_known_numbers():
    same = bootstrap_ci([1.2, 1.2, 1.2])
    assert same == {"value": 1.2, "ci_low": 1.2, "ci_high": 1.2, "n": 3}
    ci = bootstrap_ci([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    assert ci["value"] == pytest.approx(4.5) and 1.0 <= ci["ci_low"] < 4.5 < ci["ci_high"] <= 8.0
    with_inf = bootstrap_ci([1.0, 1.1, math.inf])
    assert with_inf["value"] == math.inf and with_inf["ci_high"] == math.inf and with_inf["ci_low"] >= 1.0


def test_stratified_bootstrap_resamples_each_task_on_its_own():
    # each task's runs are equal: every resample pools [1, 1, 3, 3], so the interval is the point
    ci = stratified_bootstrap_ci([[1.0, 1.0], [3.0, 3.0]])
    assert ci == {"value": 2.0, "ci_low": 2.0, "ci_high": 2.0, "n": 4}
    one = stratified_bootstrap_ci([[1.0, 2.0, 3.0, 4.0]], n_resamples=2000)
    assert one["value"] == pytest.approx(2.5) and 1.0 <= one["ci_low"] < 2.5 < one["ci_high"] <= 4.0
    assert stratified_bootstrap_ci([[1.0, math.inf], [1.0, math.inf]])["ci_high"] == math.inf
    with pytest.raises(ValueError):
        stratified_bootstrap_ci([])


def test_episode_ratio_takes_the_envs_own_else_the_lp_limit():
    assert episode_ratio({"time_to_usable": 3.95}, 3.95) == pytest.approx(1.0)
    assert episode_ratio({"time_to_usable": None}, 3.95) == math.inf
    assert episode_ratio({"time_to_usable": 5.0, "ratio": 1.1}, 3.95) == 1.1  # a -v1 env's info
    # the env's own says never (manual mode: a segment never settled), whatever the whole episode's
    # time_to_usable and a limit the task has none of
    assert episode_ratio({"time_to_usable": 60.0, "ratio": None}, math.nan) == math.inf


# ----------------------------------------------------------------------------- the run list
def test_the_default_plan_and_its_budgets():
    from agents.rl.algos import TRAINABLE

    assert "recurrentppo" in TRAINABLE
    pairs = bm.default_pairs(TRAINABLE)
    assert {a for a, e in pairs if e == bm.START} == set(TRAINABLE)
    assert {a for a, e in pairs if e in (bm.STOP, bm.MOVE_90)} == {"ppo", bm.BEST_OFF_POLICY}
    assert [a for a, e in pairs if e == bm.BLIND] == ["recurrentppo"]
    runs = bm.plan(pairs, [0, 1, 2], {"sac": 1000})
    assert len(runs) == 3 * len(pairs) and len({r.key for r in runs}) == len(runs)
    assert {r.budget for r in runs if r.algo == "sac"} == {1000}
    assert {r.budget for r in runs if r.algo == "ppo"} == {bm.DEFAULT_BUDGETS["ppo"]}
    assert bm.parse_budget("ppo=1e6") == ("ppo", 1_000_000)
    for bad in ("ppo", "ppo=0", "ppo=1.5", "=10", "ppo=x"):
        with pytest.raises(ValueError, match="--budget"):
            bm.parse_budget(bad)
    with pytest.raises(ValueError, match="unknown algo"):
        bm.plan([("dqn", bm.START)], [0])
    with pytest.raises(ValueError, match="unknown algo"):
        bm.plan([("ppo", bm.START)], [0], {"dqn": 10})


def test_env_specs_take_task_and_sensing_arguments_but_never_the_reward():
    spec = bm.EnvSpec.parse("SlewCraneMove-v0:target_angle=90")
    assert spec.env_id == "SlewCraneMove-v0" and spec.kwargs == {"target_angle": 90}
    assert spec.label == "SlewCraneMove-v0:target_angle=90"
    assert bm.EnvSpec.parse("SlewCraneRandom-v0:sensors=realistic").kwargs == {"sensors": "realistic"}
    with pytest.raises(ValueError, match="reward_config is not allowed"):
        bm.EnvSpec.parse("SlewCrane-v0:reward_config={}")
    with pytest.raises(ValueError, match="unknown env id"):
        bm.EnvSpec.parse("NoSuchEnv-v0")
    with pytest.raises(ValueError, match="key=value"):
        bm.EnvSpec.parse("SlewCrane-v0:target_angle")


def test_runs_train_from_scratch(tmp_path):
    """PPO's start-up file has a training reward and demonstration starts, its stop a residual base:
    the benchmark's configuration has none of them, and refuses a configuration that has one."""
    from agents.rl.trainer import resolve

    for env in (bm.START, bm.STOP, bm.MOVE_90):
        cfg = bm.train_config(bm.RunSpec("ppo", bm.EnvSpec.parse(env).label, 0, 10_000), tmp_path, 4)
        hp = resolve(cfg)[0]
        assert not hp.get("demo_starts") and not hp.get("residual") and not hp.get("kickstart")
        assert hp["env_kwargs"]["reward_config"] is None
        assert cfg.n_timesteps == 4 * cfg.eval_freq and cfg.eval_freq % hp["n_envs"] == 0
        assert not cfg.final_evaluation and cfg.save_freq == 0
    assert resolve(cfg)[0]["env_kwargs"]["target_angle"] == 90
    for hp in ({"demo_starts": {"teacher": "optimal"}}, {"env_kwargs": {"reward_config": {"w": 1}}}):
        with pytest.raises(ValueError, match="not from scratch"):
            bm.check_from_scratch(hp)


# ----------------------------------------------------------------------------- report
def _row(algo, env, seed, ratio, first=None):
    curve = {"steps": [100.0, 200.0], "wall_s": [1.0, 2.0], "ratio": [math.inf, ratio]}
    return {
        "key": f"{algo}|{env}|{seed}|200",
        "algo": algo,
        "env": env,
        "seed": seed,
        "budget": 200,
        "ratio": ratio,
        "usable": math.isfinite(ratio),
        "best_ratio": ratio,
        "wall_time_s": 2.0,
        "steps_per_s": 100.0,
        "first_usable_steps": first,
        "first_usable_wall_s": None if first is None else 2.0,
        "curve": curve,
    }


def test_summary_table_results_file_and_figure(tmp_path):
    rows = [
        _row("ppo", "SlewCrane-v0", 0, 1.5, 200.0),
        _row("ppo", "SlewCrane-v0", 1, 2.5, 200.0),
        _row("ppo", "SlewCraneStop-v0", 0, math.inf),
        _row("sac", "SlewCrane-v0", 0, 3.0, 200.0),
    ]
    summary = br.summarise(rows)
    cells = {(s["algo"], s["env"]): s for s in summary}
    assert cells["ppo", "SlewCrane-v0"]["ratio"]["value"] == pytest.approx(2.0)
    assert cells["ppo", "SlewCrane-v0"]["usable_fraction"] == 1.0
    assert cells["ppo", "SlewCraneStop-v0"]["ratio"]["value"] == math.inf
    assert cells["ppo", "SlewCraneStop-v0"]["first_usable_steps"] is None
    assert cells["ppo", br.ALL_ENVS]["ratio"]["n"] == 3 and ("sac", br.ALL_ENVS) not in cells
    baseline = {"baseline": "adaptive", "env": "SlewCrane-v0", "ratio": 1.2, "usable_fraction": 1.0}
    baseline["n_cases"] = 1
    table = br.format_table(summary, [baseline])
    assert "| ppo | SlewCraneStop-v0 | 200 | 1 | inf [inf, inf] | 0/1 |" in table
    assert "| adaptive (classical) | SlewCrane-v0 |" in table
    path = tmp_path / "r.json"
    results = {"runs": {r["key"]: r for r in rows}, "baselines": {"adaptive|SlewCrane-v0": baseline}}
    bm.save_results(path, results)
    assert json.loads(path.read_text())["runs"]["ppo|SlewCraneStop-v0|0|200"]["ratio"] is None
    assert bm.load_results(path) == results  # inf read back
    br.write_report(results, tmp_path / "b.md", tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 0
    assert "![learning curves](b.png)" in (tmp_path / "b.md").read_text()


# ----------------------------------------------------------------------------- the script
def _script(args, out: Path, env=None) -> subprocess.CompletedProcess:
    files = ["--runs", str(out / "runs"), "--results", str(out / "results.json")]
    files += ["--report", str(out / "benchmark.md"), "--figure", str(out / "benchmark.png")]
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args, *files],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=ROOT,
        env=env,
    )


def _check_outputs(out: Path, keys: list[str]) -> dict:
    results = json.loads((out / "results.json").read_text())
    assert sorted(results["runs"]) == sorted(keys)
    for row in results["runs"].values():
        assert row["budget"] == 300 and row["timesteps"] >= 300 and row["wall_time_s"] > 0
        assert row["curve"]["steps"] and len(row["curve"]["ratio"]) == len(row["curve"]["wall_s"])
    table = (out / "benchmark.md").read_text()
    for key in keys:
        algo, env, _, budget = key.split("|")
        assert f"| {algo} | {env} | {budget} | 1 |" in table
    assert (out / "benchmark.png").stat().st_size > 0
    return results


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_cluster():
    """A local Ray cluster of 2 CPUs (``ray start --head --block``, stopped by its own process id)."""
    pytest.importorskip("ray")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # (Ray's socket paths must stay short)
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--block", f"--port={port}"),
            *("--num-cpus=2", f"--temp-dir={temp}", "--include-dashboard=false", "--disable-usage-stats"),
            "--object-store-memory=100000000",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while True:  # the GCS's port open: the cluster takes drivers
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert proc.poll() is None and time.monotonic() < deadline, "ray start failed"
            time.sleep(0.5)
        yield f"127.0.0.1:{port}", env
    finally:
        proc.send_signal(signal.SIGINT)  # (ray start --block stops the processes it started)
        try:
            proc.wait(timeout=30)
        finally:
            with contextlib.suppress(ProcessLookupError):  # what is left of its own process group
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        shutil.rmtree(temp, ignore_errors=True)


def test_the_script_on_a_ray_cluster(ray_cluster, tmp_path):
    address, env = ray_cluster
    res = _script(["--ray", address, "--algos", "a2c", "sac", "--envs", "SlewCrane-v1", *TINY], tmp_path, env)
    assert res.returncode == 0, res.stderr[-3000:]
    results = _check_outputs(tmp_path, ["a2c|SlewCrane-v1|0|300", "sac|SlewCrane-v1|0|300"])
    assert {Path(r["run_dir"]).parent for r in results["runs"].values()} == {tmp_path / "runs"}


def test_the_script_in_a_local_pool_resumes(tmp_path):
    res = _script(["--workers", "1", "--algos", "a2c", *TINY], tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    first = _check_outputs(tmp_path, ["a2c|SlewCrane-v1|0|300"])
    again = _script(["--resume", "--algos", "a2c", *TINY], tmp_path)
    assert again.returncode == 0 and "1 runs, 1 done before; training 0" in again.stdout
    assert json.loads((tmp_path / "results.json").read_text()) == first
    bad = _script(["--algos", "a2c", "--envs", "SlewCrane-v0:reward_config={}"], tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "reward_config" in bad.stderr


def test_infinite_ratios_in_the_curve_leave_gaps_in_the_figure(tmp_path):
    row = _row("a2c", "SlewCrane-v0", 0, math.inf)
    br.plot_curves([row], tmp_path / "f.png")
    assert np.isinf(row["curve"]["ratio"]).all() and (tmp_path / "f.png").is_file()
