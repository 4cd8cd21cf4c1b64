#!/usr/bin/env bash
# The project's test command (README). In order:
# 1. Debian's packages the tests use: the Cortex-M4 toolchain with QEMU, libeigen3-dev and clang-format;
# 2. tests/packaging.sh: the wheel built three ways (tree, no build isolation, sdist), each in a
#    fresh venv that cannot see the system Eigen, each imported and run;
# 3. the wheel built from the sdist, installed here with the test requirements;
# 4. ruff: the Python linter and the formatter's check (pyproject.toml, [tool.ruff]); clang-format's
#    check of the C++ (.clang-format);
# 5. the C++ tests (Debug, then ASan + UBSan, then the embedded flavour), and the Release benchmark
#    ipilc_bench (not in the wheel: python -m ipilc bench and test_bench find it through $IPILC_BENCH);
# 6. the API reference (Sphinx, warnings as errors);
# 7. pytest against the installed package, every test (the slow ones too: pytest -m "not slow" skips them).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p build
# Installed: the tests that need them must run (IPILC_REQUIRE_DEBIAN=1 turns their skip into a
# failure). Not installable: one line, and pytest -ra lists those tests as skipped.
debian_packages="gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm libeigen3-dev clang-format"
sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo -n"
if dpkg -s $debian_packages > /dev/null 2>&1 ||
    { $sudo apt-get update -q && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $debian_packages; } > build/apt.log 2>&1; then
  export IPILC_REQUIRE_DEBIAN=1
else
  echo "tests/run.sh: could not install $debian_packages (see build/apt.log): test_cortex_m4 and the system-Eigen test will be skipped"
fi
bash tests/packaging.sh
wheel=$(ls build/packaging/wheel/ipilc-*.whl)
python -m pip install -q "$wheel[test]"
python -m pip install -q --force-reinstall --no-deps "$wheel"  # this build, even over an ipilc 0.2.0
python -m ruff check .
python -m ruff format --check .
# C++ style (.clang-format); Debian's clang-format, installed above.
if command -v clang-format > /dev/null; then
  git ls-files '*.hpp' '*.cpp' '*.h' '*.c' | xargs clang-format --dry-run --Werror
elif [ -n "${CI:-}" ]; then
  echo "tests/run.sh: clang-format is missing (see build/apt.log)"; exit 1
fi
cmake -S . -B build/debug -DCMAKE_BUILD_TYPE=Debug > build/debug.log || { cat build/debug.log; exit 1; }
cmake --build build/debug -j2
ctest --test-dir build/debug --output-on-failure
# ASan + UBSan (any report fatal): the C++ tests, then firmware_sim on every case, float and double,
# with sensor faults, a flag case and a bad flag (exit 2).
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Debug -DIPILC_SANITIZE=ON -DIPILC_BUILD_BENCH=OFF \
  > build/asan.log || { cat build/asan.log; exit 1; }
cmake --build build/asan -j2
ctest --test-dir build/asan --output-on-failure
fw=build/asan/firmware_sim/firmware_sim
for c in unstable stable stable-fixed stable-disturbed; do
  for p in "" --float; do
    "$fw" --case "$c" $p --fault-samples 0,10,40,100 --fault-iteration 2 --abort-at 3:40 --csv build/asan/fw.csv \
      > /dev/null 2> build/asan/fw.err || { cat build/asan/fw.err; exit 1; }
  done
done
"$fw" --a -1.2,0.5,-0.1 --b 0.8 --points 5:1,20:-2,45:3 --T 50 --N 5 --M 2 --disturbance eq27 --float > /dev/null
# Output limits: the dynamic QpLimiter (soft samples under a gain error) and the fixed-size QpOutputLimiter.
"$fw" --a -1.6,0.64 --b 0.04 --points 8:1,40:1 --T 40 --N 5 --M 3 --y-min 0.3 --y-max 1.01 --u-max 5 \
  --plant-b 0.048 --iterations 5 > /dev/null 2> build/asan/fw.err || { cat build/asan/fw.err; exit 1; }
for p in "" --float; do
  "$fw" --case wood-berry --y-max 1.02,inf --iterations 3 $p > /dev/null 2> build/asan/fw.err || { cat build/asan/fw.err; exit 1; }
  "$fw" --case stable --y-max 9.03 --iterations 3 $p > /dev/null 2> build/asan/fw.err || { cat build/asan/fw.err; exit 1; }
done
rc=0; "$fw" --case nope 2> /dev/null || rc=$?
[ "$rc" = 2 ] || { echo "firmware_sim --case nope: exit $rc, expected 2"; exit 1; }
echo "firmware_sim: clean under ASan + UBSan"
# The embedded flavour (-fno-exceptions -fno-rtti -Wall -Wextra -Werror, Release); its
# firmware_sim is the one pytest compares with the Python package.
cmake -S . -B build/embedded -DCMAKE_BUILD_TYPE=Release -DIPILC_EMBEDDED=ON -DIPILC_BUILD_TESTS=OFF \
  -DIPILC_BUILD_BENCH=OFF > build/embedded.log || { cat build/embedded.log; exit 1; }
cmake --build build/embedded -j2
# The C++ step benchmark, Release, from the tree (the wheel does not carry it; bench.BUILD_BENCH).
cmake -S . -B build/bench -DCMAKE_BUILD_TYPE=Release -DIPILC_BUILD_TESTS=OFF -DIPILC_BUILD_FIRMWARE_SIM=OFF \
  > build/bench.log || { cat build/bench.log; exit 1; }
cmake --build build/bench --target ipilc_bench -j2
export IPILC_BENCH="$PWD/build/bench/cpp/bench/ipilc_bench"
# Its DAQP comparison (the daqp sdist's C sources, fetched by CMake from PyPI): built, test_bench
# requires it (IPILC_REQUIRE_DAQP=1); not obtainable, one line, and the bench says so in its JSON.
if grep -q '^IPILC_DAQP_FOUND:INTERNAL=1$' build/bench/CMakeCache.txt; then
  export IPILC_REQUIRE_DAQP=1
else
  echo "tests/run.sh: ipilc_bench was built without DAQP (see build/bench.log): its qp_vs_daqp is not checked"
fi
# The API reference from the installed package's docstrings, with the README and docs/ (warnings are errors).
python -m sphinx -q -W --keep-going -c docs . build/docs
echo "docs: build/docs/docs/index.html"
export IPILC_FIRMWARE_SIM="$PWD/build/embedded/firmware_sim/firmware_sim"
python -m pytest "$@"
