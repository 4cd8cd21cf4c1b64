#!/usr/bin/env bash
# The Python package built the three ways a user builds it, each in a fresh venv and each unable to
# see a system Eigen (CMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local, even where libeigen3-dev is
# installed): it must find cmeel-eigen by itself, and the build log must say it did.
#   1. pip wheel .                          isolated: cmeel-eigen of pip's build environment
#   2. pip wheel --no-build-isolation .     cmeel-eigen installed in the venv
#   3. python -m build --sdist, then pip wheel of the sdist (isolated): the sdist carries the build
# Each wheel is installed in its venv, imported, and runs the paper's stable case.
# Leaves the wheel built from the sdist in build/packaging/wheel/ (tests/run.sh installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/packaging
rm -rf "$out"
mkdir -p "$out"
mask=(-C "cmake.define.CMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local")

smoke() {  # $1: venv; the installed wheel imports, runs a case and ships the C++ package
  "$1/bin/python" - <<'EOF'
import pathlib
import ipilc
c = ipilc.paper_case("stable")
e = ipilc.IPILC(c.model, **c.tuning).run(c.task, 30).errors
assert e[-1] < 1e-12, e
assert (pathlib.Path(ipilc.get_include()) / "ipilc.hpp").is_file(), ipilc.get_include()
assert (pathlib.Path(ipilc.get_cmake_dir()) / "ipilcConfig.cmake").is_file(), ipilc.get_cmake_dir()
print(f"ipilc {ipilc.__version__} from {pathlib.Path(ipilc.__file__).parent}: stable case E_p(30) = {e[-1]:.3e}")
EOF
}

eigen_from() {  # $1: build log, $2: regex the Eigen folder must match
  local line
  line=$(grep -o "ipilc: Eigen 3\.4[.0-9]* from .*" "$1" || true)
  [[ "$line" =~ $2 ]] || { echo "packaging: expected Eigen from $2, the build says: ${line:-nothing}" \
                             "(log: $1)"; exit 1; }
  echo "packaging: $(basename "$1" .log): ${line#ipilc: }"
}

build() {  # $1: name, then the pip arguments; the wheel lands in $out/$1
  pip_log="$out/$1.log"
  local name=$1
  shift
  "$venv/bin/python" -m pip wheel -v --no-deps --no-cache-dir -w "$out/$name" "$@" "${mask[@]}" \
    > "$pip_log" 2>&1 || { tail -40 "$pip_log"; echo "packaging: $name failed (log: $pip_log)"; exit 1; }
}

new_venv() {
  venv="$out/venv-$1"
  python -m venv "$venv"
  "$venv/bin/python" -m pip install -q --upgrade pip
}

# 1. The tree, isolated.
new_venv tree
build tree .
eigen_from "$pip_log" "/pip-build-env-[^/]+/.*/cmeel\.prefix/"
"$venv/bin/python" -m pip install -q "$out"/tree/ipilc-*.whl
smoke "$venv"

# 2. The tree, not isolated: the venv now holds cmeel-eigen (a dependency of ipilc).
"$venv/bin/python" -m pip install -q scikit-build-core pybind11 build
build no-isolation --no-build-isolation .
eigen_from "$pip_log" " from $PWD/$venv/lib/python[^/]*/site-packages/cmeel\.prefix/"

# 3. The sdist, then a wheel from it in a fresh venv.
"$venv/bin/python" -m build -q --sdist --outdir "$out/sdist" . > "$out/sdist.log" 2>&1 ||
  { tail -40 "$out/sdist.log"; exit 1; }
new_venv sdist
build wheel "$out"/sdist/ipilc-*.tar.gz
eigen_from "$pip_log" "/pip-build-env-[^/]+/.*/cmeel\.prefix/"
"$venv/bin/python" -m pip install -q "$out"/wheel/ipilc-*.whl
smoke "$venv"
