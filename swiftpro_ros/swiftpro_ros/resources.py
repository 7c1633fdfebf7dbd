"""Where the package's data files (urdf/, config/, launch/) are, in a checkout or a colcon install."""
from pathlib import Path

PACKAGE = "swiftpro_ros"


def share_dir() -> Path:
    """The folder holding urdf/ and config/: the repo root in a checkout, share/swiftpro_ros installed."""
    here = Path(__file__).resolve()
    checkout = here.parents[2]
    if (checkout / "urdf").is_dir() and (checkout / "config").is_dir():
        return checkout
    # colcon install: <prefix>/lib/pythonX.Y/site-packages/swiftpro_ros/resources.py
    installed = here.parents[4] / "share" / PACKAGE
    if installed.is_dir():
        return installed
    raise FileNotFoundError(
        f"cannot find the {PACKAGE} data files (urdf/, config/) near {here}: "
        "run from a checkout or a colcon install"
    )


def config_file(name: str) -> Path:
    return share_dir() / "config" / name


def urdf_file(name: str) -> Path:
    return share_dir() / "urdf" / name
