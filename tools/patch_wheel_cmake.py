"""Point the CMake exports of the ROS 2 wheels at this venv's Python.

Some exported targets (service_msgs, actionlib_msgs, rmw_dds_common, ...) name the wheel builder's
paths /opt/python/cp311-cp311/...; CMake's generate step fails on them until they name this venv's
include dir and site-packages. Idempotent: a second run finds nothing to change.
"""
import sys
import sysconfig
from pathlib import Path

BUILDER_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILDER_SITE = "/opt/python/cp311-cp311/lib/python3.11/site-packages"


def main(venv: str) -> int:
    prefix = Path(venv).resolve()
    include = sysconfig.get_paths()["include"]
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    changed = 0
    for cmake_file in (prefix / "share").rglob("*.cmake"):
        text = cmake_file.read_text(errors="surrogateescape")
        if "/opt/python/cp311-cp311" not in text:
            continue
        text = text.replace(BUILDER_INCLUDE, include).replace(BUILDER_SITE, str(site))
        tmp = cmake_file.with_suffix(".cmake.tmp")
        tmp.write_text(text, errors="surrogateescape")
        tmp.replace(cmake_file)
        changed += 1
    print(f"patch_wheel_cmake: {changed} CMake export file(s) pointed at {prefix}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else sys.prefix))
