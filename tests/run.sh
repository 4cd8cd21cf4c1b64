#!/usr/bin/env bash
# The project's test command (README): installs the package with its test requirements, builds and
# runs the C++ tests in Debug, then pytest against the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install -q ".[test]"
cmake -S . -B build/debug -DCMAKE_BUILD_TYPE=Debug -Wno-dev > build-debug.log || { cat build-debug.log; exit 1; }
cmake --build build/debug -j2
ctest --test-dir build/debug --output-on-failure
mkdir -p build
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
