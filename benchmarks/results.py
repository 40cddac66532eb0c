"""The outputs of a benchmark that writes a result and its table.

``python -m benchmarks.compare``, ``benchmarks.campaign_rate`` and
``benchmarks.worst_tick`` each take ``--out`` (a folder of their own,
claimed by :func:`~wbc.app.outputs.claim_output` before anything runs:
never a folder holding files it did not write) and ``--force``, and write
``<kind>.json`` and ``<kind>.md`` there.
"""

from __future__ import annotations

import argparse
from typing import Any

from wbc.app.outputs import Output
from wbc.simulation.run_file import json_text


def add_output_options(p: argparse.ArgumentParser, kind: str) -> None:
    """``--out`` (default ``out/<kind>``) and ``--force``."""
    p.add_argument("--out", default=f"out/{kind}",
                   help=f"folder for {kind}.json and {kind}.md, new or "
                   "empty (default: %(default)s)")
    p.add_argument("--force", action="store_true",
                   help="replace an earlier output of this command in --out")


def write_results(claimed: Output, kind: str, result: Any, md: str) -> None:
    """Write ``<kind>.json`` and ``<kind>.md`` into the claimed folder and
    print the table."""
    with claimed.open() as out:
        (out / f"{kind}.json").write_text(json_text(result, indent=2))
        (out / f"{kind}.md").write_text(md)
    print(md)
