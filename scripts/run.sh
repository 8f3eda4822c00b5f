#!/usr/bin/env bash
# The main job: set up (idempotent), then a closed-loop pronking run with adaptation through the
# ROS node suite (simulator, dead-beat controller, stiffness adapter, recorder as separate
# processes), recorded to MCAP in bags/<name>/, with a summary, an offline re-check of the
# recording and figures in bags/<name>/figures/, with a short GIF of the robot (run.gif).
# Extra arguments go to `pronk launch` (e.g. --no-adapter, --mode realtime, --strides 120).
# The default scenario runs the paper's chain on the honest contact: the traction SLIP-T inputs
# (hip torque following the leg force) on unilateral legs with friction cones (mu = 0.8, 30 N m
# per planar leg). Ablations, one scenario away: SCENARIO=stiffness_low_20_radial (the seed's
# literal radial inputs), SCENARIO=stiffness_low_20_bilateral (legs may pull, no cones),
# SCENARIO=stiffness_low_20_torque (constant-torque SLIP-T).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$ROOT"
SCENARIO=${SCENARIO:-stiffness_low_20}
BAG="bags/${SCENARIO}_$(date -u +%Y_%m_%d-%H_%M_%S)"
.venv/bin/pronk launch --scenario "$SCENARIO" --bag "$BAG" "$@"
echo
info=$(.venv/bin/pronk bag info "$BAG")
echo "$info"
echo
.venv/bin/pronk bag analyze "$BAG" --scenario "$SCENARIO" --figures "$BAG/figures"
echo
if grep -q "/pronk/robot_markers" <<<"$info"; then
  .venv/bin/pronk bag animate "$BAG" -o "$BAG/figures/run.gif" --start 1 --duration 2
else
  echo "no robot view in the bag (--no-robot-view or --body-state-rate 0): no run.gif"
fi
