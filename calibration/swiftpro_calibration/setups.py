"""What a tracker-free setup knows and what it leaves to the fit: surfaces the tip touched and
templates whose holes it was seated in.

A surfaces file (YAML) says what is known of each surface; a surface it does not name is an
unknown plane of its own::

    surfaces:
      table: {}                               # an unknown plane: height and two slopes, fitted
      block: {above: table, height_mm: 25.00} # parallel to the table, 25 mm above it
      box: {above: table}                     # parallel to the table, its height fitted
    template:
      seat_mm: 0.0                            # how high a seated tip is above the template's surface (else fitted)
    camera:
      marker_height_mm: -10.0                 # the marker's centre above the tool point, measured (for views)

Unknowns, in the model's frame (the firmware frame of the calibrated model, mm and degrees): per
surface without ``above``, ``<surface>_height_mm`` (z at x = y = 0) and ``<surface>_slope_x_deg``,
``_slope_y_deg`` (z = h + tan(sx) x + tan(sy) y); per surface ``above`` another without a known height,
``<surface>_height_mm`` (above it, perpendicular); per template placement ``template_<name>_x_mm``,
``_y_mm``, ``_yaw_deg`` (its origin and its x axis's heading on its surface); and
``template_seat_mm`` unless the file gives it; with a camera's views, the camera's pose and the
marker's holder (``camera_views.py``).

Residuals: a contact's is the height of the model's tool point above its surface (one
coordinate, in z); a hole's is the model's tool point minus the hole (three).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swiftpro_calibration.camera_views import ViewModel, view_names
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError

DEG = np.pi / 180.0
SEAT = "template_seat_mm"
DIFFERENCE_STEP = 1e-6  # of a setup unknown, for its central differences (its effect is smooth and cheap)


@dataclass(frozen=True)
class Surface:
    on: str | None = None  # the surface it lies on (parallel to it), None: a plane of its own
    height_mm: float | None = None  # above ``on``, perpendicular; None: fitted
    # (The file's key is ``above``: YAML reads a bare ``on`` as the boolean true.)
    # For planning only (the fit ignores them): about where it is, firmware frame, mm.
    z_mm: float | None = None  # its height (a surface of its own)
    region_mm: tuple[float, float, float, float] | None = None  # x0, y0, x1, y1 of its top (a block)


def _hole_count(value: Any) -> tuple[int, int]:
    """[nx, ny]: two whole numbers of at least one hole (``ValueError`` otherwise)."""
    nx, ny = (int(v) for v in value)
    if nx < 1 or ny < 1:
        raise ValueError("no holes")
    return nx, ny


@dataclass(frozen=True)
class TemplateLayout:
    """For planning: the template's holes and about where each placement's origin is."""

    pitch_mm: float = 8.0
    holes: tuple[int, int] = (12, 12)  # along its x and y
    placements: dict[str, tuple[str, tuple[float, float]]] = field(default_factory=dict)  # name: (surface, near)
    # A placement's own hole count where it differs (a large baseplate on the table, a small
    # template of the same holes on a block); the others have ``holes``.
    placement_holes: dict[str, tuple[int, int]] = field(default_factory=dict)
    # About how a placement's x axis is turned from the firmware's x (deg; 0 where not said): on a
    # large plate a few degrees move its far holes by centimetres.
    placement_yaw_deg: dict[str, float] = field(default_factory=dict)

    def holes_of(self, placement: str) -> tuple[int, int]:
        return self.placement_holes.get(placement, self.holes)


@dataclass(frozen=True)
class Setups:
    surfaces: dict[str, Surface] = field(default_factory=dict)
    seat_mm: float | None = None  # a seated tip above the template's surface; None: fitted
    template: TemplateLayout = field(default_factory=TemplateLayout)
    marker_height_mm: float | None = None  # a camera's marker above the tool point (views need it)

    @classmethod
    def load(cls, path: str | Path | None) -> Setups:
        if path is None:
            return cls()
        try:
            document = yaml.safe_load(Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError) as error:
            raise CalibrationError(f"cannot read the surfaces file {path}: {error}") from None
        return cls.from_dict(document, str(path))

    @classmethod
    def from_dict(cls, document: dict, source: str = "surfaces") -> Setups:
        if not isinstance(document, dict) or set(document) - {"surfaces", "template", "camera"}:
            raise CalibrationError(f"{source}: expected the keys surfaces, template and camera")
        if not isinstance(document.get("surfaces") or {}, dict) or not isinstance(document.get("template") or {}, dict):
            raise CalibrationError(f"{source}: surfaces and template are mappings (name: {{...}})")
        try:
            return cls._parse(document, source)
        except CalibrationError:  # a ValueError itself, with its own reason
            raise
        except (TypeError, ValueError, AttributeError):
            raise CalibrationError(f"{source}: a value is not what it should be (numbers in mm, names as text)") \
                from None

    @classmethod
    def _parse(cls, document: dict, source: str) -> Setups:
        surfaces = {}
        for name, spec in (document.get("surfaces") or {}).items():
            spec = spec or {}
            if not isinstance(spec, dict) or set(spec) - {"above", "height_mm", "z_mm", "region_mm"}:
                raise CalibrationError(f"{source}: surface {name}: expected above (the surface it lies on), height_mm, "
                                       "and for planning z_mm, region_mm")
            height = spec.get("height_mm")
            if height is not None and (isinstance(height, bool) or not isinstance(height, (int, float))
                                       or not np.isfinite(height)):
                raise CalibrationError(f"{source}: surface {name}: height_mm must be a number")
            if height is not None and spec.get("above") is None:
                raise CalibrationError(f"{source}: surface {name}: a height_mm needs the surface it is on (above:)")
            region = spec.get("region_mm")
            if region is not None and not (isinstance(region, list) and len(region) == 4):
                raise CalibrationError(f"{source}: surface {name}: region_mm is [x0, y0, x1, y1]")
            surfaces[str(name)] = Surface(None if spec.get("above") is None else str(spec["above"]),
                                          None if height is None else float(height),
                                          None if spec.get("z_mm") is None else float(spec["z_mm"]),
                                          None if region is None else
                                          (float(region[0]), float(region[1]), float(region[2]), float(region[3])))
        template = document.get("template") or {}
        if set(template) - {"seat_mm", "pitch_mm", "holes", "placements"}:
            raise CalibrationError(f"{source}: template: expected seat_mm, and for planning pitch_mm, holes, "
                                   "placements")
        seat = template.get("seat_mm")
        try:
            specs = dict(template.get("placements") or {})
            if any(set(p) - {"surface", "near_mm", "holes", "yaw_deg"} for p in specs.values()):
                raise ValueError("unknown key")
            placements = {str(n): (str(p["surface"]), (float(p["near_mm"][0]), float(p["near_mm"][1])))
                          for n, p in specs.items()}
            own = {str(n): _hole_count(p["holes"]) for n, p in specs.items() if "holes" in p}
            yaws = {str(n): float(p["yaw_deg"]) for n, p in specs.items() if "yaw_deg" in p}
            layout = TemplateLayout(float(template.get("pitch_mm", 8.0)), _hole_count(template.get("holes", (12, 12))),
                                    placements, own, yaws)
        except (KeyError, TypeError, ValueError, IndexError, AttributeError):
            raise CalibrationError(f"{source}: template: placements are {{name: {{surface: S, near_mm: [x, y], and "
                                   "optionally holes: [nx, ny], yaw_deg: a}}}}, holes [nx, ny] (two whole numbers), "
                                   "pitch_mm a number") from None
        camera = document.get("camera") or {}
        height = camera.get("marker_height_mm") if isinstance(camera, dict) else None
        if not isinstance(camera, dict) or set(camera) - {"marker_height_mm"} or (
                height is not None and (isinstance(height, bool) or not isinstance(height, (int, float))
                                        or not np.isfinite(height))):
            raise CalibrationError(f"{source}: camera: expected marker_height_mm, a number (mm)")
        setups = cls(surfaces, None if seat is None else float(seat), layout,
                     None if height is None else float(height))
        for name in surfaces:
            setups.root(name)  # refuses cycles and unknown parents
        return setups

    def surface(self, name: str) -> Surface:
        return self.surfaces.get(name, Surface())

    def root(self, name: str) -> str:
        seen = [name]
        while (parent := self.surface(seen[-1]).on) is not None:
            if parent in seen:
                raise CalibrationError(f"surfaces: {' on '.join(seen + [parent])} is a cycle")
            seen.append(parent)  # a parent the file does not name is an unknown plane of its own
        return seen[-1]

    def unknowns(self, data: PoseData) -> tuple[str, ...]:
        """The setup's unknowns that ``data`` brings, in a fixed order."""
        if not data.has_setups:
            return ()
        used = sorted({s for s in data.surface or () if s})
        chain = []
        name: str | None  # a used surface, then the one it stands on, and so down
        for name in used:  # every surface a used one stands on
            while name is not None and name not in chain:
                chain.append(name)
                name = self.surface(name).on
        names: list[str] = []
        for name in sorted(chain):
            spec = self.surface(name)
            if spec.on is None:
                names += [f"{name}_height_mm", f"{name}_slope_x_deg", f"{name}_slope_y_deg"]
            elif spec.height_mm is None:
                names.append(f"{name}_height_mm")
        templates = sorted({t for t, hole in zip(data.template or (), data.is_hole) if hole})
        for name in templates:
            names += [f"template_{name}_x_mm", f"template_{name}_y_mm", f"template_{name}_yaw_deg"]
        if templates and self.seat_mm is None:
            names.append(SEAT)
        if data.is_view.any():
            names += view_names(data)
        return tuple(names)

    # ---- the geometry of the setup ----
    def plane(self, name: str, values: dict[str, float]) -> tuple[np.ndarray, float]:
        """(tan sx, tan sy) and the height at x = y = 0 of a surface, from the unknowns' values."""
        spec = self.surface(name)
        if spec.on is None:
            slopes = np.tan(np.array([values[f"{name}_slope_x_deg"], values[f"{name}_slope_y_deg"]]) * DEG)
            return slopes, values[f"{name}_height_mm"]
        slopes, height = self.plane(spec.on, values)
        above = spec.height_mm if spec.height_mm is not None else values[f"{name}_height_mm"]
        return slopes, height + above * float(np.sqrt(1.0 + slopes @ slopes))

    def hole(self, surface: str, template: str, grid_mm: np.ndarray, values: dict[str, float]) -> np.ndarray:
        """(N, 3) the holes' points: on the surface's plane, the template turned by its yaw about
        the plane's normal, a seated tip ``seat`` along that normal."""
        slopes, height = self.plane(surface, values)
        x0, y0 = values[f"template_{template}_x_mm"], values[f"template_{template}_y_mm"]
        yaw = values[f"template_{template}_yaw_deg"] * DEG
        normal = np.array([-slopes[0], -slopes[1], 1.0]) / np.sqrt(1.0 + slopes @ slopes)
        heading = np.array([np.cos(yaw), np.sin(yaw), slopes[0] * np.cos(yaw) + slopes[1] * np.sin(yaw)])
        u = heading / np.linalg.norm(heading)
        v = np.cross(normal, u)
        origin = np.array([x0, y0, height + slopes[0] * x0 + slopes[1] * y0])
        seat = self.seat_mm if self.seat_mm is not None else values[SEAT]
        return origin + grid_mm[:, :1] * u + grid_mm[:, 1:2] * v + seat * normal


