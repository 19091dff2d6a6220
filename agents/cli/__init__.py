"""The command-line programs: ``slewcrane-train`` (:mod:`agents.cli.train`, also ``python train.py``)
and ``slewcrane-evaluate`` (:mod:`agents.cli.evaluate`, also ``python evaluate.py``), and their shared
plumbing: argparse types that reject meaningless numbers (NaN, inf, overflow, out of range) at
parse time, the check that an output folder is writable before any long work starts, and the one
error path (a one-line message, exit 2, never a traceback).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

#: Seeds are what numpy, torch and Gymnasium all accept.
SEED_MAX = 2**32 - 1
#: The longest rollout a horizon may ask for, in control steps, and the control period [s]
#: (crane_env's default ``dt``): 10^5 steps of 50 ms, 5000 s (a rollout's records take ~0.7 kB a step).
MAX_HORIZON_STEPS = 10**5
CONTROL_PERIOD = 0.05
MAX_HORIZON = MAX_HORIZON_STEPS * CONTROL_PERIOD


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite float (``inf``, ``nan`` and overflowing literals like ``1e400`` are
    refused)."""
    return _number(text)


def positive_float(text: str) -> float:
    """argparse type: a finite float ``> 0``."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def horizon(text: str) -> float:
    """argparse type: a rollout length [s], a finite float in ``(0, MAX_HORIZON]`` (a longer one
    would not fit in memory)."""
    value = positive_float(text)
    if value > MAX_HORIZON:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_HORIZON:g} s ({MAX_HORIZON_STEPS} control steps of "
            f"{CONTROL_PERIOD * 1000:g} ms), got {text!r}"
        )
    return value


def integer(text: str) -> int:
    """argparse type: an integer; an integral float literal (``1e6``) is taken too."""
    try:
        return int(text)
    except ValueError:
        pass
    value = _number(text)
    if not value.is_integer():
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}")
    return int(value)


def positive_int(text: str) -> int:
    """argparse type: an integer ``>= 1``."""
    value = integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value


def seed(text: str) -> int:
    """argparse type: a seed in ``[0, 2**32 - 1]``."""
    value = integer(text)
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be in [0, {SEED_MAX}], got {text!r}")
    return value


def writable_dir(path: str | Path, flag: str) -> Path:
    """Create folder ``path`` (and its parents) and check that a file can be written there.

    Tried for real (``os.access`` says yes to root even on a read-only file system).

    Raises:
        ValueError: naming ``flag`` and the path, with the reason.
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{flag} {path}: not a writable folder ({exc.strerror or exc})") from None
    return path


def run_main(prog: str, body: Callable[[], int]) -> int:
    """Run a CLI's ``body``; a ``ValueError`` becomes ``prog: error: <message>`` on stderr and exit 2."""
    try:
        return body()
    except ValueError as exc:
        message = " ".join(str(exc).split())  # one line
        print(f"{prog}: error: {message}", file=sys.stderr)
        return 2
