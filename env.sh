# Source this file (bash) to get ROS 2 Jazzy, the built workspace and `ros2` in your shell:
#     source env.sh            # your own ROS domain
#     source env.sh RUN_DIR    # ... on the ROS domain of a run (RUN_DIR/run.env), to echo its topics live
# It runs the idempotent set-up first (a no-op when nothing changed).
_gnc_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ -f /opt/ros/jazzy/setup.bash ]; then
    # shellcheck disable=SC1091
    source /opt/ros/jazzy/setup.bash
fi
if python3 "$_gnc_root/tools/bootstrap.py"; then
    if [ ! -f /opt/ros/jazzy/setup.bash ]; then
        # shellcheck disable=SC1091
        VIRTUAL_ENV_DISABLE_PROMPT=1 source "$_gnc_root/.venv/bin/activate"
        case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;;
            *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV" ;; esac
        case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;;
            *) export CMAKE_PREFIX_PATH="${CMAKE_PREFIX_PATH:+$CMAKE_PREFIX_PATH:}$VIRTUAL_ENV" ;; esac
    fi
    # shellcheck disable=SC1091
    source "$_gnc_root/ros2_ws/install/setup.bash"
    # The workspace's `ros2` subset only where no real ros2cli is installed: never shadow it.
    _gnc_ros2_shim="$_gnc_root/ros2_ws/install/gnc_ros2cli/lib/gnc_ros2cli"
    _gnc_found_ros2="$(command -v ros2 || true)"
    if [ -z "$_gnc_found_ros2" ] && [ -x "$_gnc_ros2_shim/ros2" ]; then
        export PATH="$_gnc_ros2_shim:$PATH"
    fi
    export GNC_ROOT="$_gnc_root"
    # Fast DDS: announce every participant every 0.5 s (not 3 s), so a missed first discovery
    # exchange heals at once (tools/fastdds-discovery.xml); a profile of the user's own wins.
    if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]; then
        export FASTRTPS_DEFAULT_PROFILES_FILE="$_gnc_root/tools/fastdds-discovery.xml"
    fi
    unset _gnc_ros2_shim _gnc_found_ros2
    if [ -n "${1:-}" ]; then
        if [ -f "$1/run.env" ]; then
            # shellcheck disable=SC1091
            source "$1/run.env"
            echo "env.sh: on the ROS domain $ROS_DOMAIN_ID of the run in $1" >&2
        else
            echo "env.sh: $1/run.env not found (not a run folder?); the domain is unchanged" >&2
        fi
    fi
else
    echo "env.sh: set-up failed (see above)" >&2
fi
unset _gnc_root
