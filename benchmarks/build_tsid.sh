#!/usr/bin/env bash
# Build TSID 1.10.0 (stack-of-tasks/tsid) from its PyPI sdist against the
# Pinocchio of the current Python environment, for benchmarks/tsid_talos.py.
#
#   bash benchmarks/build_tsid.sh            # about 10 min on 2 cores
#   bash benchmarks/build_tsid.sh --force    # rebuild an existing build
#
# Why: the PyPI wheel `tsid==1.10.0` aborts inside tsid.RobotWrapper with
# pin 4 (binary mismatch) and has no ProxQP. Never `pip install tsid`.
#
# Everything goes to a cache folder outside the repository:
#   ${WBC_TSID_PREFIX:-$HOME/.cache/wbc/tsid}/
#     src/      the sdist, unpacked        build/    CMake build tree
#     deps/     build-only pip packages (eigen, urdfdom-headers, cereal,
#               simde headers) and eiquadprog, installed with
#               `pip install --no-deps --target`, so the Python environment
#               and wbc's dependencies are left untouched
#     install/  TSID itself (lib/, include/, lib/python3.X/site-packages/)
#     build.log, env.sh
#
# The sdist comes from pip's configured package index (pip.conf, PIP_*
# variables), checked against its sha256.
#
# Environment: WBC_TSID_PREFIX (cache folder), PYTHON (interpreter, default
# `python`), WBC_TSID_JOBS (default 2), WBC_TSID_PROXQP (ON/OFF, default ON:
# falls back to OFF if the ProxQP build fails).
set -euo pipefail

