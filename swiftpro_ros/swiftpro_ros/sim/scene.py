"""The simulated arm's table and what lies on it, for calibration without a tracker: a table plane
that is not quite level, gauge blocks of stated height, a template with holes at known spacing
placed where nobody measured, and the suction cup's tip switch.

Physics, not the calibration's model: the tip switch closes after the cup's spring has given
``spring_travel_mm`` (so at the trigger the true tool point is that far below the surface), with a
repeatability of ``trigger_noise_mm``; a tip seated in a hole by hand sits ``seat_mm`` above the
template's surface, within ``seating_noise_mm`` of the hole's centre. The readings the arm reports
are its encoders' (their errors and 12-bit steps), of joints where the true mechanism (with its
unmodelled errors) puts the tool there.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swiftpro_ros.errors import LoopClosureError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import ENCODER_STEP_DEG
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.sim.unmodelled import NONE, UnmodelledErrors

DEG = np.pi / 180.0
BRACKET_STEP_MM = 10.0  # a probing descent is looked for this far around the surface, then as many again
MAX_BRACKET_STEPS = 5


@dataclass(frozen=True)
class Plane:
    """z = height + tan(slope_x) x + tan(slope_y) y, robot frame (mm, degrees)."""

    height_mm: float
    slope_x_deg: float = 0.0
    slope_y_deg: float = 0.0

    def z(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.height_mm + np.tan(self.slope_x_deg * DEG) * x + np.tan(self.slope_y_deg * DEG) * y

    def normal(self) -> np.ndarray:
        n = np.array([-np.tan(self.slope_x_deg * DEG), -np.tan(self.slope_y_deg * DEG), 1.0])
        return n / np.linalg.norm(n)

    def raised(self, height_mm: float) -> Plane:
        """The parallel plane ``height_mm`` above (perpendicular): a block's top on this plane."""
        return Plane(self.height_mm + height_mm / self.normal()[2], self.slope_x_deg, self.slope_y_deg)


@dataclass(frozen=True)
class Placement:
    """Where a template lies: its origin (mm) and its x axis's heading (deg) on a surface."""

    surface: str
    x_mm: float
    y_mm: float
    yaw_deg: float


@dataclass(frozen=True)
class Block:
    """A gauge block on the table: its height (mm) and where its top is (x, y of its centre and its
    size, mm)."""

    height_mm: float
    centre_mm: tuple[float, float]
    size_mm: tuple[float, float]

    def random_points(self, count: int, rng: np.random.Generator, margin_mm: float = 5.0) -> np.ndarray:
        half = np.array(self.size_mm) / 2 - margin_mm
        return np.array(self.centre_mm) + rng.uniform(-half, half, (count, 2))


@dataclass(frozen=True)
class Scene:
    table: Plane = Plane(-95.0, 0.15, -0.10)
    blocks: dict[str, Block] = field(default_factory=lambda: {  # gauge blocks on the table
        "block": Block(25.0, (215.0, 40.0), (120.0, 160.0))})
    pitch_mm: float = 8.0  # the template's hole spacing (a LEGO baseplate's)
    seat_mm: float = 0.8  # a seated tip above the template's surface
    spring_travel_mm: float = 1.2  # the cup gives this much before the tip switch closes
    trigger_noise_mm: float = 0.01  # the switch's repeatability, 1 sigma
    switch_hysteresis_mm: float = 0.2  # the spring must come back this far before the switch opens
    seating_noise_mm: float = 0.02  # a tip seated by hand: off the hole's centre, 1 sigma per axis
    # Templates have no thickness here (a seated tip sits ``seat_mm`` above the surface): a small one
    # on the table and on the block, and a 48 x 48 baseplate (384 mm) under the whole reach.
    placements: dict[str, Placement] = field(default_factory=lambda: {
        "on_table": Placement("table", 140.0, -150.0, 12.0),
        "on_block": Placement("block", 170.0, -20.0, 3.0),
        "baseplate": Placement("table", 60.0, -250.0, 20.0)})

    def surface(self, name: str) -> Plane:
        if name == "table":
            return self.table
        if name in self.blocks:
            return self.table.raised(self.blocks[name].height_mm)
        raise ValueError(f"the scene has no surface {name!r} (it has table, {', '.join(self.blocks)})")

    def surface_under(self, x: float, y: float) -> Plane:
        """The top a tip above (x, y) comes down on: a block's where one stands, else the table."""
        for block in self.blocks.values():
            if np.all(np.abs(np.array([x, y]) - block.centre_mm) <= np.array(block.size_mm) / 2):
                return self.table.raised(block.height_mm)
        return self.table

    def height_above_surface(self, point: np.ndarray) -> float:
        """How far the tool point is above the surface under it (negative: the cup is pressed in), mm."""
        return float(point[2] - self.surface_under(point[0], point[1]).z(np.array(point[0]), np.array(point[1])))

    def hole(self, template: str, grid_mm: np.ndarray) -> np.ndarray:
        """(N, 3) where a seated tip's point is for the holes at ``grid_mm`` (template coordinates)."""
        place = self.placements[template]
        plane = self.surface(place.surface)
        slopes = np.tan(np.array([plane.slope_x_deg, plane.slope_y_deg]) * DEG)
        yaw = place.yaw_deg * DEG
        normal = plane.normal()
        heading = np.array([np.cos(yaw), np.sin(yaw), slopes[0] * np.cos(yaw) + slopes[1] * np.sin(yaw)])
        u = heading / np.linalg.norm(heading)
        v = np.cross(normal, u)
        origin = np.array([place.x_mm, place.y_mm, float(plane.z(np.array(place.x_mm), np.array(place.y_mm)))])
        grid = np.atleast_2d(grid_mm)
        return origin + grid[:, :1] * u + grid[:, 1:2] * v + self.seat_mm * normal


