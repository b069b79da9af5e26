# Source me (bash, after `make build`): the venv, its ROS prefix and the colcon install, with
# the node executables on PATH.
#
# The ROS 2 wheels install an ament prefix into the venv (share/ament_index): the RMW and
# message packages are found through it, so it belongs on AMENT_PREFIX_PATH. An underlay
# prefix has a local_setup.* script that puts it there (as /opt/ros/jazzy has); without one,
# colcon warns that the prefix "doesn't contain any 'local_setup.*' files" and does not
# chain it into the workspace's setup scripts. So the venv gets one (written once), which
# is sourced here, and after which `source install/setup.bash` sets up the venv prefix too.
if [ "${1:-}" = "--help" ] || [ "${1:-}" = "-h" ]; then
  echo "usage: . scripts/ros_env.sh   (source it, after make build): the venv, the install"
  echo "tree's setup and AMENT_PREFIX_PATH/PATH, so the node executables and ros2 run work"
  return 0 2>/dev/null || exit 0
fi
_here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$_here/.venv/bin/activate"
_venv_prefix="$(cd "$_here/.venv" && pwd -P)"
if [ ! -f "$_venv_prefix/local_setup.sh" ] || [ ! -f "$_venv_prefix/local_setup.bash" ]; then
  cat >"$_venv_prefix/local_setup.sh" <<EOF
# Written by sauvim_thrusters' scripts/ros_env.sh: this venv holds the ROS 2 wheels' ament
# prefix (share/ament_index); sourcing this puts it on AMENT_PREFIX_PATH, as an underlay's does.
case ":\${AMENT_PREFIX_PATH:-}:" in
  *":$_venv_prefix:"*) ;;
  *) export AMENT_PREFIX_PATH="$_venv_prefix\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}" ;;
esac
EOF
  printf '# Written by scripts/ros_env.sh (see local_setup.sh)\n. "%s/local_setup.sh"\n' \
    "$_venv_prefix" >"$_venv_prefix/local_setup.bash"
fi
# shellcheck disable=SC1091
. "$_venv_prefix/local_setup.bash"
_install="$(cd "$_here" && mkdir -p "${SAUVIM_INSTALL:-install}" && cd "${SAUVIM_INSTALL:-install}" && pwd)"
export SAUVIM_INSTALL="$_install"
# shellcheck disable=SC1091
. "$_install/setup.bash"
case ":$PATH:" in
  *":$_install/sauvim_thrusters/lib/sauvim_thrusters:"*) ;;
  *) export PATH="$_install/sauvim_thrusters/lib/sauvim_thrusters:$PATH" ;;
esac
unset _install _here _venv_prefix
