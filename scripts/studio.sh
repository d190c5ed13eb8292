#!/usr/bin/env bash
# Sets up the environment as scripts/test.sh does, then launches AMD Studio.
# Usage: scripts/studio.sh [PROJECT.amdproj] [--model NAME] [--steps N]
# With no project it opens the example timeline; the embedded default model is used.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup_env.sh
ensure_system_packages
ensure_venv
if [ -z "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  echo "No display found: run AMD Studio on a desktop, or under Xvfb with: xvfb-run -a scripts/studio.sh" >&2
  exit 1
fi
exec .venv/bin/amd-studio "$@"
