"""Campaigns: many independent walks on a Dask cluster.

A campaign file (:mod:`.spec`) expands into trial specifications; each
trial (:mod:`.trial`) is a pure function of its specification; the runner
(:mod:`.runner`) sends them to a ``dask.distributed`` cluster, in
dependent rounds for push bisections (:mod:`.bisection`), and keeps the
results in a Parquet table (:mod:`.store`); :mod:`.report` draws the
summary plots and writes ``docs/robustness.md``.
"""
