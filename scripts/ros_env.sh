# Source me: the environment to run the colcon-installed package from the venv.
if [ "${1:-}" = "--help" ] || [ "${1:-}" = "-h" ]; then
  echo "usage: . scripts/ros_env.sh   (source it, after make build): the venv, the install"
  echo "tree's setup and AMENT_PREFIX_PATH/PATH, so the node executables and ros2 run work"
  return 0 2>/dev/null || exit 0
fi
# colcon's setup script sets AMENT_PREFIX_PATH to the install tree only; the ROS
# wheels find their RMW and message packages through the venv prefix, so add it.
_here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$_here/.venv/bin/activate"
# shellcheck disable=SC1091
_install="$(cd "$_here" && mkdir -p "${SAUVIM_INSTALL:-install}" && cd "${SAUVIM_INSTALL:-install}" && pwd)"
export SAUVIM_INSTALL="$_install"
. "$_install/setup.bash"
export AMENT_PREFIX_PATH="$_install/sauvim_thrusters:$_here/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export PATH="$_install/sauvim_thrusters/lib/sauvim_thrusters:$PATH"
unset _install
unset _here
