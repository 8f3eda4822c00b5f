#!/usr/bin/env bash
# One-command, idempotent set-up: .venv with ROS 2 Jazzy wheels, the project, and the interface
# packages it builds (pronk_msgs, tf2_msgs). Safe to re-run: installs only when pyproject.toml
# changed, rebuilds an interface package only when a file of its source changed.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV="$ROOT/.venv"
PYTHON=${PYTHON:-python3}

say() { echo "[setup ${SECONDS}s] $*" >&2; }
die() { echo "[setup] ERROR: $*" >&2; exit 1; }

for tool in "$PYTHON" cmake make c++ cc; do
  command -v "$tool" >/dev/null 2>&1 || die "'$tool' not found: install it (Debian: apt-get install \
cmake make g++ python3-venv) and re-run."
done
"$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' \
  || die "$PYTHON is $("$PYTHON" --version 2>&1); ROS 2 Jazzy wheels need Python >= 3.11."

if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV with $("$PYTHON" --version 2>&1)"
  "$PYTHON" -m venv "$VENV" || die "could not create the venv (Debian: apt-get install python3-venv)"
fi
PY="$VENV/bin/python"

# Install the project, its ROS wheels and the message build tools when pyproject.toml changed.
install_stamp="$VENV/.pronk_install"
want=$(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1)
if [ "$(cat "$install_stamp" 2>/dev/null)" != "$want" ]; then
  say "installing pronk_ros[test,msgbuild] and ROS 2 Jazzy wheels into .venv"
  "$PY" -m pip install --quiet --disable-pip-version-check -e "$ROOT[test,msgbuild]" 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" >&2 || true
  "$PY" -c "import rclpy, numpy, scipy, mcap" || die "pip install did not provide rclpy/numpy/scipy/mcap"
  echo "$want" >"$install_stamp"
else
  say "python packages up to date"
fi

# The wheels' CMake export files carry their build host's paths; point them at this venv.
py_include=$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
np_include=$("$PY" -c 'import numpy; print(numpy.get_include())')
mapfile -t stale < <(grep -rlE '/opt/python/cp3[0-9]+-cp3[0-9]+' "$VENV/share" \
  --include='*.cmake' 2>/dev/null || true)
if [ "${#stale[@]}" -gt 0 ]; then
  say "fixing build-host paths in ${#stale[@]} CMake files"
  sed -i -E \
    -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/lib/python3\.[0-9]+/site-packages/numpy/_core/include#$np_include#g" \
    -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/include/python3\.[0-9]+#$py_include#g" \
    "${stale[@]}"
fi

# Compile the numba kernels of the plants, the approximate map, the dead-beat solve and the
# robot view once (cached next to the sources), so that no node process pays the compilation
# on its first use.
# numba keys a cached kernel on the stamp of its own file only, not on the kernels it calls in
# other files (the dead-beat solve calls the map's and the plant's), so when any file with
# kernels changed since the last warm-up every cached kernel is dropped: none can be stale.
kernels_stamp="$VENV/.pronk_kernels"
want=$(grep -l "njit" "$ROOT"/pronk_ros/core/*.py | sort | xargs sha256sum | sha256sum \
  | cut -d' ' -f1)
if [ "$(cat "$kernels_stamp" 2>/dev/null)" != "$want" ]; then
  say "compiling the numba kernels (their sources changed)"
  find "$ROOT/pronk_ros" \( -name '*.nbi' -o -name '*.nbc' \) -delete
fi
# Byte-compile the project first: where PYTHONDONTWRITEBYTECODE is set no process writes its
# own .pyc, and every node process would compile pronk_ros anew (~0.1 s of CPU each).
"$PY" -m compileall -q "$ROOT/pronk_ros" >/dev/null || die "pronk_ros does not compile"
# The warm-up needs no interface package: it runs in the background while rosidl builds them
# (numba compiles on one core; the builds leave the other idle much of the time).
warm_log="$ROOT/build/warm-up.log"
mkdir -p "$ROOT/build"
"$PY" - >"$warm_log" 2>&1 <<'PY' &
from pronk_ros.core.approximate_map import ApproximateMap, stiffness_sensitivity
from pronk_ros.core.deadbeat import deadbeat_command, plant_return_map
from pronk_ros.core.parameters import nominal_slimpod
from pronk_ros.core.states import Apex, Command
from pronk_ros.core import slimpod, slip
from pronk_ros.core.robot_geometry import leg_loads, leg_set
apex, command = Apex(0.195, 1.6), Command(0.3459, 0.1613, 0.175)
template = nominal_slimpod().template()
assert slip.simulate_stride(apex, command, template).ok
assert slimpod.simulate_stride(apex, command, nominal_slimpod()).ok
stride = slimpod.simulate_stride(apex, command, nominal_slimpod(), trajectory=True)
assert stride.ok and stride.trajectory is not None
loads = leg_loads(stride.trajectory, stride.events, leg_set(nominal_slimpod()), command)
loads.at(loads.time, loads.contact)  # the robot view's kernels
fmap = ApproximateMap(template)
assert fmap.predict(apex, command).ok and stiffness_sensitivity(fmap, apex, command).speed < 0
for predictor in (fmap, plant_return_map(template)):
    assert deadbeat_command(apex, apex, predictor, initial=command).feasible
PY
warm_up=$!
trap 'kill "$warm_up" 2>/dev/null || true' EXIT  # a failed build stops it too

# Build and install an interface package with rosidl when any of its files changed (or its
# install is gone): pronk_msgs (msgs_schema/), and tf2_msgs (interfaces/tf2_msgs/: the /tf type,
# which has no Jazzy wheel).
build_interfaces() {  # NAME SOURCE_DIR PYTHON_CHECK
  local name=$1 source=$2 check=$3
  local stamp="$VENV/.pronk_$name" build="$ROOT/build/$name"
  local want
  want=$(cd "$source" && find . -type f -print0 | sort -z | xargs -0 sha256sum | sha256sum \
    | cut -d' ' -f1)
  if [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] && "$PY" -c "$check" >/dev/null 2>&1; then
    say "$name up to date"
    return
  fi
  say "building $name from ${source#"$ROOT"/} (rosidl)"
  rm -rf "$build"
  mkdir -p "$build"
  local log="$build/build.log"
  if ! (cmake -S "$source" -B "$build" -DCMAKE_PREFIX_PATH="$VENV" \
          -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$PY" -DBUILD_TESTING=OFF \
        && make -C "$build" -j2 && make -C "$build" install) >"$log" 2>&1; then
    tail -n 30 "$log" >&2
    die "building $name failed; full log: $log"
  fi
  "$PY" -c "$check" || die "$name built but does not import"
  echo "$want" >"$stamp"
}
build_interfaces pronk_msgs "$ROOT/msgs_schema" \
  "from pronk_msgs.msg import ApexState, BodyState, GaitEvent, LegCommand, StiffnessEstimate"
build_interfaces tf2_msgs "$ROOT/interfaces/tf2_msgs" "from tf2_msgs.msg import TFMessage"
if ! wait "$warm_up"; then
  cat "$warm_log" >&2
  die "the plants or the controller do not run"
fi
say "numba kernels compiled and checked"
echo "$want" >"$kernels_stamp"
say "ready: $VENV"
