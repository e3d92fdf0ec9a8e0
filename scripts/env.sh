# Source this to get the nanopos workspace: venv, built workspace, DDS kept on this machine.
_nanopos_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
source "$_nanopos_root/.venv/bin/activate"
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$_nanopos_root/.venv}"
_nanopos_setup="$_nanopos_root/ros2_ws/install/setup.bash"
# colcon's setup scripts read unset variables; relax nounset while sourcing them.
_nanopos_opts=$-; set +u
# shellcheck disable=SC1090
source "$_nanopos_setup"
case $_nanopos_opts in *u*) set -u ;; esac
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# one OpenBLAS thread per process: its worker threads cost far more than they give on 2 cores
# shared by the graph's processes (docs/performance.md)
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# the project's Fast DDS profile (50 ms writer heartbeats, 0.5 s participant announcements:
# fast stops and fast tool answers, docs/reliability.md) unless the user has one
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_nanopos_root/config/dds/fastdds.xml}"
export NANOPOS_ROOT="$_nanopos_root"
unset _nanopos_root _nanopos_setup _nanopos_opts
