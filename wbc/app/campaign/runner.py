"""Running a campaign on a Dask cluster.

:func:`run_campaign` sends the trials of a campaign to a
``dask.distributed`` cluster: an embedded :class:`~distributed.LocalCluster`
by default (one single-threaded worker process per core, dashboard on
127.0.0.1), stopped at the end and on Ctrl-C, or an external scheduler
(``tcp://HOST:PORT``). Bisections run as dependent rounds: each result
decides the group's next impulse, and all the groups' trials of a round
run in parallel. Every result is written to the table at once
(:class:`~wbc.app.campaign.store.ResultStore`); trials already in it are
skipped. A worker that dies mid-trial loses nothing: the scheduler runs
its trials again elsewhere; a trial that kills workers repeatedly is
recorded as an ``error`` outcome.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import pandas as pd

from ...exceptions import InvalidConfig, WbcError
from ...simulation.run_file import json_text
from .bisection import Grid, max_trials, next_indices, scan_next
from .spec import Campaign, group_id, trial_id
from .store import RESULTS_FILE, ResultStore
from .trial import empty_outcome, run_trial


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did.

    Attributes:
        frame: The result table (all rows, earlier runs included).
        ran: Trials run now.
        skipped: Trials found done in the table.
        wall_time: Wall time of the run (cluster start excluded), in [s].
        n_workers: Workers of the cluster at the start.
        scheduler: Scheduler address.
    """

    frame: pd.DataFrame
    ran: int
    skipped: int
    wall_time: float
    n_workers: int
    scheduler: str

    @property
    def trials_per_minute(self) -> float:
        """Throughput of the trials run now."""
        return 60.0 * self.ran / self.wall_time if self.wall_time > 0 \
            else math.nan


def check_cluster(scheduler: str | None, n_workers: int | None) -> None:
    """Refuse workers for an external scheduler (before anything runs).

    Raises:
        InvalidConfig: Both given, or a negative number of workers.
    """
    if scheduler is not None and n_workers is not None:
        raise InvalidConfig("--workers: for the embedded cluster, not with "
                            "--scheduler")
    if n_workers is not None and n_workers < 0:
        raise InvalidConfig(f"--workers: expected an integer >= 0, got "
                            f"{n_workers}")


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, n_workers: int | None = None,
                log: Callable[[str], None] = print) -> Iterator[Any]:
    """A Dask client: on ``scheduler``, or on an embedded LocalCluster.

    The embedded cluster has ``n_workers`` (default: one per core)
    single-threaded worker processes, listens and serves its dashboard on
    127.0.0.1 only (a free port), and is closed when the block ends
    (normally, on an exception or on Ctrl-C); ``n_workers = 0``: one
    worker thread in this process, one trial at a time.

    Raises:
        InvalidConfig: ``n_workers`` given with ``scheduler``.
        WbcError: The scheduler cannot be reached.
    """
    from distributed import Client, LocalCluster

    check_cluster(scheduler, n_workers)
    if n_workers == 0:
        # inproc transport; the dashboard on a free port of 127.0.0.1
        # (the default 8787 may be taken: no warning about it)
        with LocalCluster(n_workers=1, threads_per_worker=1,
                          processes=False,
                          dashboard_address="127.0.0.1:0",
                          silence_logs=logging.ERROR) as local:
            with Client(local) as client:
                log("campaign: in this process, one trial at a time")
                yield client
        return
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise WbcError(f"cannot reach the Dask scheduler {scheduler}: "
                           f"{exc}") from None
        log(f"campaign: on the Dask scheduler {scheduler} "
            f"({len(client.scheduler_info()['workers'])} workers)")
        try:
            yield client
        finally:
            client.close()
        return
    n = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True,
        host="127.0.0.1", dashboard_address="127.0.0.1:0",
        silence_logs=logging.ERROR)
    try:
        client = Client(cluster)
        try:
            log(f"campaign: embedded Dask cluster of {n} workers at "
                f"{cluster.scheduler_address}; dashboard "
                f"{cluster.dashboard_link}")
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


