"""Where the nodes' executables are and the environment they run in, without the launcher's
imports (scenarios, numba, scipy), so that ``nanopos run`` and ``nanopos record`` start at once.
"""
from __future__ import annotations

import os
import pathlib
from typing import Mapping

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from nanopos_common.paths import config_dir

__all__ = ["executable_path", "node_environment"]


def executable_path(package: str, executable: str) -> pathlib.Path:
    """Where ``ros2 run package executable`` finds it: ``<prefix>/lib/<package>/<executable>``."""
    try:
        prefix = pathlib.Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise ValueError(f"package {package!r} is not in the ament index "
                         "(source ros2_ws/install/setup.bash after colcon build)") from None
    path = prefix / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise ValueError(f"package {package!r} has no executable {executable!r} ({path})")
    return path


def node_environment(domain_id: int | None = None, base: Mapping[str, str] | None = None):
    """The environment nodes run in: discovery on localhost unless set, a domain if given."""
    env = dict(os.environ if base is None else base)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("NANOPOS_CONFIG", str(config_dir()))
    # numpy/scipy's OpenBLAS starts a thread per core; on 2 cores shared by 4-5 node processes
    # its threads spin against each other: scipy.linalg.expm of a 4x4 took 7 ms instead of
    # 12 us, the controller's stability check 30-45 ms instead of 3 (docs/performance.md)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    # 50 ms writer heartbeats: a node that ends learns at once that its readers have
    # everything (Fast DDS's 3 s default held each node's shutdown up to 3 s a publisher)
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / "dds" / "fastdds.xml"))
    env["PYTHONUNBUFFERED"] = "1"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env
