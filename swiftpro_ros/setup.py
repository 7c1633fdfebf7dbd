"""ament_python build of swiftpro_ros for colcon; pip installs from the repo's pyproject.toml instead.

The calibration library lives in ../calibration and the data files in ../urdf, ../config and
../launch; they are installed from there so that a colcon install is complete. The executables
are read from pyproject.toml so that there is one list of them.
"""
import tomllib
from pathlib import Path

from setuptools import find_packages, setup

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
PROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def _rel(path: Path) -> str:
    return str(Path("..") / path.relative_to(REPO))


def _data(folder: str) -> tuple[str, list[str]]:
    files = sorted(p for p in (REPO / folder).rglob("*") if p.is_file())
    return (f"share/swiftpro_ros/{folder}", [_rel(p) for p in files])


packages = find_packages(where=".", include=["swiftpro_ros*"])
calibration = find_packages(where="../calibration", include=["swiftpro_calibration*"])
package_dir = {p: p.replace(".", "/") for p in packages}
package_dir.update({p: "../calibration/" + p.replace(".", "/") for p in calibration})

setup(
    name="swiftpro_ros",
    version=PROJECT["version"],
    description=PROJECT["description"],
    license="BSD-3-Clause",
    packages=packages + calibration,
    package_dir=package_dir,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/swiftpro_ros"]),
        ("share/swiftpro_ros", ["package.xml"]),
        _data("urdf"),
        _data("config"),
        _data("launch"),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in PROJECT["scripts"].items()]
    },
)
