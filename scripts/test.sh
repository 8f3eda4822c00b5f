#!/usr/bin/env bash
# Set up (idempotent), lint, type-check and run the default test suite (everything but the
# `slow` sweeps).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$ROOT"
.venv/bin/ruff check pronk_ros tests scripts
.venv/bin/mypy  # strict on pronk_ros/core and pronk_ros/bag ([tool.mypy] in pyproject.toml)
exec .venv/bin/python -m pytest -m "not slow" "$@"
