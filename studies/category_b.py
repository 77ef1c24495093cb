"""Category B of Section IV: optimal stiffnesses over periodic wingbeats, C_in = 17..27.

``python -m studies.category_b [--out DIR] [--c-in 17 19 ...] [--quick] [--method {collocation,ga-nm,both}]
[--min-lift V] [--other DIR] [--no-threshold]``; see :mod:`studies.category` for the outputs.
"""
from __future__ import annotations

import sys

from .category import main_for
from .cli import run_main

CATEGORY = "B"


def main(argv=None) -> int:
    return main_for(CATEGORY, argv)


if __name__ == "__main__":
    sys.exit(run_main(main))
