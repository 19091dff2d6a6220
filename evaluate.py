"""``python evaluate.py``: the same program as the installed ``slewcrane-evaluate``
(:mod:`agents.cli.evaluate`)."""

import sys

from agents.cli.evaluate import build_parser, main, parse_params  # noqa: F401  (tests and users call evaluate.main)

if __name__ == "__main__":
    sys.exit(main())
