#!/usr/bin/env bash
# test.sh: the whole test suite. Completes setup if anything is missing (fast otherwise),
# builds incrementally and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")"
./setup.sh --no-build
cmake --preset release >/dev/null
cmake --build --preset release
ctest --preset release
