#!/usr/bin/env bash
# Run a command inside the project's environment: the venv, the colcon install space and the
# loopback-only ROS network settings.
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source .venv/bin/activate
if [[ ${ROS_DISTRO:-} != jazzy ]]; then
  export AMENT_PREFIX_PATH=$VIRTUAL_ENV CMAKE_PREFIX_PATH=$VIRTUAL_ENV
fi
if [[ -f install/setup.bash ]]; then
  # shellcheck disable=SC1091
  source install/setup.bash
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec "$@"
