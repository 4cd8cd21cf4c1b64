#!/usr/bin/env bash
# The Python package built the three ways a user builds it, each in a fresh venv and each unable to
# see a system Eigen (CMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local, even where libeigen3-dev is
# installed): it must find cmeel-eigen by itself, and the build log must say it did.
#   1. pip wheel .                          isolated: cmeel-eigen of pip's build environment
#   2. pip wheel --no-build-isolation .     cmeel-eigen installed in the venv
#   3. python -m build --sdist, then pip wheel of the sdist (isolated): the sdist carries the build
# Each wheel holds the module, the headers and the CMake package only (no ipilc/bin/: the benchmark
# is built from the tree); the first and the last are installed in their venv, imported, and run
# the paper's stable case.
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

contents() {  # $1: a wheel; the module (Python files, the stub, one extension), headers, CMake package only
  python - "$1" <<'EOF'
import re
import sys
import zipfile

names = [n for n in zipfile.ZipFile(sys.argv[1]).namelist() if not n.endswith("/")]
kinds = {
    "module": r"ipilc/(__pycache__/)?[^/]+",
    "headers": r"ipilc/include/.+\.hpp",
    "cmake package": r"ipilc/share/cmake/ipilc/[^/]+\.cmake",
    "metadata": r"ipilc-[^/]+\.dist-info/.+",
}
other = [n for n in names if not any(re.fullmatch(p, n) for p in kinds.values())]
bins = [n for n in names if n.startswith("ipilc/bin/")]
extensions = [n for n in names if re.fullmatch(r"ipilc/[^/]+\.(so|pyd|dylib|dll)", n)]
assert not bins, f"the wheel holds ipilc/bin/ (build ipilc_bench from the tree instead): {bins}"
assert not other, f"the wheel holds more than the module, headers and CMake package: {other}"
assert len(extensions) == 1 and "_core." in extensions[0], f"one extension module, ipilc._core: {extensions}"
for need in ("ipilc/include/ipilc.hpp", "ipilc/share/cmake/ipilc/ipilcConfig.cmake", "ipilc/py.typed"):
    assert need in names, f"the wheel lacks {need}"
count = {k: sum(bool(re.fullmatch(p, n)) for n in names) for k, p in kinds.items()}
print(f"packaging: {sys.argv[1].rsplit('/', 1)[-1]}: " + ", ".join(f"{v} {k}" for k, v in count.items()) + ", no ipilc/bin/")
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
contents "$out"/tree/ipilc-*.whl
"$venv/bin/python" -m pip install -q "$out"/tree/ipilc-*.whl
smoke "$venv"

# 2. The tree, not isolated: the venv now holds cmeel-eigen (a dependency of ipilc).
"$venv/bin/python" -m pip install -q scikit-build-core pybind11 build
build no-isolation --no-build-isolation .
eigen_from "$pip_log" " from $PWD/$venv/lib/python[^/]*/site-packages/cmeel\.prefix/"
contents "$out"/no-isolation/ipilc-*.whl

# 3. The sdist, then a wheel from it in a fresh venv.
"$venv/bin/python" -m build -q --sdist --outdir "$out/sdist" . > "$out/sdist.log" 2>&1 ||
  { tail -40 "$out/sdist.log"; exit 1; }
new_venv sdist
build wheel "$out"/sdist/ipilc-*.tar.gz
eigen_from "$pip_log" "/pip-build-env-[^/]+/.*/cmeel\.prefix/"
contents "$out"/wheel/ipilc-*.whl
"$venv/bin/python" -m pip install -q "$out"/wheel/ipilc-*.whl
smoke "$venv"
