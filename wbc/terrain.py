"""Terrain: the ground the robot walks on, as planar patches over the floor.

A :class:`Terrain` is the floor ``z = 0`` plus a tuple of :class:`Surface`
patches. A patch is a rectangle ``[x0, x1] x [y0, y1]`` of the horizontal
plane carrying a plane surface ``z = height + slope_x (x - x0)``: a tread,
a box top or an incline rising along +x. Risers and box sides are not
surfaces: a point is on the surface *under* it (the highest patch whose
rectangle contains its horizontal position, or the floor), and a step's
edge is where two patches meet. That is what the plants' contacts, the
gaits' footholds and the views read (:meth:`Terrain.surface_at`,
:meth:`Terrain.heights`, :meth:`Terrain.normals`).

A :class:`Wall` is a vertical plane beside the ground (a solid slab
behind it): what a hand leans on. Only the plants' touch points meet walls
(:meth:`Terrain.wall_contact`); the feet meet the patches and the floor.

For contacts, each patch is also a solid: the box from the floor up to its
surface (:meth:`Surface.solid`, what the MuJoCo plant and the views draw),
so a riser or a box side is a vertical wall. :meth:`Terrain.contact` gives
a point's gap and contact normal against those solids: the surface under
it, or the wall it has just crossed when that is nearer than the surface
above it (a toe hitting a stair's front).

:class:`TerrainConfig` is the ``[terrain]`` table of a configuration file
and :func:`parse_terrain_spec` its command-line shortcut
(``flat``, ``stairs:RISE:TREAD:COUNT``, ``slope:DEGREES[:LENGTH]``).
Stairs and slopes go up along +x from ``start``, then (``down = true``)
down again after a landing. Lengths in [m], angles in [deg].
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .exceptions import InvalidConfig
from .schema import check_fields, parse, setting

__all__ = ["FLOOR", "KINDS", "BoxConfig", "Solid", "Surface", "Terrain",
           "TerrainConfig", "Wall", "contact_frames", "parse_terrain_spec"]

#: Terrain kinds of the ``[terrain]`` table.
KINDS = ("flat", "stairs", "slope", "boxes")
#: Half extent of the patches across the walking direction, in [m].
_HALF_WIDTH = 1.0
#: Thickness of the solid under an inclined patch, in [m].
SLOPE_SLAB = 0.1
#: Thickness of the solid under a flat patch at or below the floor, in [m].
_THIN_SLAB = 0.01


@dataclass(frozen=True)
class Solid:
    """A box whose top face is a patch's surface (world frame, [m]).

    Attributes:
        centre: Box centre, shape (3,).
        half_extents: Half sizes along the box's own axes, shape (3,).
        pitch: Rotation of the box about the world y axis, in [rad]
            (``-atan(slope_x)``: a patch rising along +x).
    """

    centre: np.ndarray
    half_extents: np.ndarray
    pitch: float

    @property
    def rotation(self) -> np.ndarray:
        """World rotation of the box (about y by :attr:`pitch`). (3, 3)."""
        c, s = math.cos(self.pitch), math.sin(self.pitch)
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class Surface:
    """A planar patch of terrain over a horizontal rectangle.

    Attributes:
        x_range: Rectangle's extent along x, in [m] (x0 < x1).
        y_range: Rectangle's extent along y, in [m] (y0 < y1).
        height: Surface height at ``x = x0``, in [m].
        slope_x: Surface rise per unit x (dz/dx, dimensionless); 0 for a
            flat patch.
        name: What the patch is (``tread 3``, ``box 1``, ``slope up``).
    """

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    height: float
    slope_x: float = 0.0
    name: str = ""

    @property
    def flat(self) -> bool:
        """Whether the patch is horizontal."""
        return self.slope_x == 0.0

    @property
    def normal(self) -> np.ndarray:
        """Unit upward normal of the surface. Shape (3,)."""
        n = np.array([-self.slope_x, 0.0, 1.0])
        return n / np.linalg.norm(n)

    @property
    def angle_deg(self) -> float:
        """Inclination of the surface about y, in [deg] (positive rising)."""
        return math.degrees(math.atan(self.slope_x))

    def z(self, x: npt.ArrayLike) -> np.ndarray:
        """Surface height above the abscissae ``x``, in [m]."""
        x = np.asarray(x, float)
        if self.slope_x == 0.0:  # also the floor, whose x0 is -inf
            return np.full(x.shape, self.height)
        return self.height + self.slope_x * (x - self.x_range[0])

    def solid(self) -> Solid:
        """The box under the surface, its top face the surface.

        From the floor up for a flat patch (a riser is its side), a slab
        of :data:`SLOPE_SLAB` under an incline.
        """
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        if self.flat:
            top = self.height
            bottom = 0.0 if top > 0.0 else top - _THIN_SLAB
            return Solid(np.array([(x0 + x1) / 2, (y0 + y1) / 2,
                                   (top + bottom) / 2]),
                         np.array([(x1 - x0) / 2, (y1 - y0) / 2,
                                   (top - bottom) / 2]), 0.0)
        theta = math.atan(self.slope_x)
        mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2,
                        float(self.z((x0 + x1) / 2))])
        return Solid(mid - self.normal * SLOPE_SLAB / 2,
                     np.array([(x1 - x0) / 2 / math.cos(theta),
                               (y1 - y0) / 2, SLOPE_SLAB / 2]), -theta)

    def contains(self, points_xy: npt.ArrayLike,
                 margin: float = 0.0) -> np.ndarray:
        """Which points lie over the rectangle shrunk by ``margin`` [m].

        Args:
            points_xy: Horizontal positions, in [m]. Shape (2,) or (N, 2).
            margin: Distance kept from every edge, in [m].

        Returns:
            Booleans, shape () or (N,).
        """
        p = np.asarray(points_xy, float)
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return ((p[..., 0] >= x0 + margin) & (p[..., 0] <= x1 - margin)
                & (p[..., 1] >= y0 + margin) & (p[..., 1] <= y1 - margin))


#: The floor, z = 0 everywhere (the surface under a point off every patch).
FLOOR = Surface((-math.inf, math.inf), (-math.inf, math.inf), 0.0,
                name="floor")


@dataclass(frozen=True)
class Wall:
    """A vertical plane standing on the floor, solid behind it.

    The face passes through ``(x, y)`` with the horizontal outward normal
    at ``yaw`` (``(cos yaw, sin yaw, 0)``); it spans ``width`` along the
    face (centred on ``(x, y)``) and ``height`` from the floor up, and the
    solid behind it is ``thickness`` deep. Feet do not meet walls (they
    are beside the ground, not under it): the plants' touch points (a
    hand) do.

    Attributes:
        x: A point of the face, in [m].
        y: A point of the face, in [m].
        yaw: Direction of the outward normal about z, in [rad].
        width: Extent along the face, in [m].
        height: Top of the face above the floor, in [m].
        thickness: Depth of the solid behind the face, in [m].
        name: What the wall is.
    """

    x: float
    y: float
    yaw: float
    width: float = 2.0
    height: float = 2.0
    thickness: float = 0.2
    name: str = "wall"

    def __post_init__(self) -> None:
        """Check the extents (finite, > 0) and the position (finite)."""
        extents = ("width", "height", "thickness")
        for key in ("x", "y", "yaw", *extents):
            value = getattr(self, key)
            if not math.isfinite(value) or (key in extents and value <= 0):
                raise InvalidConfig(
                    f"Wall '{self.name}': expected a finite {key}"
                    f"{' > 0' if key in extents else ''}, got {value}",
                    table="terrain.walls", key=key)

    @property
    def normal(self) -> np.ndarray:
        """Unit outward normal of the face, horizontal. Shape (3,)."""
        return np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0])

    @property
    def rotation(self) -> np.ndarray:
        """World rotation of the wall's box (its x the normal). (3, 3)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def solid(self) -> Solid:
        """The box behind the face (pitch 0; turn it by :attr:`rotation`)."""
        centre = (np.array([self.x, self.y, self.height / 2])
                  - self.normal * self.thickness / 2)
        return Solid(centre, np.array([self.thickness / 2, self.width / 2,
                                       self.height / 2]), 0.0)

    def contact(self, points: npt.ArrayLike
                ) -> tuple[np.ndarray, np.ndarray]:
        """Gap of points to the face along its normal, and the normal.

        Args:
            points: World positions, in [m]. Shape (N, 3).

        Returns:
            ``(gap, normal)``: signed distances in [m] (negative behind
            the face; ``inf`` for a point off the face's extent or past
            the solid's back), shape (N,); the normal, shape (N, 3).
        """
        p = np.atleast_2d(np.asarray(points, float))
        n = self.normal
        d = p[:, :2] - (self.x, self.y)
        gap = d @ n[:2]
        along = d @ (-n[1], n[0])
        on = ((np.abs(along) <= self.width / 2) & (p[:, 2] >= 0.0)
              & (p[:, 2] <= self.height) & (gap >= -self.thickness))
        return np.where(on, gap, np.inf), np.tile(n, (len(p), 1))


