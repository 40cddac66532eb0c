"""Find the TSID built by ``benchmarks/build_tsid.sh`` and import it.

TSID is an optional peer for the benchmarks, never a dependency of wbc.
``bash benchmarks/build_tsid.sh`` builds TSID 1.10.0 from its PyPI sdist
against the installed Pinocchio into a cache folder outside the repository,
``$WBC_TSID_PREFIX`` (default ``~/.cache/wbc/tsid``); this module puts that
build first on ``sys.path``. The PyPI wheel ``tsid==1.10.0`` aborts inside
``tsid.RobotWrapper`` with pin 4: it is refused if found instead.

    python benchmarks/tsid_env.py      # where TSID is, whether it works

The build sets an RPATH, so ``LD_LIBRARY_PATH`` is normally not needed; if a
shared library is still not found, :func:`import_tsid` tells how to set it
(or, with ``reexec=True``, re-executes the script with it set).
"""

from __future__ import annotations

import glob
import os
import sys
import warnings
from pathlib import Path
from types import ModuleType

from wbc.exceptions import WbcError

BUILD_HINT = ("build it with `bash benchmarks/build_tsid.sh` (about 10 min "
              "on 2 cores, into $WBC_TSID_PREFIX, default ~/.cache/wbc/tsid;"
              " never `pip install tsid`: its 1.10.0 wheel crashes with "
              "pin 4)")


class TsidUnavailable(WbcError, ImportError):
    """TSID is not built, or does not import."""


def tsid_prefix() -> Path:
    """Cache folder of the TSID build (``$WBC_TSID_PREFIX`` or default)."""
    env = os.environ.get("WBC_TSID_PREFIX")
    return Path(env) if env else Path.home() / ".cache" / "wbc" / "tsid"


def tsid_site_packages(prefix: Path | None = None) -> Path | None:
    """Folder holding the built ``tsid`` Python package, or None."""
    prefix = tsid_prefix() if prefix is None else Path(prefix)
    ver = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    hits = sorted(glob.glob(str(
        prefix / "install" / "lib*" / ver / "*-packages" / "tsid")))
    return Path(hits[0]).parent if hits else None


def library_path(prefix: Path | None = None) -> str:
    """``LD_LIBRARY_PATH`` value for the build (TSID, its deps, cmeel)."""
    import cmeel

    prefix = tsid_prefix() if prefix is None else Path(prefix)
    cmeel_prefix = Path(cmeel.__file__).parent.parent / "cmeel.prefix"
    return ":".join(str(p) for p in (
        prefix / "install" / "lib", prefix / "deps" / "cmeel.prefix" / "lib",
        cmeel_prefix / "lib"))


def built_with_proxqp(prefix: Path | None = None) -> bool:
    """Whether the build has ProxQP (``BUILD_WITH_PROXQP=ON``)."""
    prefix = tsid_prefix() if prefix is None else Path(prefix)
    marker = prefix / "proxqp"
    return marker.is_file() and marker.read_text().strip() == "ON"


def import_tsid(reexec: bool = False) -> ModuleType:
    """Import the TSID of the cache (Pinocchio imported first).

    Args:
        reexec: If a shared library is missing, re-execute the running
            script with ``LD_LIBRARY_PATH`` set (for ``__main__`` only).

    Returns:
        The ``tsid`` module.

    Raises:
        TsidUnavailable: Not built (the message says how to build it), does
            not import, or a ``tsid`` from elsewhere (the PyPI wheel) would
            be imported instead.
    """
    prefix = tsid_prefix()
    site = tsid_site_packages(prefix)
    if site is None:
        raise TsidUnavailable(f"TSID not found in {prefix}: {BUILD_HINT}")
    import pinocchio  # noqa: F401  (TSID's bindings need it loaded)

    if str(site) not in sys.path:
        sys.path.insert(0, str(site))
    try:
        with warnings.catch_warnings():
            # the bindings register a converter eigenpy already has
            warnings.filterwarnings("ignore", message="to-Python converter",
                                    category=RuntimeWarning)
            import tsid
    except ImportError as exc:
        ld = library_path(prefix)
        if reexec and os.environ.get("WBC_TSID_REEXEC") != "1":
            env = dict(os.environ, WBC_TSID_REEXEC="1", LD_LIBRARY_PATH=ld
                       + os.pathsep + os.environ.get("LD_LIBRARY_PATH", ""))
            os.execve(sys.executable, [sys.executable] + sys.argv, env)
        raise TsidUnavailable(
            f"TSID in {site} does not import ({exc}); try "
            f"`export LD_LIBRARY_PATH={ld}` or `source {prefix}/env.sh`, "
            f"else rebuild: {BUILD_HINT}") from exc
    where = Path(tsid.__file__).resolve()
    if site.resolve() not in where.parents:
        raise TsidUnavailable(
            f"`import tsid` found {where}, not the build in {site}: "
            f"uninstall it (`pip uninstall tsid`, the PyPI wheel crashes "
            f"with pin 4) and {BUILD_HINT}")
    return tsid


def main() -> None:
    """Print where TSID is and check it loads Talos."""
    try:
        tsid = import_tsid(reexec=True)
    except TsidUnavailable as exc:
        print(f"TSID unavailable: {exc}")
        sys.exit(1)
    import pinocchio as pin

    from wbc.model.robot import load_robot, package_share_dir

    robot = load_robot("talos_reduced")
    share = package_share_dir(robot.description)
    rw = tsid.RobotWrapper(str(share / robot.description.urdf),
                           [str(share)], pin.JointModelFreeFlyer(), False)
    print(f"tsid {tsid.__file__}\npinocchio {pin.__version__}\n"
          f"ProxQP: {hasattr(tsid, 'SolverProxQP')}\n"
          f"Talos in TSID: nq {rw.nq}, nv {rw.nv}, na {rw.na}\n"
          f"PYTHONPATH={tsid_site_packages()}\n"
          f"LD_LIBRARY_PATH={library_path()}  (only if the RPATH fails)")


if __name__ == "__main__":
    main()
