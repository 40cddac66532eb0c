"""Benchmarks of wbc: never a dependency of the package, never installed.

They run from the root of a source checkout, where ``python -m`` finds
this folder: ``python -m benchmarks --out DIR`` (or ``wbc bench --out
DIR``, which runs the same command from the current folder) runs
:func:`benchmarks.bench.run_bench`: the controller tick during a real walk
of Talos, broken down by stage and by support phase, the plant step, the
real-time factor, TSID side by side (when built by
``bash benchmarks/build_tsid.sh``), scaling and a QP solver comparison.
"""
