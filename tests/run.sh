#!/usr/bin/env bash
# The project's test command (README): installs the package with its test requirements, builds and
# runs the C++ tests in Debug, then pytest against the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install -q ".[test]"
cmake -S . -B build/debug -DCMAKE_BUILD_TYPE=Debug -Wno-dev > build-debug.log || { cat build-debug.log; exit 1; }
cmake --build build/debug -j2
ctest --test-dir build/debug --output-on-failure
python -m pytest "$@"