def readings_of(joints_deg: np.ndarray, errors: UnmodelledErrors, phase_deg: np.ndarray | None = None) -> np.ndarray:
    """What the encoders report for joints (their error, 12-bit counts)."""
    reading = joints_deg + errors.encoder_error_deg(joints_deg) if errors.any else joints_deg
    phase = np.zeros(3) if phase_deg is None else phase_deg
    return np.round((reading - phase) / ENCODER_STEP_DEG) * ENCODER_STEP_DEG + phase


def true_tool(truth: Geometry, errors: UnmodelledErrors, joints_deg: np.ndarray) -> np.ndarray:
    if errors.any:
        return errors.tool_points(truth, joints_deg)
    from swiftpro_ros.kinematics import vector_loop

    return vector_loop.tool_point(truth, *np.atleast_2d(joints_deg).T)


def probed_joints(truth: Geometry, scene: Scene, surface: str, targets_xy: np.ndarray,
                  errors: UnmodelledErrors = NONE, seed: int = 0) -> np.ndarray:
    """(M, 3) the joints where a descent over each target (firmware frame x, y) closes the tip switch
    (M <= N: a target where the true linkage stops closing before the switch does is left out).

    The arm goes down the firmware's vertical line at the target; the steppers' angles are the
    firmware's IK of the commanded point, the joints lag them by the backlash of a descent, and the
    switch closes once the true tool point is ``spring_travel_mm`` (plus the switch's scatter) below
    the surface under it. Bisection on the commanded height: the true height falls monotonically.
    """
    rng = np.random.default_rng(seed)
    xy = np.atleast_2d(targets_xy).astype(float)
    plane = scene.surface(surface)
    depth = scene.spring_travel_mm + rng.normal(0.0, scene.trigger_noise_mm, len(xy))

    def joints_at(z: np.ndarray, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        x, y = xy[rows, 0], xy[rows, 1]
        angles = np.column_stack(firmware.ik(x, y, z))
        going = angles - np.column_stack(firmware.ik(x, y, z + 0.5))  # direction of a descent
        return angles + errors.backlash_lag_deg(going) if errors.any else angles

    def height(z: np.ndarray, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        """The true tool's height above the surface less the spring's travel."""
        tool = true_tool(truth, errors, joints_at(z, rows))
        return tool[:, 2] - plane.z(tool[:, 0], tool[:, 1]) + depth[rows]

    def gap(z: np.ndarray) -> np.ndarray:
        """``height``; NaN where the true linkage cannot close at that commanded height."""
        try:
            return height(z)
        except LoopClosureError:  # one pose's failure fails the batch: find which
            out = np.full(len(z), np.nan)
            for k in range(len(z)):
                try:
                    out[k] = height(z[k:k + 1], slice(k, k + 1))[0]
                except LoopClosureError:
                    pass
            return out

    # Within 10 mm of the surface first (farther down a target could be where the true linkage no
    # longer closes), then wider for the targets not bracketed: an arm far from its firmware model
    # touches 15 mm away from where that model says (measured on arms 3-4x off nominal), and the
    # firmware descends until the switch closes. A target where the linkage stops closing before the
    # switch does is no contact (the driver's probe refuses it): left out.
    surface_z = plane.z(xy[:, 0], xy[:, 1])
    low, high = surface_z - BRACKET_STEP_MM, surface_z + BRACKET_STEP_MM
    at_low, at_high = gap(low), gap(high)
    for _ in range(MAX_BRACKET_STEPS):
        short = at_low > 0  # the switch still open at the bottom of the bracket
        long = at_high <= 0  # already closed at its top
        if not short.any() and not long.any():
            break
        low, high = low - BRACKET_STEP_MM * short, high + BRACKET_STEP_MM * long
        at_low, at_high = gap(low), gap(high)
    touched = (at_low <= 0) & (at_high > 0)  # NaN compares False: those are left out
    if not touched.any():
        raise ValueError(f"the tip switch closes at none of these targets on the {surface}: the arm cannot reach it")
    xy, depth, low, high = xy[touched], depth[touched], low[touched], high[touched]
    for _ in range(56):  # 60 mm / 2^56: far below any step
        middle = 0.5 * (low + high)
        above = gap(middle) > 0
        low, high = np.where(above, low, middle), np.where(above, middle, high)
    return joints_at(0.5 * (low + high))


def seated_joints(truth: Geometry, scene: Scene, template: str, grid_mm: np.ndarray,
                  errors: UnmodelledErrors = NONE, seed: int = 0) -> np.ndarray:
    """(N, 3) the joints with the tip seated by hand in the holes at ``grid_mm`` (motors off: no
    backlash, the encoders read the joints): Newton on the true mechanism from the firmware's IK."""
    rng = np.random.default_rng(seed)
    goal = scene.hole(template, grid_mm) + rng.normal(0.0, scene.seating_noise_mm, (len(np.atleast_2d(grid_mm)), 3))
    joints = np.column_stack(firmware.ik(*goal.T))
    try:
        for _ in range(8):
            tool = true_tool(truth, errors, joints)
            jac = np.empty((len(joints), 3, 3))
            for k in range(3):
                step = np.zeros(3)
                step[k] = 1e-4
                jac[:, :, k] = (true_tool(truth, errors, joints + step)
                                - true_tool(truth, errors, joints - step)) / 2e-4
            joints = joints - np.linalg.solve(jac, (tool - goal)[:, :, None])[:, :, 0]
    except LoopClosureError:
        raise ValueError(f"the arm cannot reach a hole of {template} there: its linkage would not close") from None
    # As the simulated arm refuses a pose by hand outside the joints' limits (``move_by_hand``), and
    # ``swiftpro collect`` with it: a hole beyond them is no visit. The limits are the firmware's
    # (3.2.0 lib/Marlin/uArmParams.h LOWER_ARM_MAX_ANGLE 135.6, UPPER_ARM_MAX_ANGLE 119.9, checked in
    # Marlin_main.cpp), as ``firmware.joint_reach`` holds them.
    codes = firmware.joint_reach(*joints.T)
    if np.any(codes != firmware.Reach.OK):
        first = int(np.flatnonzero(codes != firmware.Reach.OK)[0])
        raise ValueError(f"the arm cannot be put in a hole of {template} there by hand: "
                         f"{firmware.describe(int(codes[first]))}")
    return joints


@dataclass(frozen=True)
class Visits:
    """What a tracker-free session records: per pose the encoders' readings and what the tip was at."""

    angles_deg: np.ndarray  # (N, 3) the readings
    surface: tuple[str, ...]  # the surface touched, or the one the template lies on
    grid_mm: np.ndarray  # (N, 2) the hole in its template (NaN for a contact)
    template: tuple[str, ...]  # the placement ("" for a contact)
    joints_deg: np.ndarray  # (N, 3) the true joints (the simulator's truth: no user has them)

    def __add__(self, other: Visits) -> Visits:
        return Visits(np.vstack([self.angles_deg, other.angles_deg]), self.surface + other.surface,
                      np.vstack([self.grid_mm, other.grid_mm]), self.template + other.template,
                      np.vstack([self.joints_deg, other.joints_deg]))


def table_targets(count: int, rng: np.random.Generator, radius_mm: tuple[float, float] = (150.0, 260.0),
                  heading_deg: tuple[float, float] = (-75.0, 75.0), avoid: tuple[Block, ...] = ()) -> np.ndarray:
    """(count, 2) points on the table over the arm's reach, none on a block."""
    out = np.zeros((0, 2))
    while len(out) < count:
        r = np.sqrt(rng.uniform(radius_mm[0] ** 2, radius_mm[1] ** 2, 2 * count))  # even over the area
        a = np.radians(rng.uniform(*heading_deg, 2 * count))
        xy = np.column_stack([r * np.cos(a), r * np.sin(a)])
        for block in avoid:
            inside = np.all(np.abs(xy - block.centre_mm) < np.array(block.size_mm) / 2 + 10.0, axis=1)
            xy = xy[~inside]
        out = np.vstack([out, xy])
    return out[:count]


def contact_visits(truth: Geometry, scene: Scene, surface: str, targets_xy: np.ndarray,
                   errors: UnmodelledErrors = NONE, seed: int = 0) -> Visits:
    joints = probed_joints(truth, scene, surface, targets_xy, errors, seed)
    n = len(joints)
    return Visits(readings_of(joints, errors), (surface,) * n, np.full((n, 2), np.nan), ("",) * n, joints)


def hole_visits(truth: Geometry, scene: Scene, template: str, grid_mm: np.ndarray,
                errors: UnmodelledErrors = NONE, seed: int = 0) -> Visits:
    joints = seated_joints(truth, scene, template, grid_mm, errors, seed)
    n = len(joints)
    return Visits(readings_of(joints, errors), (scene.placements[template].surface,) * n,
                  np.asarray(grid_mm, dtype=float), (template,) * n, joints)
