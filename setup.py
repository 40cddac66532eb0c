"""Build of wbc's compiled modules.

``wbc.control._assembly``, the QP assembly, and ``wbc.simulation._readout``,
the plants' per-step readout (``src/plant_readout.cpp``: NumPy arrays only,
no header beyond pybind11's).

For the first, ``src/bindings.cpp`` (the Python bindings of the core's
headers, ``src/core/*.hpp``, the estimator's included), ``src/proxqp.cpp``
and ``src/daqp_solver.cpp`` are compiled against the headers of Pinocchio,
ProxQP, Eigen and Boost shipped by the cmeel wheels of the build
environment (see ``[build-system]`` in pyproject.toml). Pinocchio
and ProxQP are used header-only: the module links to none of their
libraries, so it does not depend on the binaries of the installed ``pin``
and ``proxsuite``. DAQP's C sources (``src/third_party/daqp``) are built by
the C compiler into a static library linked into the module. Everything
else is in pyproject.toml.
"""

from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension, build_ext
from setuptools import setup


def _prefix_include(dist: str) -> str:
    """``cmeel.prefix/include`` of an installed cmeel wheel."""
    try:
        return str(distribution(dist).locate_file("cmeel.prefix/include"))
    except PackageNotFoundError:
        raise SystemExit(
            f"building wbc needs the {dist} wheel (a build requirement "
            f"in pyproject.toml)") from None


include = sorted({_prefix_include("libpinocchio"),
                  _prefix_include("cmeel-boost"),
                  _prefix_include("proxsuite")})
include.append(_prefix_include("cmeel-eigen") + "/eigen3")

DAQP = "src/third_party/daqp"
# DAQP 0.11.0 (src/third_party/daqp/README.md) as a static library, in C:
# -O2 without -ffast-math or -fassociative-math (which DAQP's own Python
# build uses), so that its sums are taken in the order of the source and
# a solve does not depend on the addresses of its buffers
daqp = ("daqp", {
    "sources": sorted(str(p) for p in Path(DAQP, "src").glob("*.c")),
    "include_dirs": [f"{DAQP}/include"],
    "cflags": ["-O2", "-g0", "-std=c99"],
})

assembly = Pybind11Extension(
    "wbc.control._assembly",
    ["src/bindings.cpp", "src/proxqp.cpp", "src/daqp_solver.cpp"],
    # a change of a header rebuilds the module
    depends=sorted(str(p) for p in Path("src/core").glob("*.hpp"))
    + ["src/qp_check.hpp"],
    include_dirs=include + [f"{DAQP}/include"],
    # Pinocchio's header-only definitions (its pinocchio_headers target)
    define_macros=[("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
                   ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
                   ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
                   ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
                   ("NDEBUG", None)],
    cxx_std=17,
    # -O2 and no debug information: about 3 minutes on one core; no -mavx
    # (src/proxqp.cpp says why)
    extra_compile_args=["-O2", "-g0"],
)

readout = Pybind11Extension(
    "wbc.simulation._readout", ["src/plant_readout.cpp"],
    cxx_std=17, extra_compile_args=["-O2", "-g0"])


class BuildExt(build_ext):
    """``build_ext``, DAQP's library built first.

    Also when run alone, as in ``python setup.py build_ext --inplace``.
    """

    def run(self):
        """Build ``libdaqp.a``, then the extension."""
        self.run_command("build_clib")
        super().run()


setup(ext_modules=[assembly, readout], libraries=[daqp],
      cmdclass={"build_ext": BuildExt})