VERSION=1.10.0
SHA256=199e60fbacbd08c4d82ddbec3346d3c7ceaa201161d0f170373f9cba1dc06ec1
PREFIX="${WBC_TSID_PREFIX:-$HOME/.cache/wbc/tsid}"
PYTHON="${PYTHON:-python}"
JOBS="${WBC_TSID_JOBS:-2}"
PROXQP="${WBC_TSID_PROXQP:-ON}"
BUILD_DEPS=(cmeel-eigen cmeel-urdfdom-headers cmeel-cereal cmeel-simde
            eiquadprog)

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/.." && pwd)"
mkdir -p "$PREFIX"
PREFIX="$(cd "$PREFIX" && pwd)"
case "$PREFIX/" in
    "$repo"/*) echo "error: WBC_TSID_PREFIX=$PREFIX is inside the" \
                    "repository $repo; choose a folder outside it" >&2
               exit 2 ;;
esac

t_start=$(date +%s)
say() { echo "[build_tsid $(( $(date +%s) - t_start ))s] $*"; }

PYEXE="$("$PYTHON" -c 'import sys; print(sys.executable)')"
PYVER="$("$PYEXE" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
CMEEL="$("$PYEXE" -c 'import cmeel, pathlib; print(pathlib.Path(
    cmeel.__file__).parent.parent / "cmeel.prefix")')"
PIN="$("$PYEXE" -c 'import pinocchio; print(pinocchio.__version__)')"
[ -d "$CMEEL/lib/cmake/pinocchio" ] || {
    echo "error: no Pinocchio CMake config under $CMEEL (pip install pin)" >&2
    exit 1; }
say "python $PYEXE ($PYVER), pin $PIN, cmeel prefix $CMEEL"
say "cache $PREFIX"

# 1. The sdist, fetched by `pip download` from pip's configured index, its
# sha256 checked by pip (--require-hashes). pip then prepares the sdist's
# metadata, which for this CMake package is a whole build and fails here
# (no Eigen yet, no build isolation): the source tree pip verified and
# unpacked is kept (--no-clean, in a temporary folder of ours) and used.
SRC="$PREFIX/src/libtsid-$VERSION"
if [ ! -f "$SRC/CMakeLists.txt" ]; then
    fetch="$PREFIX/fetch"
    rm -rf "$fetch" "$SRC"
    mkdir -p "$fetch/tmp" "$PREFIX/src"
    echo "libtsid==$VERSION --hash=sha256:$SHA256" > "$fetch/requirements.txt"
    say "pip download libtsid==$VERSION (sdist, sha256 checked)"
    TMPDIR="$fetch/tmp" "$PYEXE" -m pip download --quiet --no-deps \
        --no-binary libtsid --no-build-isolation --no-clean \
        --require-hashes -r "$fetch/requirements.txt" -d "$fetch" \
        > "$fetch/pip.log" 2>&1 || true
    if [ -f "$fetch/libtsid-$VERSION.tar.gz" ]; then
        tar -xzf "$fetch/libtsid-$VERSION.tar.gz" -C "$PREFIX/src"
    else
        tree="$(find "$fetch/tmp" -mindepth 2 -maxdepth 2 -type d \
            -name 'libtsid_*' | head -1)"
        if [ -z "$tree" ] || [ ! -f "$tree/CMakeLists.txt" ]; then
            echo "error: pip download libtsid==$VERSION failed (see" \
                 "$fetch/pip.log)" >&2
            exit 1
        fi
        mv "$tree" "$SRC"
    fi
    rm -rf "$fetch"
fi

# 2. Build-only headers (and the eiquadprog library TSID links to), outside
# the Python environment.
DEPS="$PREFIX/deps"
if [ ! -d "$DEPS/cmeel.prefix/lib/cmake/eiquadprog" ] ||
   [ ! -d "$DEPS/cmeel.prefix/share/eigen3" ]; then
    say "pip install --no-deps --target $DEPS ${BUILD_DEPS[*]}"
    "$PYEXE" -m pip install --quiet --no-deps --upgrade --target "$DEPS" \
        "${BUILD_DEPS[@]}"
fi
DEPP="$DEPS/cmeel.prefix"

# 3. Configure, build, install (unless already installed).
INSTALL="$PREFIX/install"
BUILD="$PREFIX/build"
if [ "${1:-}" != "--force" ] && [ -f "$PREFIX/env.sh" ] &&
   [ -d "$INSTALL/lib/python$PYVER/site-packages/tsid" ]; then
    say "already built in $INSTALL (bash $0 --force rebuilds)"
    cat "$PREFIX/env.sh"
    exit 0
fi
configure() {
    local proxqp="$1"
    rm -rf "$BUILD"
    say "cmake configure (BUILD_WITH_PROXQP=$proxqp)"
    nice -n 15 cmake -S "$SRC" -B "$BUILD" -G Ninja \
        -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_INSTALL_PREFIX="$INSTALL" \
        -DCMAKE_PREFIX_PATH="$DEPP;$CMEEL" \
        -DCMAKE_INSTALL_RPATH="$INSTALL/lib;$DEPP/lib;$CMEEL/lib" \
        -DCMAKE_INSTALL_RPATH_USE_LINK_PATH=ON \
        -DPYTHON_EXECUTABLE="$PYEXE" \
        -DPython3_EXECUTABLE="$PYEXE" \
        -DBUILD_PYTHON_INTERFACE=ON \
        -DBUILD_WITH_PROXQP="$proxqp" \
        -DBUILD_TESTING=OFF \
        -DINSTALL_DOCUMENTATION=OFF \
        -DCMAKE_VERBOSE_MAKEFILE=OFF
}
build() {
    say "building with $JOBS jobs (nice 15)"
    nice -n 15 cmake --build "$BUILD" -j "$JOBS" &&
        nice -n 15 cmake --install "$BUILD"
}
if ! { configure "$PROXQP" && build; }; then
    if [ "$PROXQP" = ON ]; then
        say "build with ProxQP failed: retrying with BUILD_WITH_PROXQP=OFF"
        PROXQP=OFF
        configure OFF && build
    else
        exit 1
    fi
fi

SITE="$INSTALL/lib/python$PYVER/site-packages"
[ -d "$SITE/tsid" ] || SITE="$(dirname "$(find "$INSTALL" -name \
    '__init__.py' -path '*/tsid/*' | head -1)")/.."
SITE="$(cd "$SITE" && pwd)"
LDPATH="$INSTALL/lib:$DEPP/lib:$CMEEL/lib"
cat > "$PREFIX/env.sh" <<EOF
# TSID $VERSION built by benchmarks/build_tsid.sh (BUILD_WITH_PROXQP=$PROXQP)
export PYTHONPATH="$SITE\${PYTHONPATH:+:\$PYTHONPATH}"
export LD_LIBRARY_PATH="$LDPATH\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
EOF
echo "$PROXQP" > "$PREFIX/proxqp"

say "checking: import tsid with pin $PIN"
PYTHONPATH="$SITE" LD_LIBRARY_PATH="$LDPATH" "$PYEXE" -c '
import pinocchio, tsid
print("tsid", tsid.__file__, "proxqp:", hasattr(tsid, "SolverProxQP"))'

say "done: TSID $VERSION in $INSTALL (BUILD_WITH_PROXQP=$PROXQP)"
cat <<EOF

Use it:
  benchmarks/tsid_env.py finds this cache by itself (WBC_TSID_PREFIX);
  from a shell:  source $PREFIX/env.sh
  i.e.  PYTHONPATH=$SITE
        LD_LIBRARY_PATH=$LDPATH  (only if the RPATH does not resolve)
  then: python benchmarks/tsid_talos.py
EOF
