#!/usr/bin/env bash
# The main job: set up (idempotent), then a closed-loop pronking run with adaptation through the
# ROS node suite (simulator, dead-beat controller, stiffness adapter, recorder as separate
# processes), recorded to MCAP under bags/, with a summary and figures.
# Extra arguments go to `pronk launch` (e.g. --scenario stiffness_drift, --no-adapter).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$ROOT"
exec .venv/bin/pronk launch --scenario stiffness_low_20 "$@"
