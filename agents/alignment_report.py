"""The reports of the alignment check (spec §11, :mod:`agents.alignment`): the summary per case, the
printed and markdown tables, ``bench/results_alignment_<version>.json`` and the version's section
of ``docs/alignment.md``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .alignment import ADVERSARY_NAMES, LP, LP_MANUAL, TIE
from .reporting import json_row

#: The markers around a version's section of ``docs/alignment.md`` (``{v}``: the version).
BEGIN, END = "<!-- alignment {v}: begin -->", "<!-- alignment {v}: end -->"
#: The opening of a new ``docs/alignment.md``.
DOC_HEAD = """# Reward alignment (spec §11)

Does an env's reward rank controllers as the task's yardstick does? A reward is aligned when, on
every task and plant, the undiscounted episode returns of the controllers come out in the order of
their `time_to_usable` (spec §4, §8): every never-usable controller below every usable one, and the
LP plan (`optimal`, the physical limit) on top. `bench/bench_alignment.py` checks it
(`agents/alignment.py`, the adversaries `agents/adversaries.py`); one section per env version below,
each rewritten by its run.

**Method.** Cases: the start-up (`SlewCrane-vN`), the stop (`SlewCraneStop-vN`) and the move
(`SlewCraneMove-vN`, `target_angle` 15, 30, 60, 90, 135, 180 degrees). Plants: the nominal one and
random ones, those the task's random env (`...Random-v0`, spec §9's spread) draws at reset seeds
1000000, 1000001, ... (the same plants for every version), each passed to the version's nominal env as
its `params`. Controllers: every baseline of the task (`direct`, `ramp`, `zv`, `zvd`, `ei`, `lqr`,
`optimal`, `tracking`, `robust`, `adaptive` where the task has it) designed for the true plant, and
the adversaries: `direct` itself (the start-up's: the induction motor's drive torque, sampled every
50 ms and replayed through the torque drive), `full_torque` (`M_max` towards the goal held
throughout: `-M_max` for the stop), `pump` (`M_max sign(nu1')`, pumping the gripper's swing until
the sway limit ends the episode) and, on the move, `optimal_overspeed_10` (the LP plan to the same
target under the cap `beta' <= 1.1 omega*`, run open loop). One episode each over the task's
evaluation horizon (40 s; the move's: the direct arrival + 20 s, at least 40 s), every RK4 substep
recorded; the return is the sum of its rewards, `time_to_usable` is `info["yardsticks"]`'s at the
end, counted as never usable (inf) if the episode was terminated or, on the move, went faster than
`1.02 omega*` (spec §11). "Env episode" columns: the return over the registered episode's first
steps only (the start-up's and the stop's 20 s), the one a learner with the registered time limit
maximises, against the same `time_to_usable`.

**Figures per case** (over the plants; returns compared to 9 decimals, two equal to rounding a tie):
Kendall's tau-b between the returns and `-time_to_usable`
(never-usable ones tied at the bottom; tau-b counts a pair tied on one side only as neither agreeing
nor not, so the best possible, the yardstick's own order, is below 1 where some are never usable:
in brackets), how often the LP plan is on top
(no controller above it that is not as fast, within one control period), the plants where the bar
holds, and the violations summed over the plants: *pairs against* (a controller usable sooner, by
more than 50 ms, with the lower return), of which *never above usable* (the higher one never usable)
and *adversary above* (the higher one an adversary).
"""


def _median(values: Sequence[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def summarise(units: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per case (in the units' order): ``plants``, ``tau_median``, ``tau_min``, ``tau_env_median``,
    ``lp_on_top`` (plants), ``lp_rank_median``, ``lp_rank_worst``, ``aligned`` (plants), the
    violations summed over the plants (``against``, ``never_above_usable``, ``adversary_above``) and
    ``aligned_env`` (plants where the registered episode's returns meet the bar)."""
    out: dict[str, dict[str, Any]] = {}
    for case in dict.fromkeys(u["case"] for u in units):
        us = [u for u in units if u["case"] == case]
        s = [u["score"] for u in us]
        taus = [x["tau"] for x in s]
        ranks = [x["lp_rank"] for x in s if x["lp_rank"] is not None]
        out[case] = {
            "env_id": us[0]["env_id"],
            "plants": len(us),
            "tau_median": _median(taus),
            "tau_min": min((t for t in taus if t is not None), default=None),
            "tau_max_median": _median([x.get("tau_max") for x in s]),
            "tau_env_median": _median([u["score_env"]["tau"] for u in us]),
            "lp_on_top": sum(bool(x["lp_on_top"]) for x in s),
            "lp_rank_median": _median(ranks),
            "lp_rank_worst": max(ranks, default=None),
            "aligned": sum(bool(x["aligned"]) for x in s),
            "aligned_env": sum(bool(u["score_env"]["aligned"]) for u in us),
            "against": sum(x["n_against"] for x in s),
            "never_above_usable": sum(x["n_never_above_usable"] for x in s),
            "adversary_above": sum(x["n_adversary_above"] for x in s),
            "design_failures": sum(len(u["design_failures"]) for u in us),
        }
    return out


def _f(v: Any, fmt: str = ".3f") -> str:
    if v is None:
        return "—"
    if isinstance(v, float) and math.isinf(v):
        return "∞"
    return format(v, fmt)


def summary_table(summary: Mapping[str, Mapping[str, Any]]) -> str:
    """The markdown table of :func:`summarise`, one row per case."""
    lines = [
        "| case | env id | plants | tau median (best possible) | tau min | tau median (env episode) "
        "| LP on top | LP rank median / worst | aligned plants (env episode) | pairs against "
        "| never above usable | adversary above |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for case, r in summary.items():
        n = r["plants"]
        lines.append(
            f"| {case} | {r['env_id']} | {n} | {_f(r['tau_median'])} ({_f(r.get('tau_max_median'), '.2f')}) "
            f"| {_f(r['tau_min'])} "
            f"| {_f(r['tau_env_median'])} | {r['lp_on_top']}/{n} "
            f"| {_f(r['lp_rank_median'], 'g')} / {_f(r['lp_rank_worst'], 'g')} "
            f"| {r['aligned']}/{n} ({r['aligned_env']}/{n}) | {r['against']} "
            f"| {r['never_above_usable']} | {r['adversary_above']} |"
        )
    return "\n".join(lines)


def unit_table(unit: Mapping[str, Any]) -> str:
    """One (case, plant) unit's controllers by return, best first: return, the env episode's return,
    ``time_to_usable`` as scored and as the yardsticks say, ended early, peak speed; adversaries
    marked ``*``."""
    rows = sorted(unit["rows"].items(), key=lambda kv: -kv[1]["ret"])
    lines = [
        "| rank | controller | return | return (env episode) | time_to_usable [s] "
        "| yardsticks' time_to_usable [s] | terminated | peak speed [omega*] |",
        "|---:|---|---:|---:|---:|---:|---|---:|",
    ]
    for k, (name, r) in enumerate(rows, 1):
        label = f"**{name}**" if name == LP else f"{name}*" if name in ADVERSARY_NAMES else name
        lines.append(
            f"| {k} | {label} | {r['ret']:.2f} | {r['ret_env']:.2f} | {_f(r['time_to_usable'], '.2f')} "
            f"| {_f(r['time_to_usable_raw'], '.2f')} | {'yes' if r['terminated'] else ''} "
            f"| {r['peak_speed']:.3f} |"
        )
    s = unit["score"]
    against = ", ".join(_pair(p) for p in s["against"]) or "none"
    return (
        "\n".join(lines)
        + f"\n\ntau {_f(s['tau'])}, LP rank {s['lp_rank']}, pairs against (higher > lower): {against}."
    )


def _pair(pair: Sequence[str]) -> str:
    """``higher > lower`` (and the segment, for manual mode's)."""
    return f"{pair[0]} > {pair[1]}" + (f" ({pair[2]})" if len(pair) > 2 else "")


def segment_table(unit: Mapping[str, Any]) -> str:
    """A manual-mode unit's controllers by return, best first: the return, each segment's return and
    settle time (``never``: not settled); adversaries marked ``*``."""
    rows = sorted(unit["rows"].items(), key=lambda kv: -kv[1]["ret"])
    lines = [
        "| rank | controller | return | segments' returns | segments' settle times [s] |",
        "|---:|---|---:|---|---|",
    ]
    for k, (name, r) in enumerate(rows, 1):
        label = f"**{name}**" if name == LP_MANUAL else f"{name}*" if name in ADVERSARY_NAMES else name
        rets = ", ".join(f"{x:.2f}" for x in r["segment_returns"])
        settle = ", ".join(  # (never settled: inf, or a JSON file's null)
            "never" if x is None or x == float("inf") else f"{x:.2f}" for x in r["segment_settle"]
        )
        lines.append(f"| {k} | {label} | {r['ret']:.2f} | {rets} | {settle} |")
    s = unit["score"]
    against = ", ".join(_pair(p) for p in s["against"]) or "none"
    return (
        "\n".join(lines)
        + f"\n\ntau (median over the segments) {_f(s['tau'])}, LP rank (worst segment) {s['lp_rank']}, "
        f"pairs against (higher > lower): {against}."
    )


def _failures(units: Sequence[Mapping[str, Any]]) -> str:
    """One line: the controllers without a design on a plant (left out of its ranking)."""
    seen: dict[tuple[str, str], tuple[list[str], str]] = {}
    for u in units:
        for name, reason in u["design_failures"].items():
            seen.setdefault((name, u["plant"]), ([], reason))[0].append(u["case"])
    if not seen:
        return "Every controller had a design on every plant."
    parts = [f"{n} on {plant} ({', '.join(cases)}: {why})" for (n, plant), (cases, why) in seen.items()]
    return "No design, so left out of that plant's ranking: " + "; ".join(parts) + "."


def markdown(version: str, units: Sequence[Mapping[str, Any]], meta: Mapping[str, Any]) -> str:
    """The version's section of ``docs/alignment.md``: the run, the summary, every case's nominal table."""
    summary = summarise(units)
    ok = all(u["score"]["aligned"] for u in units)
    parts = [
        f"## {version}",
        f"Run: {meta.get('command', '')} — {meta.get('units', len(units))} (case, plant) units, "
        f"{meta.get('workers', '?')} workers, {meta.get('wall_s', 0.0):.0f} s wall time "
        f"(load average before / after: {meta.get('load_before', '?')} / {meta.get('load_after', '?')}). "
        f"Tie: {meta.get('tie', TIE):g} s. **{'Aligned' if ok else 'Not aligned'}** "
        f"({sum(bool(u['score']['aligned']) for u in units)}/{len(units)} units meet the bar).",
        summary_table(summary),
        _failures(units),
        "Each case on the nominal plant, controllers by return (adversaries \\*, the LP plan in bold):",
    ]
    for u in units:
        if u["seed"] is None and "segments" in u["score"]:  # (manual mode: each segment is ranked)
            parts.append(f"### {u['case']} (nominal, every segment ranked, horizon {u['horizon_s']:g} s)")
            parts.append(segment_table(u))
        elif u["seed"] is None:
            parts.append(
                f"### {u['case']} (nominal, LP limit {u['lp_limit_s']:.2f} s, horizon {u['horizon_s']:g} s)"
            )
            parts.append(unit_table(u))
    return "\n\n".join(parts) + "\n"


def write_doc(path: str | Path, version: str, section: str) -> Path:
    """Put ``section`` as ``version``'s part of the doc at ``path`` (replacing the old one; a new doc
    opens with :data:`DOC_HEAD`)."""
    path = Path(path)
    text = path.read_text() if path.exists() else DOC_HEAD
    begin, end = BEGIN.format(v=version), END.format(v=version)
    block = f"{begin}\n{section.rstrip()}\n{end}"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        text = head + block + rest.split(end, 1)[1]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.write_text(text)
    return path


def _restore(doc: Any) -> Any:
    """:func:`~agents.reporting.json_row`'s output with its ``inf`` back (its ``"infinite"`` keys)."""
    if isinstance(doc, dict):
        inf = set(doc.pop("infinite", []))
        return {k: math.inf if k in inf else _restore(v) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_restore(v) for v in doc]
    return doc


def read_json(path: str | Path) -> tuple[str, dict[str, Any], list[dict[str, Any]]]:
    """``(version, meta, units)`` of a :func:`write_json` file (``inf`` restored), e.g. to redo the
    reports without the run (``ValueError`` for a file that is not one)."""
    try:
        doc = _restore(json.loads(Path(path).read_text()))
        return doc["version"], doc["meta"], doc["units"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not an alignment results file ({type(exc).__name__}: {exc})") from None


def write_json(path: str | Path, version: str, units: Sequence[Mapping[str, Any]], meta: Mapping) -> Path:
    """``{"version", "meta", "summary", "units"}`` at ``path`` (``inf`` as ``null``, listed under the
    dicts' ``"infinite"`` keys)."""
    path = Path(path)
    doc = {"version": version, "meta": dict(meta), "summary": summarise(units), "units": list(units)}
    path.write_text(json.dumps(json_row(doc), indent=1) + "\n")
    return path


__all__ = [
    "DOC_HEAD",
    "markdown",
    "read_json",
    "summarise",
    "summary_table",
    "unit_table",
    "write_doc",
    "write_json",
]
