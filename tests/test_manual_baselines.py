"""Manual mode's baselines and evaluation (spec §10; ``agents/baselines/manual.py``,
``agents/manual_report.py``): the re-plan at the segments' limits, which baselines settle which segments
on the nominal plant, the ramped set-point's closed form, the batch, the CLI's report."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import evaluate
from agents.baselines import CONTROLLER_SPECS, make_baseline
from agents.baselines.manual import RampedSetPoint, Replan, SetPointLQR, SetPointSpeed
from agents.baselines.shapers import convolve, zvd_shaper
from agents.evaluation import make_env
from agents.manual_report import SEGMENT_COLUMNS, evaluate_manual, summarise
from crane_env import DEFAULT_PARAMS
from crane_env.limit import segment_limit
from crane_env.tasks.manual import profile_value

P = DEFAULT_PARAMS
#: test_manual.py's profile: every segment 8-12 s, steps up, down and to rest.
NOMINAL_PROFILE = [(10.0, 1.0), (9.0, 0.5), (12.0, 0.0), (8.0, 0.75), (11.0, 0.25)]
MANUAL = ("direct", "zv", "zvd", "lqr", "replan")
#: The segments of NOMINAL_PROFILE each baseline settles on the nominal plant (measured): ``direct``
#: none (no sway damping: 0.2-0.8 m left swinging), ``zv`` all but the 8 s one (its shaped ramp to 0.75
#: is still ringing at 5.5 cm), ``zvd`` the two down to 0 and 0.25 (its shaped reference, ~7.5 s of
#: shaper and ~2 s of ramp, outlasts most segments), ``lqr`` and ``replan`` every one.
SETTLED = {"direct": [], "zv": [0, 1, 2, 4], "zvd": [2, 4], "lqr": [0, 1, 2, 3, 4], "replan": [0, 1, 2, 3, 4]}


def profile():
    return profile_value(NOMINAL_PROFILE, 0.05)


@pytest.fixture(scope="module")
def runs():
    return {name: evaluate_manual(make_baseline(name, task="manual"), [profile()], 0) for name in MANUAL}


def test_replan_settles_every_segment_within_1_05_of_its_limit(runs):
    segments = runs["replan"].segments
    assert len(segments) == 5
    for s in segments:
        assert s["limit_s"] == segment_limit(P, s["level_from"], s["level_to"])
        assert math.isfinite(s["settle_time_s"]) and s["settle_time_s"] <= 1.05 * s["limit_s"], s
        assert s["residual_sway_m"] < 1e-4  # the plan ends with nothing swinging
    ratios = runs["replan"].ratios()
    assert 0.9 < ratios.min() and ratios.max() < 1.0  # (the LP plan is usable a little before its end)


@pytest.mark.parametrize("name", MANUAL)
def test_each_baseline_settles_the_segments_it_should_on_the_nominal_plant(runs, name):
    run = runs[name]
    settled = [s["segment"] for s in run.segments if math.isfinite(s["settle_time_s"])]
    assert settled == SETTLED[name]
    summary = summarise(run)
    assert summary["settled_fraction"] == len(SETTLED[name]) / 5
    assert summary["peak_drive_torque"] <= P.M_max * (1 + 1e-9)
    if name == "direct":
        assert summary["residual_sway"] > 0.2 and math.isinf(summary["settle_ratio_median"])
    if name in ("lqr", "replan"):
        assert summary["residual_sway"] < 0.005 and summary["settle_ratio_p90"] < 1.8


def test_the_table_builds_manual_modes_designs():
    classes = {"direct": SetPointSpeed, "zv": SetPointSpeed, "zvd": SetPointSpeed, "lqr": SetPointLQR}
    for name, cls in {**classes, "replan": Replan}.items():
        c = make_baseline(name, task="manual")
        assert type(c) is cls and c.name == name and "manual" in CONTROLLER_SPECS[name].tasks
    assert type(make_baseline("lqr")).__name__ == "LQRController"  # (the cycles' designs unchanged)
    for name in ("ramp", "ei", "optimal", "tracking"):
        with pytest.raises(ValueError, match="supports the tasks"):
            make_baseline(name, task="manual")
    with pytest.raises(ValueError, match="supports the tasks manual"):
        make_baseline("replan")
    lqr = make_baseline("lqr", task="manual", sensors="realistic")
    assert lqr.observer is not None and lqr.observer.obs_index.max() < 11  # (the set-point is no reading)


def test_the_ramped_set_point_is_the_shaped_rate_limiter():
    """The closed form against a fine-grid rate limiter convolved with the shaper, with a change while
    the ramp runs (restarted from where it is) and one back to the level it ramps from."""
    shaper = convolve(zvd_shaper(1.0, 0.05), zvd_shaper(3.7, 0.02))
    accel, dt = 0.05, 0.05
    ramp = RampedSetPoint(accel, shaper)
    changes = {0: 0.09, 20: 0.02, 100: 0.07, 200: 0.0, 260: 0.05}
    R, level, shaped, plain = np.zeros((1, ramp.n_memory)), 0.0, [], []
    for k in range(400):
        t, new = np.array([k * dt]), changes.get(k, level)
        R = ramp.update(t, np.array([new]), np.array([new != level]), R)
        level = new
        shaped.append(ramp.value(t, R)[0])
        plain.append(ramp.value(t, R, shaped=False)[0])
    h = 1e-3  # the rate limiter on a fine grid
    fine = np.arange(0.0, 20.0, h)
    r, cur, target = np.empty_like(fine), 0.0, 0.0
    for j, tt in enumerate(fine):
        target = changes.get(round(tt / dt), target) if abs(tt / dt - round(tt / dt)) < 1e-6 else target
        cur += np.clip(target - cur, -accel * h, accel * h)
        r[j] = cur
    A, ti = shaper
    ts = np.arange(400) * dt
    expect = sum(a * np.interp(ts - s, fine + h, r, left=0.0) for a, s in zip(A, ti, strict=True))
    np.testing.assert_allclose(plain, np.interp(ts, fine + h, r, left=0.0), atol=2 * accel * h)
    np.testing.assert_allclose(shaped, expect, atol=2 * accel * h)


@pytest.mark.parametrize("name", ["zv", "lqr", "replan"])
def test_a_batch_gives_each_env_its_own_commands(name):
    """Two episodes with different profiles driven in one batch equal each driven alone."""
    ctrl = make_baseline(name, task="manual")
    profiles = [[(6.0, 0.5), (6.0, 1.0)], [(6.0, 0.25), (6.0, 0.0)]]
    envs = [make_env(None, 12.0, "SlewCraneManual-v0") for _ in profiles]
    obs = np.stack([e.reset(seed=0, options={"profile": p})[0] for e, p in zip(envs, profiles, strict=True)])
    batch, alone = None, [None, None]
    for _ in range(240):
        a, batch = ctrl.predict(obs, batch)
        for i in range(2):
            ai, alone[i] = ctrl.predict(obs[i], alone[i])
            np.testing.assert_array_equal(ai, a[i])
        obs = np.stack([e.step(a[i])[0] for i, e in enumerate(envs)])


def test_cli_writes_segments_csv_for_every_controller(tmp_path, capsys):
    out = tmp_path / "manual"
    argv = ["--env", "SlewCraneManual-v0", "--episodes", "2", "--seed", "3", "--controllers", "direct,replan"]
    assert evaluate.main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "replan" in printed
    with (out / "segments.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == SEGMENT_COLUMNS
    # the shipped model (agents/models/ppo_SlewCraneManual-v0.zip) under `policy`
    assert [r["controller"] for r in rows] == ["direct"] * 10 + ["replan"] * 10 + ["policy"] * 10
    assert [(r["episode"], r["segment"]) for r in rows[:10]] == [
        (str(e), str(s)) for e in (0, 1) for s in range(5)
    ]
    assert all(r["settle_time_s"] == "" for r in rows[:10])  # the direct crane never settles
    for r in rows[10:20]:  # replan's
        assert float(r["settle_time_s"]) <= 1.05 * float(r["limit_s"])
        assert float(r["level_from"]) != float(r["level_to"]) and 2.9 <= float(r["limit_s"]) <= 4.0
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert (
        metrics["direct"]["settle_ratio_median"] is None
        and "settle_ratio_median" in metrics["direct"]["infinite"]
    )
    assert 0.9 < metrics["replan"]["settle_ratio_p90"] < 1.0 and metrics["replan"]["settled_fraction"] == 1.0
    assert "∞" in (out / "metrics.md").read_text()
    assert (out / "manual_direct.png").is_file() and (out / "manual_replan.png").is_file()


@pytest.mark.parametrize(
    "flags, says",
    [
        (["--sweep"], "--sweep not for manual mode"),
        (["--horizon", "20"], "--horizon not for manual mode"),
        (["--controllers", "ramp"], "no design for the manual task"),
    ],
)
def test_cli_refuses_flags_manual_mode_has_no_use_for(tmp_path, capsys, flags, says):
    assert evaluate.main(["--env", "SlewCraneManual-v0", *flags, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1
    assert evaluate.main(["--env", "SlewCraneManualRandom-v0", "--out", str(tmp_path)]) == 2
    assert "no per-plant report" in capsys.readouterr().err
