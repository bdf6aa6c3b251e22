#!/usr/bin/env bash
# The README's command reference from the built binary: scripts/command_reference.sh [--update
# README.md] (BINARY: $STABLEGRASP_BIN or build/pipeline/stablegrasp).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
exec python3 "$here/scripts/command_reference.py" "${STABLEGRASP_BIN:-$here/build/pipeline/stablegrasp}" "$@"
