"""Random furnished rooms: the scene layout of a synthetic sample.

A room is rectangular or L-shaped (a union of axis-aligned rectangles in the floor plane), with
walls, floor, ceiling, skirting boards, doors, windows (emitters that glow with daylight), ceiling
lights, pictures and posters, and furniture: mostly against the walls and aligned with them, some
free-standing or turned, with objects on the tables and shelves and clutter on the floor.

Everything is drawn from one ``numpy.random.Generator``, so a scene is a pure function of its seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uprightnet.data.synthetic.floorplan import Room, Wall
from uprightnet.data.synthetic.furniture import FLOOR_ITEMS, Materials, Placement, decorate, place_clutter
from uprightnet.data.synthetic.mesh import Material, MeshBuilder, Surface, TriangleMesh
from uprightnet.data.synthetic.textures import TextureBank

EZ = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Scene:
    mesh: TriangleMesh
    room: Room
    params: dict


def _outline(rng: np.random.Generator) -> tuple[list[tuple[float, float, float, float]], list[np.ndarray]]:
    """Rectangles and the counter-clockwise outline of a rectangular or L-shaped room."""
    w, d = rng.uniform(2.8, 6.0), rng.uniform(2.8, 5.5)
    if rng.random() < 0.3:  # L-shape: cut a corner rectangle away
        a, b = rng.uniform(0.3, 0.55) * w, rng.uniform(0.3, 0.55) * d
        rects = [(0.0, 0.0, w, d - b), (0.0, d - b, w - a, d)]
        pts = [(0, 0), (w, 0), (w, d - b), (w - a, d - b), (w - a, d), (0, d)]
    else:
        rects = [(0.0, 0.0, w, d)]
        pts = [(0, 0), (w, 0), (w, d), (0, d)]
    return rects, [np.asarray(p, dtype=np.float64) for p in pts]


def _surface_material(rng: np.random.Generator, bank: TextureBank, kinds: list[str], tile: tuple) -> Material:
    kind = kinds[rng.integers(len(kinds))]
    tint = tuple(float(v) for v in rng.uniform(0.85, 1.1, 3))
    gloss = float(rng.uniform(0.05, 0.2)) if kind in ("tiles", "wood", "stone") else 0.0
    return Material(bank.pick(rng, kind), tint, float(rng.uniform(*tile)), gloss=gloss)


def generate_room(rng: np.random.Generator, bank: TextureBank) -> Scene:
    """One furnished room."""
    mb = MeshBuilder()
    rects, pts = _outline(rng)
    height = float(rng.uniform(2.4, 3.2))
    walls = [Wall(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    room = Room(rects, height, walls)
    mats = Materials.draw(rng, bank, mb)

    floor = mb.material(
        _surface_material(rng, bank, ["wood", "wood", "tiles", "carpet", "stone"], (0.8, 2.0))
    )
    ceiling = mb.material(Material(bank.pick(rng, "plaster"), tuple(rng.uniform(0.95, 1.05, 3)), 2.0))
    wall_kind = ["plaster", "plaster", "painted", "wallpaper", "brick"]
    wall_mat = mb.material(_surface_material(rng, bank, wall_kind, (0.8, 2.5)))
    accent = (
        mb.material(_surface_material(rng, bank, wall_kind, (0.8, 2.5))) if rng.random() < 0.3 else wall_mat
    )
    accent_wall = int(rng.integers(len(walls)))
    for x0, y0, x1, y1 in rects:
        mb.add_quad(
            np.array([x0, y0, 0.0]),
            np.array([x1 - x0, 0, 0]),
            np.array([0, y1 - y0, 0]),
            floor,
            Surface.FLOOR,
        )
        mb.add_quad(
            np.array([x0, y0, height]),
            np.array([x1 - x0, 0, 0]),
            np.array([0, y1 - y0, 0]),
            ceiling,
            Surface.CEILING,
        )
    for i, wall in enumerate(walls):
        m = accent if i == accent_wall else wall_mat
        mb.add_quad(wall.point(0), wall.point(wall.length) - wall.point(0), EZ * height, m, Surface.WALL)

    n_windows = _add_windows(rng, mb, room, mats)
    _add_doors(rng, mb, room, mats)
    n_lights = _add_ceiling_lights(rng, mb, room, mats, force=n_windows == 0)
    _add_furniture(rng, mb, room, mats)
    _add_wall_decor(rng, mb, room, mats, bank)
    _add_skirting(rng, mb, room, mats)
    if rng.random() < 0.4:
        _add_cornice(rng, mb, room, mats)
    params = {
        "room_shape": "L" if len(rects) > 1 else "rectangle",
        "room_size": [
            round(max(r[2] for r in rects), 3),
            round(max(r[3] for r in rects), 3),
            round(height, 3),
        ],
        "windows": n_windows,
        "ceiling_lights": n_lights,
        "pieces": len(room.footprints),
    }
    return Scene(mb.build(), room, params)


def _add_windows(rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials) -> int:
    count = 0
    for _ in range(int(rng.choice([0, 1, 1, 2, 2, 3]))):
        wall = room.walls[rng.integers(len(room.walls))]
        if wall.length < 1.5:
            continue
        width = rng.uniform(0.8, min(2.2, wall.length - 0.6))
        s0 = rng.uniform(0.2, wall.length - width - 0.2)
        if not wall.free(s0, s0 + width, low=False, high=True, margin=0.15):
            continue
        sill = rng.uniform(0.6, 1.0)
        top = min(room.height - 0.2, sill + rng.uniform(1.0, 1.6))
        wall.reserve(s0 - 0.1, s0 + width + 0.1, low=False, high=True)
        wall.reserve(s0, s0 + width, low=sill < 0.8, high=False)
        base, t, n = wall.point(s0), wall.tangent, wall.inward
        # daylight: a bright, slightly blue pane a few millimetres in front of the wall
        sky = np.array([0.75, 0.85, 1.0]) * rng.uniform(3.0, 9.0)
        pane = mb.material(Material(mats.flat, emission=tuple(sky)))
        mb.add_quad(base + n * 0.004 + EZ * sill, t * width, EZ * (top - sill), pane, Surface.WINDOW)
        frame, fw = mats.frame, 0.06
        centre = base + t * width / 2 + n * 0.03
        for z, size in ((sill, (width + 2 * fw, 0.06, fw)), (top, (width + 2 * fw, 0.06, fw))):
            mb.add_box(centre + EZ * z, size, frame, wall.yaw)
        for s in (-width / 2 - fw / 2, width / 2 + fw / 2):
            mb.add_box(centre + t * s + EZ * (sill + top) / 2, (fw, 0.06, top - sill), frame, wall.yaw)
        panes = int(rng.integers(1, 4))  # mullions
        for k in range(1, panes):
            mb.add_box(
                centre + t * (-width / 2 + k * width / panes) + EZ * (sill + top) / 2,
                (0.03, 0.04, top - sill),
                frame,
                wall.yaw,
            )
        if rng.random() < 0.5:
            mb.add_box(centre + EZ * (sill - 0.02) + n * 0.05, (width + 0.3, 0.2, 0.04), frame, wall.yaw)
        if rng.random() < 0.4:  # curtains on both sides
            cloth = mats.curtain
            for s in (-width / 2 - 0.15, width / 2 + 0.15):
                mb.add_box(
                    centre + t * s + n * 0.08 + EZ * (top + 0.15) / 2,
                    (0.35, 0.05, top + 0.15),
                    cloth,
                    wall.yaw,
                )
        count += 1
    return count


def _add_doors(rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials) -> None:
    for _ in range(int(rng.integers(1, 3))):
        wall = room.walls[rng.integers(len(room.walls))]
        width = rng.uniform(0.78, 0.95)
        if wall.length < width + 0.6:
            continue
        s0 = rng.uniform(0.25, wall.length - width - 0.25)
        if not wall.free(s0 - 0.1, s0 + width + 0.1, low=True, high=True):
            continue
        wall.reserve(s0 - 0.1, s0 + width + 0.1, low=True, high=True)
        wall.doors.append((s0 - 0.07, s0 + width + 0.07))
        h = rng.uniform(2.0, 2.12)
        t, n, yaw = wall.tangent, wall.inward, wall.yaw
        centre = wall.point(s0 + width / 2)
        mb.add_box(centre + n * 0.015 + EZ * h / 2, (width, 0.03, h), mats.door, yaw)
        for dz in (0.35, 0.62):  # inset panels
            mb.add_box(centre + n * 0.032 + EZ * h * dz, (width * 0.7, 0.006, h * 0.22), mats.door, yaw)
        side = 1 if rng.random() < 0.5 else -1
        mb.add_box(
            centre + t * side * (width / 2 - 0.08) + n * 0.06 + EZ * 1.0, (0.12, 0.03, 0.02), mats.metal, yaw
        )
        for s in (-width / 2 - 0.035, width / 2 + 0.035):
            mb.add_box(
                centre + t * s + n * 0.02 + EZ * (h + 0.07) / 2, (0.07, 0.04, h + 0.07), mats.frame, yaw
            )
        mb.add_box(centre + n * 0.02 + EZ * (h + 0.035), (width + 0.14, 0.04, 0.07), mats.frame, yaw)


def _add_ceiling_lights(
    rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials, force: bool
) -> int:
    count = int(rng.integers(1 if force else 0, 5))
    warm = rng.uniform(0.0, 1.0)
    color = np.array([1.0, 0.86 + 0.1 * (1 - warm), 0.68 + 0.3 * (1 - warm)])
    for _ in range(count):
        x, y = room.random_point(rng, 0.6)
        z = room.height
        power = rng.uniform(8.0, 25.0)
        glow = mb.material(Material(mats.flat, emission=tuple(color * power)))
        if rng.random() < 0.5:
            r = rng.uniform(0.12, 0.25)
            mb.add_cylinder(np.array([x, y, z - 0.04]), r, 0.035, mats.fixture, segments=20, caps=False)
            mb.add_cylinder(
                np.array([x, y, z - 0.041]),
                r * 0.92,
                0.0,
                glow,
                segments=20,
                caps=True,
                surface=Surface.LIGHT,
            )
        else:
            sx, sy = rng.uniform(0.3, 0.6, 2)
            mb.add_box(np.array([x, y, z - 0.02]), (sx + 0.04, sy + 0.04, 0.04), mats.fixture)
            mb.add_quad(
                np.array([x - sx / 2, y - sy / 2, z - 0.041]),
                np.array([sx, 0, 0]),
                np.array([0, sy, 0]),
                glow,
                Surface.LIGHT,
            )
    return count


def _add_furniture(rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials) -> None:
    names = list(FLOOR_ITEMS)
    weights = np.array([FLOOR_ITEMS[k].weight for k in names])
    attempts = int(rng.integers(20, 36))
    for _ in range(attempts):
        item = FLOOR_ITEMS[names[rng.choice(len(names), p=weights / weights.sum())]]
        width, depth = item.size(rng)
        if item.against_wall and rng.random() < 0.85:
            wall = room.walls[rng.integers(len(room.walls))]
            if wall.length < width + 0.2:
                continue
            s0 = rng.uniform(0.1, wall.length - width - 0.1)
            tall = item.tall
            if not wall.free(s0, s0 + width, low=True, high=tall):
                continue
            yaw = wall.yaw + (rng.normal(0, 0.05) if rng.random() < 0.15 else 0.0)
            origin = wall.point(s0 + width / 2) + wall.inward * 0.02
            placement = Placement(origin, yaw, width, depth)
            if room.try_take(placement.footprint(), gap=0.03):
                wall.reserve(s0, s0 + width, low=True, high=tall)
                item.build(rng, mb, mats, placement, room)
        else:
            x, y = room.random_point(rng, 0.5)
            aligned = rng.random() < 0.7
            yaw = float(rng.integers(4)) * np.pi / 2 if aligned else float(rng.uniform(0, 2 * np.pi))
            placement = Placement(np.array([x, y, 0.0]), yaw, width, depth, centred=True)
            if room.try_take(placement.footprint()):
                item.build(rng, mb, mats, placement, room)
    place_clutter(rng, mb, mats, room, int(rng.integers(1, 7)))


def _add_wall_decor(
    rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials, bank: TextureBank
) -> None:
    for _ in range(int(rng.integers(1, 7))):
        wall = room.walls[rng.integers(len(room.walls))]
        w = rng.uniform(0.3, 1.1)
        h = w * rng.uniform(0.6, 1.4)
        if wall.length < w + 0.4:
            continue
        s0 = rng.uniform(0.2, wall.length - w - 0.2)
        zc = rng.uniform(1.35, 1.75)
        if zc + h / 2 > room.height - 0.15 or not wall.free(s0, s0 + w, low=False, high=True):
            continue
        wall.reserve(s0, s0 + w, low=False, high=True)
        t, n, yaw = wall.tangent, wall.inward, wall.yaw
        if rng.random() < 0.25:  # a floating shelf with things on it
            shelf_depth = rng.uniform(0.18, 0.28)
            board = Placement(wall.point(s0 + w / 2), yaw, w, shelf_depth)
            board.box(mb, (0, shelf_depth / 2, zc - h / 2), (w, shelf_depth, 0.03), mats.wood)
            decorate(
                rng,
                mb,
                mats,
                board,
                (-w / 2, 0.0, w / 2, shelf_depth),
                zc - h / 2 + 0.015,
                int(rng.integers(1, 4)),
            )
            continue
        centre = wall.point(s0 + w / 2) + EZ * zc
        depth = rng.uniform(0.015, 0.04)
        mb.add_box(centre + n * depth / 2, (w, depth, h), mats.picture_frame, yaw)
        border = rng.uniform(0.02, 0.08) * w
        photo = mb.material(Material(bank.pick(rng, "poster"), tuple(rng.uniform(0.85, 1.05, 3)), decal=True))
        if rng.random() < 0.5:  # passe-partout
            mb.add_quad(
                centre - t * (w / 2 - 0.01) - EZ * (h / 2 - 0.01) + n * (depth + 0.001),
                t * (w - 0.02),
                EZ * (h - 0.02),
                mats.paper,
            )
        mb.add_quad(
            centre - t * (w / 2 - border) - EZ * (h / 2 - border) + n * (depth + 0.002),
            t * (w - 2 * border),
            EZ * (h - 2 * border),
            photo,
        )


def _add_skirting(rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials) -> None:
    h = rng.uniform(0.06, 0.13)
    for wall in room.walls:
        start = 0.0
        for a, b in [*sorted(wall.doors), (wall.length, wall.length)]:
            if a - start > 0.02:
                mid = (start + a) / 2
                mb.add_box(
                    wall.point(mid) + wall.inward * 0.008 + EZ * h / 2,
                    (a - start, 0.016, h),
                    mats.skirting,
                    wall.yaw,
                )
            start = b


def _add_cornice(rng: np.random.Generator, mb: MeshBuilder, room: Room, mats: Materials) -> None:
    """A moulding where the walls meet the ceiling."""
    h, d = rng.uniform(0.05, 0.12), rng.uniform(0.03, 0.08)
    for wall in room.walls:
        mb.add_box(
            wall.point(wall.length / 2) + wall.inward * d / 2 + EZ * (room.height - h / 2),
            (wall.length, d, h),
            mats.skirting if rng.random() < 0.5 else mats.paper,
            wall.yaw,
        )