# What setups without an external frame cannot see, and what would show it.
UNSEEN = {
    "base_offset_deg": "the base's zero turn: a template placed where nobody measured turns with it; seat the tip "
                       "in holes at known angles about the base (a template fixed to the base plate), or use a tracker",
    "shoulder_height_mm": "the model's height: surfaces fitted with the arm move with it; touch a surface of known "
                          "height above the base's zero (the base plate's top) or use a tracker",
    "tool_down_mm": "the tool's drop trades with the heights; as shoulder_height_mm",
    "tool_forward_mm": "the tool's reach trades with the effector's offsets; holes spread in radius on a template "
                       "of known spacing show it",
    "left_offset_deg": "the left drive's zero turns the arm's plane like a tilt of every surface; contacts at many "
                       "heights (blocks of known height) show it",
    "right_offset_deg": "the right drive's zero; contacts at many heights and radii show it",
}


def unseen_lines(fixed: dict[str, str], held: dict[str, float]) -> list[str]:
    """For a tracker-free fit: which arm parameters the setups could not see (held fixed, or by the
    prior), and what would show each."""
    return [f"  {name} ({'held fixed' if name in fixed else 'held by the prior'}): {UNSEEN[name]}"
            for name in (*fixed, *held) if name in UNSEEN]


class SetupModel:
    """The residuals of a data set's contacts and holes, and their derivatives, for the model's tool points."""

    def __init__(self, setups: Setups, data: PoseData) -> None:
        self.setups = setups
        self.names = setups.unknowns(data)
        self.contacts = np.flatnonzero(data.is_contact)
        self.holes = np.flatnonzero(data.is_hole)
        self.views = np.flatnonzero(data.is_view)
        self.view_model = ViewModel(data, setups.marker_height_mm) if len(self.views) else None
        surface = data.surface or ("",) * len(data)
        template = data.template or ("",) * len(data)
        self.contact_groups = _groups([surface[i] for i in self.contacts])
        self.hole_groups = _groups([(surface[i], template[i]) for i in self.holes])
        placed: dict[str, str] = {}
        for surface_name, template_name in self.hole_groups:
            if placed.setdefault(template_name, surface_name) != surface_name:
                raise CalibrationError(f"template placement {template_name} lies on {placed[template_name]} and on "
                                       f"{surface_name}: a placement is on one surface (moved, it is a new one)")
        self.grid = data.grid_mm[self.holes] if data.grid_mm is not None and len(self.holes) else np.zeros((0, 2))

    def residuals(self, tool: np.ndarray, values: dict[str, float],
                  ahead: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For the setup poses' tool points (contacts, holes, then views, (M, 3), model frame): residuals
        (M, 3) and d residual / d tool point (M, 3, 3); ``ahead``: the effector's direction at the
        views (``camera_views``)."""
        n_contacts = len(self.contacts)
        out = np.zeros((len(tool), 3))
        d_tool = np.zeros((len(tool), 3, 3))
        for name, rows in self.contact_groups.items():
            slopes, height = self.setups.plane(name, values)
            p = tool[rows]
            out[rows, 2] = p[:, 2] - height - p[:, :2] @ slopes
            d_tool[rows, 2] = [-slopes[0], -slopes[1], 1.0]
        for (surface, template), rows in self.hole_groups.items():
            holes = self.setups.hole(surface, template, self.grid[rows], values)
            out[n_contacts + rows] = tool[n_contacts + rows] - holes
            d_tool[n_contacts + rows] = np.eye(3)
        if self.view_model is not None:
            first = n_contacts + len(self.holes)
            out[first:], d_tool[first:] = self.view_model.residuals(tool[first:], values, ahead)
        return out, d_tool

    def _known_height_above_root(self, name: str) -> float | None:
        """How far a surface is above its root when the file says so all the way down (None: unknown)."""
        total = 0.0
        while (spec := self.setups.surface(name)).on is not None:
            if spec.height_mm is None:
                return None
            total += spec.height_mm
            name = spec.on
        return total

    def d_unknowns(self, tool: np.ndarray, values: dict[str, float], ahead: np.ndarray | None = None) -> np.ndarray:
        """(M, 3, len(names)): d residual / d each setup unknown, by central differences."""
        out = np.zeros((len(tool), 3, len(self.names)))
        for k, name in enumerate(self.names):
            up, down = dict(values), dict(values)
            up[name] += DIFFERENCE_STEP
            down[name] -= DIFFERENCE_STEP
            out[:, :, k] = (self.residuals(tool, up, ahead)[0] - self.residuals(tool, down, ahead)[0]) \
                / (2 * DIFFERENCE_STEP)
        return out

    def initial_values(self, tool: np.ndarray) -> dict[str, float]:
        """The setup's unknowns that best fit the given model's tool points (least squares per surface
        and per placement): planes through the contacts, each placement by a 2D Procrustes."""
        values = {name: 0.0 for name in self.names}
        contacts = tool[:len(self.contacts)]
        holes = tool[len(self.contacts):len(self.contacts) + len(self.holes)]
        if self.view_model is not None:
            values.update(self.view_model.initial_values(tool[len(self.contacts) + len(self.holes):]))
        by_root: dict[str, list[np.ndarray]] = {}
        # Points on a surface of known height above its root count for the root, that height down;
        # on one of unknown height they say nothing of the root's plane.
        # Holes only for a plane no contact touched: they sit a seat above it, contacts a spring's travel below.
        for groups in ([(name, contacts[rows]) for name, rows in self.contact_groups.items()],
                       [(surface, holes[rows]) for (surface, _), rows in self.hole_groups.items()]):
            roots_seen = set(by_root)
            for name, points in groups:
                down = self._known_height_above_root(name)
                if down is not None and self.setups.root(name) not in roots_seen:
                    by_root.setdefault(self.setups.root(name), []).append(points - [0.0, 0.0, down])
        for root, parts in by_root.items():
            points = np.vstack(parts)
            if f"{root}_height_mm" not in values:
                continue
            if len(points) >= 3:
                design = np.column_stack([np.ones(len(points)), points[:, 0], points[:, 1]])
                (h, a, b), *_ = np.linalg.lstsq(design, points[:, 2], rcond=None)
            else:
                h, a, b = float(points[:, 2].mean()), 0.0, 0.0
            values[f"{root}_height_mm"] = float(h)
            values[f"{root}_slope_x_deg"] = float(np.arctan(a) / DEG)
            values[f"{root}_slope_y_deg"] = float(np.arctan(b) / DEG)
        for name, rows in self.contact_groups.items():  # a fitted height above another: the mean gap
            key = f"{name}_height_mm"
            if self.setups.surface(name).on is not None and key in values:
                values[key] = 0.0
                slopes, height = self.setups.plane(name, values)
                p = contacts[rows]
                values[key] = float(np.mean(p[:, 2] - height - p[:, :2] @ slopes) / np.sqrt(1.0 + slopes @ slopes))
        for (_, template), rows in self.hole_groups.items():
            grid, seen = self.grid[rows], holes[rows, :2]
            if len(rows) >= 2:
                gc, sc = grid.mean(axis=0), seen.mean(axis=0)
                cross = (grid - gc).T @ (seen - sc)
                yaw = float(np.arctan2(cross[0, 1] - cross[1, 0], cross[0, 0] + cross[1, 1]))
            else:
                gc, sc, yaw = grid[0], seen[0], 0.0
            turn = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
            origin = sc - turn @ gc
            values[f"template_{template}_x_mm"] = float(origin[0])
            values[f"template_{template}_y_mm"] = float(origin[1])
            values[f"template_{template}_yaw_deg"] = yaw / DEG
        if SEAT in values and len(self.holes):
            values[SEAT] = 0.0
            seated = self.residuals(tool, values)[0][len(self.contacts):len(self.contacts) + len(self.holes)]
            values[SEAT] = float(np.mean(seated[:, 2]))
        return values


def _groups(keys: list) -> dict:
    groups: dict = {}
    for row, key in enumerate(keys):
        groups.setdefault(key, []).append(row)
    return {key: np.array(rows) for key, rows in groups.items()}