@dataclass(frozen=True)
class Terrain:
    """The floor ``z = 0`` and patches over it.

    Attributes:
        surfaces: The patches; where rectangles overlap, the highest
            surface is the one under a point.
        kind: How the terrain was described (one of :data:`KINDS`).
    """

    surfaces: tuple[Surface, ...] = ()
    kind: str = "flat"
    walls: tuple[Wall, ...] = ()

    @property
    def flat(self) -> bool:
        """Whether the ground under the feet is the bare floor.

        Walls stand beside it.
        """
        return not self.surfaces

    def wall_contact(self, points: npt.ArrayLike
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Gap and normal of points against the nearest wall face.

        Args:
            points: World positions, in [m]. Shape (N, 3).

        Returns:
            ``(gap, normal)`` of :meth:`Wall.contact` for the wall of the
            smallest gap (``inf`` and a zero normal with no wall there).
        """
        p = np.atleast_2d(np.asarray(points, float))
        gap = np.full(len(p), np.inf)
        normal = np.zeros((len(p), 3))
        for wall in self.walls:
            g, n = wall.contact(p)
            nearer = g < gap
            gap = np.where(nearer, g, gap)
            normal[nearer] = n[nearer]
        return gap, normal

    @functools.cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """Patch bounds (6, S) and normals of floor and patches (S + 1, 3).

        Bounds rows: ``x0, x1, y0, y1, height, slope_x``.
        """
        bounds = np.array([[*s.x_range, *s.y_range, s.height, s.slope_x]
                           for s in self.surfaces]).reshape(-1, 6).T
        normals = np.array([s.normal for s in (FLOOR, *self.surfaces)])
        return bounds, normals

    def _index(self, points_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index into ``(FLOOR,) + surfaces`` and height under each point.

        The highest patch containing the point (the first of equals), else
        the floor (index 0, height 0).
        """
        p = np.atleast_2d(np.asarray(points_xy, float))
        if not self.surfaces:
            return np.zeros(len(p), int), np.zeros(len(p))
        (x0, x1, y0, y1, h, g), _ = self._table
        x, y = p[:, :1], p[:, 1:2]
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        zs = np.where(inside, h + g * (x - x0), -np.inf)
        k = np.argmax(zs, axis=1)
        found = inside[np.arange(len(p)), k]
        best = np.where(found, k + 1, 0)
        z = np.where(found, zs[np.arange(len(p)), k], 0.0)
        return best, z

    def surface_at(self, point_xy: npt.ArrayLike) -> Surface:
        """The surface under a horizontal position [m] (shape (2,))."""
        k = int(self._index(np.asarray(point_xy, float)[:2])[0][0])
        return (FLOOR, *self.surfaces)[k]

    def height(self, point_xy: npt.ArrayLike) -> float:
        """Height of the surface under a horizontal position, in [m]."""
        return float(self._index(np.asarray(point_xy, float)[:2])[1][0])

    def heights(self, points_xy: npt.ArrayLike) -> np.ndarray:
        """Heights under horizontal positions [m], shape (N, 2) -> (N,)."""
        return self._index(np.asarray(points_xy, float)[..., :2])[1]

    def normals(self, points_xy: npt.ArrayLike) -> np.ndarray:
        """Unit upward normals under positions [m], (N, 2) -> (N, 3)."""
        idx, _ = self._index(np.asarray(points_xy, float)[..., :2])
        return self._table[1][idx]

    def contact(self, points: npt.ArrayLike
                ) -> tuple[np.ndarray, np.ndarray]:
        """Gap and contact normal of points against the terrain's solids.

        A point over a patch (or the floor) at or above its surface: the
        gap is its distance to the surface's plane along the surface's
        normal (``z - height`` on a flat patch), the normal the surface's.
        A point below the surface under it (inside that patch's solid) is
        pushed out through the nearer of the top face (depth ``height -
        z``) and the walls of the patch that rise above the terrain beyond
        them (depth: the horizontal distance to the wall, plus how far the
        point is below the terrain beyond): a toe that has just crossed a
        riser gets the riser's horizontal normal and a gap of minus its
        horizontal depth, not the whole rise; a point at the foot of the
        riser, below the lower surface too, is on that lower surface.

        Args:
            points: World positions, in [m]. Shape (N, 3).

        Returns:
            ``(gap, normal)``: signed gaps in [m], negative inside, shape
            (N,); unit outward normals, shape (N, 3).
        """
        p = np.atleast_2d(np.asarray(points, float))
        idx, h = self._index(p[:, :2])
        patches = (FLOOR, *self.surfaces)
        normal = self._table[1][idx]
        gap = (p[:, 2] - h) * normal[:, 2]
        inside = np.flatnonzero((gap < 0.0) & (idx > 0))
        if len(inside):
            # a wall can be nearer than the top only within the top's
            # depth of the patch's edges
            (x0, x1, y0, y1, _, _), _ = self._table
            k = idx[inside] - 1
            px, py = p[inside, 0], p[inside, 1]
            edge = np.min([px - x0[k], x1[k] - px, py - y0[k], y1[k] - py],
                          axis=0)
            inside = inside[edge < h[inside] - p[inside, 2]]
        for i in inside:
            s = patches[idx[i]]
            (x0, x1), (y0, y1) = s.x_range, s.y_range
            x, y, z = p[i]
            eps = 1e-9
            walls = ((x - x0, (-1.0, 0.0), (x0 - eps, y)),
                     (x1 - x, (1.0, 0.0), (x1 + eps, y)),
                     (y - y0, (0.0, -1.0), (x, y0 - eps)),
                     (y1 - y, (0.0, 1.0), (x, y1 + eps)))
            best = h[i] - z
            for depth, (nx, ny), beyond in walls:
                below = self.surface_at(beyond)
                h_below = float(below.z(beyond[0]))
                if h_below >= float(s.z(beyond[0])):
                    continue  # no wall: the terrain beyond is as high
                depth += max(h_below - z, 0.0)
                if depth < best:
                    best = depth
                    if z >= h_below:  # through the wall
                        gap[i] = -(depth)
                        normal[i] = (nx, ny, 0.0)
                    else:  # at the wall's foot: on the surface beyond
                        normal[i] = below.normal
                        gap[i] = (z - h_below) * below.normal[2]
        return gap, normal

    def patch_fits(self, corners_xy: npt.ArrayLike,
                   margin: float = 0.0) -> Surface | None:
        """The one surface that carries all ``corners_xy`` [m] (N, 2).

        A sole fits when all its corners lie on the same surface, at least
        ``margin`` [m] inside its rectangle: no sole across an edge.

        Returns:
            That surface, or None when the corners straddle an edge.
        """
        c = np.atleast_2d(np.asarray(corners_xy, float))
        idx, _ = self._index(c)
        if np.any(idx != idx[0]):
            return None
        s = (FLOOR, *self.surfaces)[int(idx[0])]
        if s is not FLOOR and not bool(np.all(s.contains(c, margin))):
            return None
        if s is FLOOR:
            near = [t for t in self.surfaces
                    if np.any(t.contains(c, -margin))]
            if near:
                return None
        return s

    def patches_fit(self, corners_xy: npt.ArrayLike,
                    margin: float = 0.0) -> np.ndarray:
        """:meth:`patch_fits` of many soles at once: whether each fits.

        Args:
            corners_xy: Each sole's corners, in [m]. Shape (K, N, 2).
            margin: Distance kept from the patch edges, in [m].

        Returns:
            Booleans, shape (K,): ``patch_fits(corners_xy[k], margin) is
            not None``, the same comparisons.
        """
        c = np.asarray(corners_xy, float)
        k, n = c.shape[:2]
        idx = self._index(c.reshape(-1, 2))[0].reshape(k, n)
        one = np.all(idx == idx[:, :1], axis=1)
        first = idx[:, 0]
        ok = one.copy()
        for j, surface in enumerate(self.surfaces, start=1):
            on = one & (first == j)
            if np.any(on):
                ok[on] = np.all(surface.contains(c[on], margin), axis=1)
        floor = one & (first == 0)
        if np.any(floor):
            near = np.zeros(int(floor.sum()), bool)
            for surface in self.surfaces:
                near |= np.any(surface.contains(c[floor], -margin), axis=1)
            ok[floor] = ~near
        return ok

    @classmethod
    def from_description(cls, description: dict[str, Any] | None
                         ) -> Terrain:
        """The terrain :meth:`describe` wrote (None: the flat floor)."""
        if not description:
            return cls()
        return cls(tuple(Surface(
            (float(s["x_range"][0]), float(s["x_range"][1])),
            (float(s["y_range"][0]), float(s["y_range"][1])),
            float(s["height"]), float(s.get("slope_x", 0.0)),
            str(s.get("name", ""))) for s in description["surfaces"]),
            str(description.get("kind", "flat")),
            tuple(Wall(**w) for w in description.get("walls", ())))

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (``run.json``): kind, patches, walls.

        The walls' key only when there are walls.
        """
        out: dict[str, Any] = {"kind": self.kind, "surfaces": [
            {"name": s.name, "x_range": list(s.x_range),
             "y_range": list(s.y_range), "height": s.height,
             "slope_x": s.slope_x} for s in self.surfaces]}
        if self.walls:
            out["walls"] = [
                {"x": w.x, "y": w.y, "yaw": w.yaw, "width": w.width,
                 "height": w.height, "thickness": w.thickness,
                 "name": w.name} for w in self.walls]
        return out


@dataclass(frozen=True)
class BoxConfig:
    """One box of ``[[terrain.boxes]]``: a flat top over a rectangle."""

    x: float = setting(0.0)
    y: float = setting(0.0)
    length: float = setting(0.3, gt=0.0)
    width: float = setting(0.3, gt=0.0)
    height: float = setting(0.05, gt=0.0)


@dataclass(frozen=True)
class TerrainConfig:
    """The ``[terrain]`` table: what the robot walks on.

    Attributes:
        kind: ``flat``, ``stairs``, ``slope`` or ``boxes``.
        start: Abscissa where the stairs or the slope begin, in [m].
        rise: Stair rise, in [m].
        tread: Stair tread (depth along x), in [m].
        count: Rises up (and down again when ``down``).
        angle: Slope inclination, in [deg].
        length: Horizontal run of the incline, in [m].
        landing: Length of the top landing, in [m].
        down: Whether the stairs or slope go down again after the landing.
        width: Extent of the stairs or slope across y (centred), in [m].
        boxes: The boxes of ``kind = "boxes"``.
    """

    kind: str = setting("flat", choices=KINDS)
    start: float = setting(0.5, ge=0.0)
    rise: float = setting(0.15, gt=0.0, le=0.5)
    tread: float = setting(0.30, gt=0.0)
    count: int = setting(6, ge=1, le=50)
    angle: float = setting(10.0, gt=-45.0, lt=45.0)
    length: float = setting(1.5, gt=0.0)
    landing: float = setting(0.9, gt=0.0)
    down: bool = setting(True)
    width: float = setting(2 * _HALF_WIDTH, gt=0.0)
    boxes: list[BoxConfig] = setting(default_factory=list)

    def __post_init__(self) -> None:
        """Check the fields as a parsed table (boxes may be tables)."""
        check_fields(self, source="TerrainConfig", table="terrain")

    def build(self) -> Terrain:
        """The terrain this table describes."""
        y = (-self.width / 2, self.width / 2)
        s: list[Surface] = []
        if self.kind == "stairs":
            x = self.start
            for k in range(1, self.count):
                s.append(Surface((x, x + self.tread), y, k * self.rise,
                                 name=f"tread {k}"))
                x += self.tread
            s.append(Surface((x, x + self.landing), y,
                             self.count * self.rise, name="landing"))
            x += self.landing
            if self.down:
                for k in range(self.count - 1, 0, -1):
                    s.append(Surface((x, x + self.tread), y, k * self.rise,
                                     name=f"tread {2 * self.count - k}"))
                    x += self.tread
        elif self.kind == "slope":
            g = math.tan(math.radians(self.angle))
            x, top = self.start, g * self.length
            s.append(Surface((x, x + self.length), y, 0.0, g,
                             name="slope up"))
            x += self.length
            s.append(Surface((x, x + self.landing), y, top, name="landing"))
            x += self.landing
            if self.down:
                s.append(Surface((x, x + self.length), y, top, -g,
                                 name="slope down"))
        elif self.kind == "boxes":
            for k, b in enumerate(self.boxes, start=1):
                s.append(Surface((b.x - b.length / 2, b.x + b.length / 2),
                                 (b.y - b.width / 2, b.y + b.width / 2),
                                 b.height, name=f"box {k}"))
        return Terrain(tuple(s), self.kind)

    @property
    def top(self) -> float:
        """Highest point of the terrain, in [m]."""
        t = self.build()
        if t.flat:
            return 0.0
        return max(max(float(x.z(x.x_range[0])), float(x.z(x.x_range[1])))
                   for x in t.surfaces)


def contact_frames(normals: npt.ArrayLike) -> np.ndarray:
    """Contact frames ``[t1, t2, n]`` (columns) of unit normals.

    ``t1`` is horizontal where the normal is not (along the incline for a
    slope); on flat ground the frame is the identity.

    Args:
        normals: Unit normals, shape (N, 3).

    Returns:
        Rotations, shape (N, 3, 3); column 2 is the normal.
    """
    n = np.atleast_2d(np.asarray(normals, float))
    nx, ny, nz = n[:, 0], n[:, 1], n[:, 2]
    zero = np.zeros(len(n))
    # t1 = e_y x n, or e_x x n for a normal near +-y
    side = np.abs(ny) >= 0.9
    t1 = np.where(side[:, None], np.stack([zero, -nz, ny], axis=1),
                  np.stack([nz, zero, -nx], axis=1))
    t1 /= np.sqrt(np.sum(t1 * t1, axis=1, keepdims=True))
    a, b, c = t1[:, 0], t1[:, 1], t1[:, 2]
    t2 = np.stack([ny * c - nz * b, nz * a - nx * c, nx * b - ny * a],
                  axis=1)
    return np.stack([t1, t2, n], axis=2)


_SPEC_FIELDS = {"flat": (), "stairs": ("rise", "tread", "count"),
                "slope": ("angle", "length")}


def parse_terrain_spec(text: str, *, source: str = "--terrain"
                       ) -> TerrainConfig:
    """The terrain of a command-line shortcut.

    ``flat``, ``stairs:RISE:TREAD:COUNT`` (e.g. ``stairs:0.15:0.30:6``) or
    ``slope:DEGREES[:LENGTH]`` (e.g. ``slope:10``).

    Raises:
        InvalidConfig: Unknown kind, wrong number of fields, or a value
            outside its range.
    """
    kind, *values = text.strip().split(":")
    if kind not in _SPEC_FIELDS:
        raise InvalidConfig(
            f"{source}: expected flat, stairs:RISE:TREAD:COUNT or "
            f"slope:DEGREES[:LENGTH], got {text!r}")
    names = _SPEC_FIELDS[kind]
    need = len(names) if kind != "slope" else 1
    if not need <= len(values) <= len(names):
        raise InvalidConfig(
            f"{source}: {kind} takes {':'.join(n.upper() for n in names)}"
            f"{' (LENGTH optional)' if kind == 'slope' else ''}, got {text!r}")
    table: dict[str, Any] = {"kind": kind}
    for name, value in zip(names, values):
        try:
            table[name] = int(value) if name == "count" else float(value)
        except ValueError:
            raise InvalidConfig(
                f"{source}: {name} of {text!r} must be a number, got "
                f"{value!r}") from None
    return parse(TerrainConfig, table, source=source, table="terrain")