class _Progress:
    """Trials done / total, failures and rate, at most every 2 s."""

    def __init__(self, log: Callable[[str], None], total: int,
                 skipped: int, estimated: bool):
        self.log, self.total, self.skipped = log, total, skipped
        self.estimated = estimated
        self.done = self.fell = self.errors = 0
        self.t0 = time.perf_counter()
        self.last = -math.inf

    def update(self, outcome: str, force: bool = False) -> None:
        self.done += 1
        self.fell += outcome == "fell"
        self.errors += outcome == "error"
        self.show(force or self.done == 1)

    def show(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self.last < 2.0:
            return
        self.last = now
        rate = 60.0 * self.done / max(now - self.t0, 1e-9)
        total = f"{'<= ' if self.estimated else ''}{self.total}"
        self.log(f"campaign: {self.done + self.skipped}/{total} trials "
                 f"({self.skipped} done before), {self.fell} fell, "
                 f"{self.errors} errors, {rate:.1f} trials/min")


def _row(campaign: Campaign, spec: dict[str, Any],
         outcome: dict[str, Any]) -> dict[str, Any]:
    row = {"trial_id": trial_id(spec), "group_id": group_id(spec),
           "campaign": campaign.name}
    row.update(spec)
    row.update(outcome)
    return row


def _lost(exc: BaseException) -> dict[str, Any]:
    """The outcome of a trial whose task failed outside the trial."""
    out = empty_outcome(f"{type(exc).__name__}: {exc}"[:500])
    out.update(wall_time=math.nan, worker="")
    return out


class _Plan:
    """Which trials to run next, from the results known so far.

    Bisections and increasing scans (a grid with ``scan_beyond`` >= 0)
    run in rounds: each result decides its group's next impulse.
    """

    def __init__(self, campaign: Campaign, store: ResultStore):
        self.campaign, self.store = campaign, store
        b = campaign.bisection
        self.grid = Grid(b.low, b.high, b.resolution) if b else None
        self.beyond = campaign.scan_beyond
        self.rounds = self.grid is not None or self.beyond >= 0
        self.groups = {group_id(g): g for g in campaign.groups}

    def _index(self, impulse: float) -> int | None:
        if self.grid is not None:
            return self.grid.index_of(impulse)
        for k, i in enumerate(self.campaign.impulses):
            if abs(i - impulse) < 1e-7:
                return k
        return None

    def _impulse(self, k: int) -> float:
        return self.grid.impulse(k) if self.grid is not None \
            else self.campaign.impulses[k]

    def outcomes(self, gid: str) -> dict[int, bool]:
        out = {}
        for row in self.store.rows.values():
            if row["group_id"] == gid:
                k = self._index(float(row["push_impulse"]))
                if k is not None:
                    out[k] = bool(row["survived"])
        return out

    def next_for(self, gid: str) -> list[dict[str, Any]]:
        """Next trials of one group that runs in rounds (none when done)."""
        g = self.groups[gid]
        known = self.outcomes(gid)
        todo = next_indices(self.grid, known) if self.grid is not None \
            else scan_next(len(self.campaign.impulses), known, self.beyond)
        return [dict(g, push_impulse=self._impulse(k)) for k in todo]

    def first(self) -> list[dict[str, Any]]:
        """Trials to run first (those not in the table)."""
        if not self.rounds:
            return [s for s in self.campaign.grid_trials()
                    if trial_id(s) not in self.store]
        return [s for gid in self.groups for s in self.next_for(gid)]

    def total(self) -> tuple[int, bool]:
        """Trials of the campaign (an upper bound for rounds)."""
        if self.grid is not None:
            return len(self.groups) * max_trials(self.grid), True
        return len(self.campaign.grid_trials()), self.rounds


def run_campaign(campaign: Campaign, out_dir: str | Path, *,
                 scheduler: str | None = None,
                 n_workers: int | None = None,
                 log: Callable[[str], None] | None = None,
                 on_result: Callable[[dict[str, Any]], None] | None = None,
                 client: Any = None) -> CampaignRun:
    """Run (or resume) a campaign; results in ``out_dir/results.parquet``.

    Args:
        campaign: The parsed campaign.
        out_dir: Output folder (created).
        scheduler: Address of an external Dask scheduler; default an
            embedded LocalCluster.
        n_workers: Workers of the embedded cluster; default one per core.
        log: Where progress lines go; default stdout.
        on_result: Called with each new row, after it is written.
        client: An existing Dask client to use instead (not closed).

    Returns:
        The run's table and figures.

    Raises:
        WbcError: Unreachable scheduler or unreadable result table.
        KeyboardInterrupt: Ctrl-C; the results so far are written and
            the embedded cluster is stopped.
    """
    say = log or _print
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out / RESULTS_FILE)
    plan = _Plan(campaign, store)
    skipped = len([r for r in store.rows.values()
                   if r.get("campaign") == campaign.name])
    if client is not None:
        ctx: Any = contextlib.nullcontext(client)
    else:
        ctx = dask_client(scheduler, n_workers, say)
    with ctx as cl:
        info = cl.scheduler_info()
        n = len(info["workers"])
        t0 = time.perf_counter()
        ran = _drive(cl, campaign, plan, store, say, on_result, skipped)
        wall = time.perf_counter() - t0
    run = CampaignRun(store.frame(), ran, skipped, wall, n,
                      str(info.get("address", scheduler or "")))
    _write_meta(out, campaign, run)
    return run


