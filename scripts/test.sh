#!/usr/bin/env bash
# Sets up everything the test suite needs on a fresh Debian machine, then runs it.
# Usage: scripts/test.sh [pytest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup_env.sh
ensure_system_packages
ensure_venv
.venv/bin/lint-imports pyproject.toml
# One test process per core (at most 4; AMD_TEST_WORKERS overrides, 0 runs in this process).
# Tests of one file share a process, so their module fixtures are built once.
workers=${AMD_TEST_WORKERS:-$(( $(nproc) < 4 ? $(nproc) : 4 ))}
exec .venv/bin/python -m pytest -n "$workers" --dist loadfile "$@"
