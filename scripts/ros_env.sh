# Source me: the environment to run the colcon-installed package from the venv.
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