def _drive(client: Any, campaign: Campaign, plan: _Plan,
           store: ResultStore, say: Callable[[str], None],
           on_result: Callable[[dict[str, Any]], None] | None,
           skipped: int) -> int:
    """Submit, collect, write, submit the next rounds; trials run."""
    from distributed import as_completed

    total, estimated = plan.total()
    progress = _Progress(say, total, skipped, estimated)
    specs: dict[str, dict[str, Any]] = {}

    def submit(spec: dict[str, Any]) -> Any:
        tid = trial_id(spec)
        specs[tid] = spec
        return client.submit(run_trial, spec, key=f"wbc-trial-{tid}",
                             pure=False)

    futures = [submit(s) for s in plan.first()]
    pending = {f.key: f for f in futures}
    ran = 0
    progress.show(force=True)
    queue = as_completed(futures)
    try:
        for fut in queue:
            spec = specs[fut.key[len("wbc-trial-"):]]
            try:
                outcome = fut.result()
            except Exception as exc:  # e.g. KilledWorker
                outcome = _lost(exc)
            pending.pop(fut.key, None)
            fut.release()
            row = _row(campaign, spec, outcome)
            store.add(row)
            store.flush()
            ran += 1
            progress.update(row["outcome"])
            if on_result is not None:
                on_result(row)
            if plan.rounds:
                for nxt in plan.next_for(row["group_id"]):
                    key = f"wbc-trial-{trial_id(nxt)}"
                    if key not in pending:
                        pending[key] = submit(nxt)
                        queue.add(pending[key])
    finally:
        store.flush()
        if pending:
            client.cancel(list(pending.values()))
    progress.show(force=True)
    return ran


def _write_meta(out: Path, campaign: Campaign, run: CampaignRun) -> None:
    """``campaign.json``: plants, state sources, the last run's figures."""
    meta = {"campaign": campaign.name, "source": campaign.source,
            "plants": sorted({g["engine"] for g in campaign.groups}),
            "state_sources": sorted({g["state"] for g in campaign.groups}),
            "rows": len(run.frame), "ran": run.ran,
            "skipped": run.skipped, "wall_time": run.wall_time,
            "n_workers": run.n_workers,
            "trials_per_minute": run.trials_per_minute}
    tmp = out / ".campaign.json.tmp"
    tmp.write_text(json_text(meta, indent=2) + "\n")
    os.replace(tmp, out / "campaign.json")


def _print(text: str) -> None:
    print(text, file=sys.stdout, flush=True)
