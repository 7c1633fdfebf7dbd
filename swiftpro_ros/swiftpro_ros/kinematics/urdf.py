"""Expanding ``urdf/swiftpro.urdf.xacro`` for a geometry (the xacro package; no ROS needed)."""
from __future__ import annotations

import tempfile
from pathlib import Path

from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.resources import urdf_file

XACRO = "swiftpro.urdf.xacro"


def expand_urdf(geometry: Geometry | None = None, geometry_file: str | Path | None = None, prefix: str = "") -> str:
    """The URDF XML for a geometry object or a geometry YAML file (nominal when neither is given);
    ``prefix`` goes before every link and joint name (several arms on one graph)."""
    import xacro

    with tempfile.TemporaryDirectory() as tmp:
        if geometry_file is None:
            geometry_file = (geometry or Geometry.nominal()).save(Path(tmp) / "geometry.yaml")
        document = xacro.process_file(str(urdf_file(XACRO)), mappings={"geometry": str(geometry_file),
                                                                              "prefix": prefix})
        return document.toprettyxml(indent="  ")
