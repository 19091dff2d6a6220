"""Does an env version's reward rank controllers as the task's yardstick does? (spec §11; not a test)

Thin CLI over :mod:`agents.alignment` and :mod:`agents.alignment_report`: every baseline and
adversary of the start-up, the stop and the move (15-180 degrees), one episode each in the version's
env (``SlewCrane-vN``, ``SlewCraneStop-vN``, ``SlewCraneMove-vN``) on the nominal plant and
``--plants`` random ones; per case Kendall's tau between the returns and ``-time_to_usable``, the
LP plan's rank and the pairs ranked against the yardstick. Prints the summary, writes
``bench/results_alignment_<version>.json`` and the version's section of ``docs/alignment.md``.
Usage::

    python bench/bench_alignment.py --version v0                  # nominal + 10 plants, every case
    python bench/bench_alignment.py --version v1 --plants 20 --workers 2
    python bench/bench_alignment.py --fast                        # start-up and move 90, nominal + 2 plants
    python bench/bench_alignment.py --from-json bench/results_alignment_v0.json   # the reports again

``--version``: ``v1`` by default once ``SlewCrane-v1``, ``SlewCraneStop-v1`` and ``SlewCraneMove-v1``
are registered, else ``v0``. ``--fast`` writes no file unless ``--out`` / ``--doc`` are given.
Exit status: 0 whether aligned or not (``--check``: 1 if not); a bad argument: a one-line
message and 2. The full run (88 units) took 36 min on 2 workers with the machine's 2 cores shared
(load average 6-8): the move's 135 and 180 degree units dominate (their LP
plans, the overspeed plan's and ``robust``'s multi-model LP, seconds to tens of seconds each).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents import alignment as al  # noqa: E402  (the checkout first, as the other bench scripts)
from agents import alignment_report as rep  # noqa: E402
from agents.cli import integer, positive_int, run_main, seed  # noqa: E402


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--version", default=None, help="env version (v0, v1, ...; default v1 if registered, else v0)"
    )
    ap.add_argument(
        "--plants", type=integer, default=None, help="random plants besides the nominal (10; --fast 2)"
    )
    ap.add_argument("--seed", type=seed, default=al.DEFAULT_SEED, help="reset seed of the first random plant")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    ap.add_argument("--fast", action="store_true", help="the start-up and the move at 90 degrees only")
    ap.add_argument("--cases", default=None, help="comma-separated cases (start,stop,move_90,...) instead")
    ap.add_argument("--tie", type=float, default=al.TIE, help="time_to_usable within this [s] tie (0.05)")
    ap.add_argument(
        "--out", type=Path, default=None, help="JSON (default bench/results_alignment_<version>.json)"
    )
    ap.add_argument("--doc", type=Path, default=None, help="markdown doc (default docs/alignment.md)")
    ap.add_argument("--no-files", action="store_true", help="print only")
    ap.add_argument("--from-json", type=Path, default=None, help="no run: the reports of a results file")
    ap.add_argument("--check", action="store_true", help="exit 1 unless every unit is aligned")
    return ap


def select_cases(args: argparse.Namespace) -> list:
    """The cases of ``--cases`` / ``--fast`` (``ValueError`` naming unknown ones)."""
    version = args.version or al.default_version()
    if args.cases is None:
        return al.all_cases(args.fast, version)
    known = {c.name: c for c in al.all_cases(version=version)}
    names = [n.strip() for n in args.cases.split(",") if n.strip()]
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        bad = ", ".join(unknown) or "(none given)"
        raise ValueError(f"--cases: unknown {bad}; choose from {', '.join(known)}")
    return [known[n] for n in names]


def run(args: argparse.Namespace, argv: list[str] | None) -> tuple[str, dict, list]:
    """The run of ``args``: ``(version, meta, units)``."""
    version = al.check_version(args.version or al.default_version())
    plants = (2 if args.fast else 10) if args.plants is None else args.plants
    if plants < 0:
        raise ValueError(f"--plants must be >= 0, got {plants}")
    if not 0.0 <= args.tie < 10.0:
        raise ValueError(f"--tie must be in [0, 10) s, got {args.tie:g}")
    cases = select_cases(args)
    load_before, t0 = _load(), time.perf_counter()
    units = al.run_alignment(
        version, cases, plants, args.seed, workers=args.workers, tie=args.tie,
        progress=lambda m: print(m, file=sys.stderr, flush=True),
    )  # fmt: skip
    meta = {
        "command": "python bench/bench_alignment.py " + shlex.join(sys.argv[1:] if argv is None else argv),
        "plants": plants,
        "seed": args.seed,
        "tie": args.tie,
        "workers": args.workers,
        "units": len(units),
        "wall_s": round(time.perf_counter() - t0, 1),
        "load_before": load_before,
        "load_after": _load(),
    }
    return version, meta, units


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def body() -> int:
        if args.from_json is not None:  # the reports again, from a run's file
            version, meta, units = rep.read_json(args.from_json)
        else:
            version, meta, units = run(args, argv)
        print(rep.summary_table(rep.summarise(units)))
        for u in units:
            if u["seed"] is None:
                print(f"\n{u['case']} (nominal):\n{rep.unit_table(u)}")
        ok = al.aligned(units)
        verdict = "aligned" if ok else "NOT aligned"
        print(f"\n{version}: {verdict}; {meta['wall_s']:.0f} s, load average {meta['load_after']}")
        quiet = args.no_files or (args.fast and args.out is None and args.doc is None)
        if not quiet:
            out = args.out or ROOT / "bench" / f"results_alignment_{version}.json"
            doc = args.doc or ROOT / "docs" / "alignment.md"
            rep.write_json(out, version, units, meta)
            rep.write_doc(doc, version, rep.markdown(version, units, meta))
            print(f"wrote {out} and {doc}")
        return 1 if args.check and not ok else 0

    return run_main("bench_alignment.py", body)


if __name__ == "__main__":
    sys.exit(main())
