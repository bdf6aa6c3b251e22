#!/usr/bin/env bash
# Set-up (packages + build), then the whole test suite through ctest.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${BUILD_DIR:-$here/build}
"$here/scripts/setup.sh" "$build"
cd "$build"
ctest --output-on-failure --parallel "$(nproc)" --timeout 600
# The readers of outside input again under AddressSanitizer + UBSan (README "Sanitizers"),
# then fuzzed for 20 s each (README "Fuzzing").
"$here/scripts/sanitize.sh"
"$here/scripts/fuzz.sh"
