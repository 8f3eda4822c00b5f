#!/usr/bin/env bash
# Set up (idempotent) and run the default test suite (everything but the `slow` sweeps).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$ROOT"
.venv/bin/ruff check pronk_ros tests scripts
exec .venv/bin/python -m pytest -m "not slow" "$@"
