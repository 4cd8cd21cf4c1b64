#!/usr/bin/env bash
# The project's test command (README): installs the package with its test requirements and the
# Cortex-M4 toolchain with QEMU (Debian's packages), builds and runs the C++ tests (Debug, then ASan +
# UBSan, then the embedded flavour), then pytest against the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install -q ".[test]"
mkdir -p build
# Cortex-M4F cross toolchain and QEMU (tests/python/test_cortex_m4.py). Installed: the test must
# run (IPILC_REQUIRE_CORTEX_M4=1 turns its skip into a failure). Not installable: one line, and
# pytest -ra lists the test as skipped.
m4_packages="gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm"
sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo -n"
if dpkg -s $m4_packages > /dev/null 2>&1 ||
    { $sudo apt-get update -q && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $m4_packages; } > build/apt-cortex-m4.log 2>&1; then
  export IPILC_REQUIRE_CORTEX_M4=1
else
  echo "tests/run.sh: could not install the Cortex-M4 toolchain and QEMU ($m4_packages; see build/apt-cortex-m4.log): test_cortex_m4 will be skipped"
fi
cmake -S . -B build/debug -DCMAKE_BUILD_TYPE=Debug -Wno-dev > build/debug.log || { cat build/debug.log; exit 1; }
cmake --build build/debug -j2
ctest --test-dir build/debug --output-on-failure
# ASan + UBSan (any report fatal): the C++ tests, then firmware_sim on every case, float and double,
# with sensor faults, a flag case and a bad flag (exit 2).
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Debug -DIPILC_SANITIZE=ON -DIPILC_BUILD_BENCH=OFF -Wno-dev \
  > build/asan.log || { cat build/asan.log; exit 1; }
cmake --build build/asan -j2
ctest --test-dir build/asan --output-on-failure
fw=build/asan/firmware_sim/firmware_sim
for c in unstable stable stable-fixed stable-disturbed; do
  for p in "" --float; do
    "$fw" --case "$c" $p --fault-samples 0,10,40,100 --fault-iteration 2 --csv build/asan/fw.csv \
      > /dev/null 2> build/asan/fw.err || { cat build/asan/fw.err; exit 1; }
  done
done
"$fw" --a -1.2,0.5,-0.1 --b 0.8 --points 5:1,20:-2,45:3 --T 50 --N 5 --M 2 --disturbance eq27 --float > /dev/null
rc=0; "$fw" --case nope 2> /dev/null || rc=$?
[ "$rc" = 2 ] || { echo "firmware_sim --case nope: exit $rc, expected 2"; exit 1; }
echo "firmware_sim: clean under ASan + UBSan"
# The embedded flavour (-fno-exceptions -fno-rtti -Wall -Wextra -Werror, Release); its
# firmware_sim is the one pytest compares with the Python package.
cmake -S . -B build/embedded -DCMAKE_BUILD_TYPE=Release -DIPILC_EMBEDDED=ON -DIPILC_BUILD_TESTS=OFF \
  -DIPILC_BUILD_BENCH=OFF -Wno-dev > build/embedded.log || { cat build/embedded.log; exit 1; }
cmake --build build/embedded -j2
export IPILC_FIRMWARE_SIM="$PWD/build/embedded/firmware_sim/firmware_sim"
python -m pytest "$@"
