"""The ``wbc`` command: ``wbc walk``, ``wbc paper``, ``wbc replay``."""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from .exceptions import WbcError


def _paper(args: argparse.Namespace) -> int:
    from .paper import reproduce_paper

    reproduce_paper(args.out)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of the ``wbc`` command."""
    parser = argparse.ArgumentParser(
        prog="wbc",
        description="Whole-body walking controller: indirect ZMP control "
        "and a task-space inverse-dynamics QP, simulated in Pinocchio's "
        "frictional contact dynamics.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "paper", help="reproduce the paper's Figures 4, 5, 7 and 8",
        description="Write fig4.png, fig5.png, fig7.png, fig8.png and "
        "paper.npz (the paper's simplified model) to --out.")
    p.add_argument("--out", default="out/paper", help="output folder")
    p.set_defaults(func=_paper)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except WbcError as exc:
        print(f"wbc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
