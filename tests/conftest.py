"""Shared fixtures: one robot per test session."""

import os

# the closed-loop tests run single-threaded QPs, as the CLI does (set
# before pinocchio and proxsuite load their OpenMP runtime)
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402

from wbc.model.robot import load_robot  # noqa: E402


@pytest.fixture(autouse=True)
def _in_an_empty_folder(tmp_path_factory, monkeypatch):
    """Every test runs in a folder of its own: a command's default output
    (``out/walk`` of ``wbc walk``) never meets the user's, e.g. the one
    the README's main command leaves in the checkout."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))


@pytest.fixture(scope="session")
def talos():
    """talos_reduced, loaded once."""
    return load_robot("talos_reduced")


@pytest.fixture(scope="session")
def loaded():
    """``loaded(name)``: a robot loaded once per session, for tests that
    only read it (a URDF with meshes takes 1-4 s to load)."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = load_robot(name)
        return cache[name]

    return get


@pytest.fixture(scope="session")
def recorded_walk(tmp_path_factory):
    """A 2-step walk with 0.5 s of settling, recorded once with its plots.

    On the plant's true state (the certificate, the gait state replayed
    on its contact forces judge the controller apart from its
    estimator). The :class:`~wbc.app.walk.WalkResult`; its run folder
    (``run_dir``) holds ``run.npz``, ``run.json`` and the PNG plots (no
    replay).
    """
    from wbc.app.config import WalkConfig
    from wbc.app.walk import run_walk

    out = tmp_path_factory.mktemp("recorded_walk")
    return run_walk(WalkConfig(gait="straight", steps=2, settle_time=0.5,
                               state="true"),
                    out_dir=out, plots=True, replay=False)


@pytest.fixture(scope="session")
def fabricated_run_dir(talos, tmp_path_factory):
    """A fabricated 1 s run folder of talos (see ``browser_util``)."""
    from browser_util import fabricate_run

    return fabricate_run(tmp_path_factory.mktemp("fabricated_run"), talos,
                         duration=1.0)
