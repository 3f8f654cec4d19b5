"""Triangle soup with per-triangle materials and planar texture coordinates.

World frame of the synthetic scenes: z up, metres, floor at ``z = 0``.

Texture coordinates are planar per triangle: ``uv = ((p - origin) . axis_u, (p - origin) . axis_v)``
where the axes already include the texture's tiling scale; a decal (poster, photo) clamps ``uv`` to
``[0, 1)`` instead of wrapping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike


class Surface(IntEnum):
    """The class of surface a triangle belongs to (also the semantic map's values)."""

    NONE = 0
    FLOOR = 1
    CEILING = 2
    WALL = 3
    OBJECT = 4
    LIGHT = 5
    WINDOW = 6
    SKY = 7
    """The sky of a street (an emitter around the scene): no ground truth there."""


@dataclass(frozen=True)
class Material:
    """A diffuse (optionally glossy) surface, or an emitter."""

    texture: int  # index into the texture atlas
    tint: tuple[float, ...] = (1.0, 1.0, 1.0)  # linear multiplier of the texture
    tile: float = 1.0  # metres per texture repeat (ignored by decals)
    emission: tuple[float, ...] = (0.0, 0.0, 0.0)  # linear radiance
    gloss: float = 0.0  # probability of a mirror-like bounce
    decal: bool = False


@dataclass
class MeshBuilder:
    """Accumulates triangles; ``add_*`` methods return nothing and take a material index."""

    materials: list[Material] = field(default_factory=list)
    _tris: list[np.ndarray] = field(default_factory=list)
    _mat: list[np.ndarray] = field(default_factory=list)
    _surf: list[np.ndarray] = field(default_factory=list)
    _uv: list[np.ndarray] = field(default_factory=list)  # (T, 3, 3): origin, axis_u, axis_v

    def material(self, m: Material) -> int:
        self.materials.append(m)
        return len(self.materials) - 1

    def add_quad(
        self,
        corner: ArrayLike,
        edge_u: ArrayLike,
        edge_v: ArrayLike,
        material: int,
        surface: Surface = Surface.OBJECT,
    ) -> None:
        """The parallelogram ``corner + a edge_u + b edge_v``, ``a, b`` in ``[0, 1]``."""
        c = np.asarray(corner, dtype=np.float64)
        eu = np.asarray(edge_u, dtype=np.float64)
        ev = np.asarray(edge_v, dtype=np.float64)
        tris = np.stack(((c, c + eu, c + eu + ev), (c, c + eu + ev, c + ev)))
        m = self.materials[material]
        if m.decal:
            au, av = eu / (eu @ eu), ev / (ev @ ev)
        else:
            au = eu / (np.linalg.norm(eu) * m.tile)
            av = ev / (np.linalg.norm(ev) * m.tile)
        self._append(tris, material, surface, np.stack((c, au, av)))

    def add_box(
        self,
        center: ArrayLike,
        size: ArrayLike,
        material: int,
        yaw: float = 0.0,
        surface: Surface = Surface.OBJECT,
        skip_bottom: bool = False,
    ) -> None:
        """An upright box of ``size = (sx, sy, sz)`` about ``center``, turned by ``yaw`` about z."""
        cx, cy, cz = np.asarray(center, dtype=np.float64)
        hx, hy, hz = np.asarray(size, dtype=np.float64) / 2
        c, s = np.cos(yaw), np.sin(yaw)
        ex = np.array([c, s, 0.0]) * hx
        ey = np.array([-s, c, 0.0]) * hy
        ez = np.array([0.0, 0.0, hz])
        o = np.array([cx, cy, cz])
        faces = [
            (o - ex - ey + ez, 2 * ex, 2 * ey),  # top
            (o - ex - ey - ez, 2 * ex, 2 * ez),  # front (-y)
            (o - ex + ey - ez, 2 * ex, 2 * ez),  # back (+y)
            (o - ex - ey - ez, 2 * ey, 2 * ez),  # left (-x)
            (o + ex - ey - ez, 2 * ey, 2 * ez),  # right (+x)
        ]
        if not skip_bottom:
            faces.append((o - ex - ey - ez, 2 * ex, 2 * ey))
        for corner, eu, ev in faces:
            self.add_quad(corner, eu, ev, material, surface)

    def add_cylinder(
        self,
        base: ArrayLike,
        radius: float,
        height: float,
        material: int,
        segments: int = 16,
        top_radius: float | None = None,
        caps: bool = True,
        surface: Surface = Surface.OBJECT,
    ) -> None:
        """A vertical cylinder (a frustum with ``top_radius``) standing on ``base``."""
        b = np.asarray(base, dtype=np.float64)
        r1 = radius if top_radius is None else top_radius
        a = np.linspace(0, 2 * np.pi, segments + 1)
        ring = np.stack((np.cos(a), np.sin(a), np.zeros_like(a)), -1)
        lo = b + radius * ring
        hi = b + r1 * ring + np.array([0.0, 0.0, height])
        m = self.materials[material]
        circumference = 2 * np.pi * max(radius, r1)
        for i in range(segments):
            tris = np.stack(((lo[i], lo[i + 1], hi[i + 1]), (lo[i], hi[i + 1], hi[i])))
            tangent = lo[i + 1] - lo[i]
            tangent /= np.linalg.norm(tangent)
            au = tangent / m.tile if not m.decal else tangent / circumference
            av = np.array([0.0, 0.0, 1.0]) / (m.tile if not m.decal else height)
            origin = lo[i] - tangent * (i * circumference / segments)
            self._append(tris, material, surface, np.stack((origin, au, av)))
        if caps:
            for center, rim, rr in ((b, lo, radius), (b + np.array([0.0, 0.0, height]), hi, r1)):
                if rr <= 0:
                    continue
                tris = np.stack([(center, rim[i], rim[i + 1]) for i in range(segments)])
                uv = np.stack((center, np.array([1.0, 0, 0]) / m.tile, np.array([0, 1.0, 0]) / m.tile))
                self._append(tris, material, surface, uv)

    def add_sphere(
        self, center: ArrayLike, radius: float, material: int, segments: int = 16, surface=Surface.OBJECT
    ) -> None:
        """A UV sphere."""
        c = np.asarray(center, dtype=np.float64)
        rings = max(segments // 2, 4)
        th = np.linspace(0, np.pi, rings + 1)
        ph = np.linspace(0, 2 * np.pi, segments + 1)
        pts = c + radius * np.stack(
            (
                np.sin(th)[:, None] * np.cos(ph),
                np.sin(th)[:, None] * np.sin(ph),
                np.cos(th)[:, None] + 0 * ph,
            ),
            -1,
        )
        tris = []
        for i in range(rings):
            for j in range(segments):
                a, b, cc, d = pts[i, j], pts[i, j + 1], pts[i + 1, j + 1], pts[i + 1, j]
                if i > 0:
                    tris.append((a, b, cc))
                if i < rings - 1:
                    tris.append((a, cc, d))
        m = self.materials[material]
        uv = np.stack((c, np.array([1.0, 0, 0]) / m.tile, np.array([0, 0, 1.0]) / m.tile))
        self._append(np.asarray(tris), material, surface, uv)

    def _append(self, tris: np.ndarray, material: int, surface: Surface, uv: np.ndarray) -> None:
        n = len(tris)
        self._tris.append(np.asarray(tris, dtype=np.float64))
        self._mat.append(np.full(n, material, dtype=np.int32))
        self._surf.append(np.full(n, int(surface), dtype=np.uint8))
        self._uv.append(np.broadcast_to(uv, (n, 3, 3)))

    def build(self) -> TriangleMesh:
        tris = np.concatenate(self._tris)
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        area2 = np.linalg.norm(normals, axis=1)
        keep = area2 > 1e-12  # drop degenerate triangles (e.g. sphere poles)
        normals = normals[keep] / area2[keep, None]
        return TriangleMesh(
            triangles=tris[keep],
            normals=normals,
            areas=area2[keep] / 2,
            material=np.concatenate(self._mat)[keep],
            surface=np.concatenate(self._surf)[keep],
            uv=np.concatenate(self._uv)[keep],
            materials=list(self.materials),
        )


@dataclass(frozen=True)
class TriangleMesh:
    """The finished scene geometry (world frame)."""

    triangles: np.ndarray  # (T, 3, 3) float64
    normals: np.ndarray  # (T, 3) unit geometric normals (winding arbitrary)
    areas: np.ndarray  # (T,)
    material: np.ndarray  # (T,) int32
    surface: np.ndarray  # (T,) uint8 Surface values
    uv: np.ndarray  # (T, 3, 3): origin, axis_u, axis_v
    materials: list[Material]
