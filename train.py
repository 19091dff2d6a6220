"""``python train.py``: the same program as the installed ``slewcrane-train`` (:mod:`agents.cli.train`)."""

import sys

from agents.cli.train import build_parser, main  # noqa: F401  (tests and users call train.main)

if __name__ == "__main__":
    sys.exit(main())
