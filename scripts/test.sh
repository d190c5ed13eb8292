#!/usr/bin/env bash
# Sets up everything the test suite needs on a fresh Debian machine, then runs it.
# Usage: scripts/test.sh [pytest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup_env.sh
ensure_system_packages
ensure_venv
.venv/bin/lint-imports pyproject.toml
exec .venv/bin/python -m pytest "$@"
