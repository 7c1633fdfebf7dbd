#!/usr/bin/env bash
# Real rosidl build of swiftpro_msgs (CMake + the system C compiler) into an ignored prefix in the
# repo, then a .pth hook in the venv so every venv process finds it without sourcing anything.
set -euo pipefail
venv=$(realpath "$1"); prefix=$(realpath -m "$2"); build=$(realpath -m "$3")
repo=$(cd "$(dirname "$0")/.." && pwd)
py="$venv/bin/python"
pyver=$("$py" -c 'import sys; print(f"python{sys.version_info[0]}.{sys.version_info[1]}")')
export AMENT_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
mkdir -p "$build"
# build NAME SOURCE_DIR BUILD_DIR
build_package() {
  local name=$1 source=$2 dir=$3 log="$3/build.log"
  mkdir -p "$dir"
  echo "build_msgs: configuring and building $name (log: $log)"
  if ! { cmake -S "$source" -B "$dir" -DCMAKE_PREFIX_PATH="$venv" \
          -DPython3_EXECUTABLE="$py" -DCMAKE_INSTALL_PREFIX="$prefix" -DBUILD_TESTING=OFF \
       && cmake --build "$dir" -j"$(nproc)" && cmake --install "$dir"; } >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "build_msgs: the $name build failed; full log in $log" >&2
    exit 1
  fi
}
build_package swiftpro_msgs "$repo/swiftpro_msgs" "$build"
# FollowJointTrajectory for the driver's action, where no control_msgs comes with ROS (PyPI has none):
# its real fields and types (the same type hashes), a subset of the package (tools/control_msgs_subset/package.xml).
if [ -d "$prefix/share/control_msgs" ] || ! "$py" -c 'import control_msgs' 2>/dev/null; then
  build_package control_msgs "$repo/tools/control_msgs_subset" "$build/control_msgs"
fi
site="$venv/lib/$pyver/site-packages"
hook="$site/_swiftpro_msgs_env.pth"
# Runs before ros_wheels_bootstrapper.pth (alphabetical order), which re-executes Python with
# LD_LIBRARY_PATH extended by the variable set here, so the typesupport libraries load.
cat >"$hook.tmp" <<PTH
import os, sys; l='$prefix/lib'; p=[x for x in os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if x]; (l in p) or os.environ.__setitem__('LD_LIBRARY_PATH', os.pathsep.join([l] + p)); a=[x for x in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if x]; ('$prefix' in a) or os.environ.__setitem__('AMENT_PREFIX_PATH', os.pathsep.join(['$prefix', '$venv'] + a)); sys.path.append('$prefix/lib/$pyver/site-packages')
PTH
mv "$hook.tmp" "$hook"
echo "build_msgs: installed into $prefix"
