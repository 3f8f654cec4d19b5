"""The furniture catalogue: pieces built from boxes, cylinders and spheres, and small objects.

Each piece is built in its local frame: x along its width (along the wall for wall pieces), y into
the room (its depth), z up, with the origin at the back centre on the floor (or at the centre for
free-standing pieces). :class:`Placement` maps that frame into the room.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from uprightnet.data.synthetic.mesh import Material, MeshBuilder, Surface
from uprightnet.data.synthetic.textures import TextureBank

if TYPE_CHECKING:
    from uprightnet.data.synthetic.floorplan import Room


@dataclass
class Materials:
    """The room's palette: material indices in its :class:`MeshBuilder`."""

    flat: int  # texture index of plain white (for emitters)
    wood: int
    wood_dark: int
    fabric: int
    fabric2: int
    painted: int
    metal: int
    frame: int
    door: int
    skirting: int
    picture_frame: int
    paper: int
    curtain: int
    fixture: int
    cardboard: int
    leaf: int
    pot: int
    bedding: int
    screen: int
    colors: list[int]

    @staticmethod
    def draw(rng: np.random.Generator, bank: TextureBank, mb: MeshBuilder) -> Materials:
        def mat(kind: str, tile=(0.4, 1.2), tint=(0.85, 1.1), gloss=0.0) -> int:
            t = tuple(float(v) for v in rng.uniform(tint[0], tint[1], 3))
            return mb.material(Material(bank.pick(rng, kind), t, float(rng.uniform(*tile)), gloss=gloss))

        def color(rgb, spread=0.1) -> int:
            c = np.clip(np.asarray(rgb) * rng.uniform(1 - spread, 1 + spread, 3), 0, 1)
            return mb.material(Material(bank.kinds["flat"][0], tuple(float(v) for v in c)))

        white = (0.8, 0.8, 0.78)
        frame = color(white, 0.05) if rng.random() < 0.6 else mat("veneer")
        return Materials(
            flat=bank.kinds["flat"][0],
            wood=mat("veneer", gloss=0.05),
            wood_dark=mat("veneer", tint=(0.4, 0.7)),
            fabric=mat("fabric", (0.2, 0.6)),
            fabric2=mat("fabric", (0.2, 0.6)),
            painted=mat("painted") if rng.random() < 0.6 else color(white),
            metal=mat("metal", gloss=0.15),
            frame=frame,
            door=mat("veneer") if rng.random() < 0.4 else color(white, 0.05),
            skirting=frame if rng.random() < 0.7 else mat("veneer"),
            picture_frame=mat("veneer", tint=(0.3, 1.0)) if rng.random() < 0.6 else color((0.05, 0.05, 0.05)),
            paper=color((0.88, 0.87, 0.84), 0.03),
            curtain=mat("fabric", (0.3, 0.8), tint=(0.9, 1.3)),
            fixture=color((0.85, 0.85, 0.85), 0.02),
            cardboard=color((0.55, 0.40, 0.25), 0.1),
            leaf=color((0.12, 0.30, 0.08), 0.3),
            pot=color((0.55, 0.30, 0.20), 0.3),
            bedding=color((0.85, 0.85, 0.82), 0.1) if rng.random() < 0.5 else mat("fabric", (0.3, 0.7)),
            screen=color((0.02, 0.02, 0.025), 0.1),
            colors=[color(rng.uniform(0.05, 0.8, 3), 0.0) for _ in range(6)],
        )


@dataclass
class Placement:
    """Where a piece stands: ``origin`` (world, on the floor), ``yaw`` of its local x axis."""

    origin: np.ndarray
    yaw: float
    width: float
    depth: float
    centred: bool = False

    def to_world(self, local: np.ndarray) -> np.ndarray:
        x, y, z = local  # for wall pieces local y runs from the wall (0) into the room
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return self.origin + np.array([c * x - s * y, s * x + c * y, z])

    def box(self, mb: MeshBuilder, center, size, material: int, yaw: float = 0.0) -> None:
        mb.add_box(self.to_world(np.asarray(center, dtype=np.float64)), size, material, self.yaw + yaw)

    def cylinder(self, mb: MeshBuilder, base, radius, height, material, **kw) -> None:
        mb.add_cylinder(self.to_world(np.asarray(base, dtype=np.float64)), radius, height, material, **kw)

    def footprint(self) -> tuple[float, float, float, float]:
        y0, y1 = (-self.depth / 2, self.depth / 2) if self.centred else (0.0, self.depth)
        corners = np.array(
            [
                self.to_world(np.array([x, y, 0.0]))[:2]
                for x in (-self.width / 2, self.width / 2)
                for y in (y0, y1)
            ]
        )
        lo, hi = corners.min(0), corners.max(0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def y_range(self) -> tuple[float, float]:
        return (-self.depth / 2, self.depth / 2) if self.centred else (0.0, self.depth)


def _legs(p: Placement, mb: MeshBuilder, w: float, y0: float, y1: float, h: float, t: float, m: int) -> None:
    for x in (-w / 2 + t, w / 2 - t):
        for y in (y0 + t, y1 - t):
            p.box(mb, (x, y, h / 2), (t * 1.2, t * 1.2, h), m)


def decorate(
    rng: np.random.Generator,
    mb: MeshBuilder,
    mats: Materials,
    p: Placement,
    rect: tuple[float, float, float, float],
    z: float,
    count: int,
) -> None:
    """Put ``count`` small objects on the local rectangle ``rect = (x0, y0, x1, y1)`` at height ``z``."""
    x0, y0, x1, y1 = rect
    if x1 - x0 < 0.15 or y1 - y0 < 0.12:
        return
    for _ in range(count):
        x, y = rng.uniform(x0 + 0.06, x1 - 0.06), rng.uniform(y0 + 0.06, y1 - 0.06)
        kind = rng.integers(6)
        col = mats.colors[rng.integers(len(mats.colors))]
        if kind == 0:  # vase or can
            r, h = rng.uniform(0.03, 0.07), rng.uniform(0.08, 0.3)
            p.cylinder(mb, (x, y, z), r, h, col, segments=14, top_radius=r * rng.uniform(0.6, 1.2))
        elif kind == 1:  # box
            s = rng.uniform(0.05, 0.18, 3)
            p.box(
                mb,
                (x, y, z + s[2] / 2),
                s,
                col if rng.random() < 0.5 else mats.cardboard,
                float(rng.uniform(-0.5, 0.5)),
            )
        elif kind == 2:  # ball or bowl
            r = rng.uniform(0.03, 0.08)
            mb.add_sphere(p.to_world(np.array([x, y, z + r])), r, col, segments=14)
        elif kind == 3:  # stack of books
            for k in range(int(rng.integers(1, 5))):
                c = mats.colors[rng.integers(len(mats.colors))]
                p.box(mb, (x, y, z + 0.02 + 0.04 * k), (0.22, 0.16, 0.035), c, float(rng.normal(0, 0.1)))
        elif kind == 4:  # table lamp with a glowing shade
            glow = mb.material(
                Material(mats.flat, emission=tuple(np.array([1.0, 0.8, 0.55]) * rng.uniform(2, 5)))
            )
            p.cylinder(mb, (x, y, z), 0.06, 0.02, mats.metal, segments=12)
            p.cylinder(mb, (x, y, z), 0.012, 0.3, mats.metal, segments=8, caps=False)
            p.cylinder(
                mb,
                (x, y, z + 0.25),
                0.12,
                0.16,
                glow,
                segments=16,
                top_radius=0.07,
                caps=False,
                surface=Surface.LIGHT,
            )
        else:  # potted plant
            p.cylinder(mb, (x, y, z), 0.06, 0.1, mats.pot, segments=12, top_radius=0.075)
            mb.add_sphere(
                p.to_world(np.array([x, y, z + 0.18])), rng.uniform(0.07, 0.12), mats.leaf, segments=12
            )


@dataclass(frozen=True)
class Item:
    weight: float
    against_wall: bool
    tall: bool
    size: Callable[[np.random.Generator], tuple[float, float]]
    build: Callable[..., None]


def _sofa(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    y0, y1 = p.y_range()
    fab = mats.fabric if rng.random() < 0.6 else mats.fabric2
    _legs(p, mb, w, y0, y1, 0.1, 0.03, mats.wood_dark)
    p.box(mb, (0, (y0 + y1) / 2, 0.22), (w, d, 0.24), fab)
    n = int(rng.integers(2, 4))
    for k in range(n):
        p.box(
            mb,
            (-w / 2 + 0.18 + (k + 0.5) * (w - 0.36) / n, (y0 + y1) / 2 + 0.08, 0.39),
            ((w - 0.36) / n - 0.01, d - 0.3, 0.1),
            fab,
        )
    p.box(mb, (0, y0 + 0.11, 0.6), (w, 0.22, 0.5), fab)
    for x in (-w / 2 + 0.09, w / 2 - 0.09):
        p.box(mb, (x, (y0 + y1) / 2, 0.45), (0.18, d, 0.3), fab)
    if rng.random() < 0.6:
        p.box(
            mb,
            (rng.uniform(-w / 3, w / 3), y0 + 0.3, 0.55),
            (0.4, 0.12, 0.35),
            mats.colors[0],
            float(rng.normal(0, 0.2)),
        )


def _bed(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    y0, y1 = p.y_range()
    p.box(mb, (0, (y0 + y1) / 2, 0.17), (w, d, 0.3), mats.wood)
    p.box(mb, (0, (y0 + y1) / 2, 0.42), (w - 0.04, d - 0.04, 0.2), mats.bedding)
    p.box(mb, (0, y0 + d * 0.62, 0.53), (w + 0.02, d * 0.7, 0.04), mats.fabric)
    p.box(
        mb,
        (0, y0 + 0.03, 0.55),
        (w + 0.06, 0.06, rng.uniform(0.9, 1.2)),
        mats.wood if rng.random() < 0.5 else mats.fabric2,
    )
    for x in (-w / 4, w / 4) if w > 1.2 else (0,):
        p.box(mb, (x, y0 + 0.3, 0.58), (min(0.6, w / 2 - 0.08), 0.35, 0.12), mats.bedding)


def _shelf(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    h = min(rng.uniform(1.5, 2.1), room.height - 0.2)
    m = mats.wood if rng.random() < 0.6 else mats.painted
    t = 0.02
    for x in (-w / 2 + t / 2, w / 2 - t / 2):
        p.box(mb, (x, d / 2, h / 2), (t, d, h), m)
    p.box(mb, (0, 0.005, h / 2), (w, 0.01, h), m)
    n = int(rng.integers(3, 6))
    for k in range(n + 1):
        z = 0.05 + k * (h - 0.07) / n
        p.box(mb, (0, d / 2, z), (w - 2 * t, d, t), m)
        if k == n:
            break
        # books along the shelf
        x = -w / 2 + t + 0.02
        gap = (h - 0.07) / n - 0.04
        while x < w / 2 - 0.1 and rng.random() < 0.93:
            bw, bh = rng.uniform(0.015, 0.05), rng.uniform(0.5, 0.95) * gap
            if rng.random() < 0.15:
                x += rng.uniform(0.05, 0.25)
                continue
            col = mats.colors[rng.integers(len(mats.colors))]
            p.box(mb, (x + bw / 2, d * 0.45, z + t / 2 + bh / 2), (bw, d * 0.75, bh), col)
            x += bw + 0.002


def _cabinet(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    h = rng.uniform(0.55, 1.0)
    m = mats.wood if rng.random() < 0.5 else mats.painted
    lift = 0.1 if rng.random() < 0.5 else 0.0
    if lift:
        _legs(p, mb, w, 0, d, lift, 0.025, mats.wood_dark)
    p.box(mb, (0, d / 2, lift + (h - lift) / 2), (w, d, h - lift), m)
    doors = int(max(1, round(w / rng.uniform(0.35, 0.6))))
    rows = int(rng.integers(1, 4)) if rng.random() < 0.5 else 1
    for i in range(doors):
        for j in range(rows):
            cx = -w / 2 + (i + 0.5) * w / doors
            cz = lift + (j + 0.5) * (h - lift) / rows
            p.box(mb, (cx, d + 0.006, cz), (w / doors - 0.012, 0.012, (h - lift) / rows - 0.012), m)
            p.box(
                mb,
                (cx + (0 if rows > 1 else 0.3 * w / doors * (1 if i % 2 else -1)), d + 0.02, cz),
                (0.08, 0.015, 0.015),
                mats.metal,
            )
    decorate(rng, mb, mats, p, (-w / 2, 0.02, w / 2, d), h, int(rng.integers(0, 4)))


def _desk(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    h = rng.uniform(0.72, 0.78)
    m = mats.wood if rng.random() < 0.7 else mats.painted
    y0, y1 = p.y_range()
    _legs(p, mb, w, y0, y1, h - 0.03, 0.025, mats.metal if rng.random() < 0.5 else m)
    p.box(mb, (0, (y0 + y1) / 2, h - 0.015), (w, d, 0.03), m)
    decorate(rng, mb, mats, p, (-w / 2, y0, w / 2, y1), h, int(rng.integers(1, 5)))
    if rng.random() < 0.8 and not p.centred:
        _chair(rng, mb, mats, p, (rng.uniform(-w / 4, w / 4), d + 0.25), np.pi + rng.normal(0, 0.3))


def _chair(rng, mb, mats, p: Placement, at: tuple[float, float], facing: float) -> None:
    """A chair at local ``at`` whose back is on the side ``facing`` (local yaw) points away from."""
    sub = Placement(p.to_world(np.array([at[0], at[1], 0.0])), p.yaw + facing, 0.45, 0.45, centred=True)
    m = mats.wood if rng.random() < 0.6 else mats.painted
    seat = rng.uniform(0.43, 0.48)
    _legs(sub, mb, 0.42, -0.21, 0.21, seat, 0.02, m)
    sub.box(mb, (0, 0, seat + 0.02), (0.44, 0.44, 0.04), mats.fabric if rng.random() < 0.4 else m)
    sub.box(mb, (0, 0.2, seat + 0.25), (0.42, 0.03, 0.42), m)


def _table(rng, mb, mats, p: Placement, room: Room) -> None:
    _desk(rng, mb, mats, p, room)
    w, d = p.width, p.depth
    if p.centred and rng.random() < 0.5:  # rug under it
        p.box(mb, (0, 0, 0.004), (w + 1.0, d + 1.0, 0.008), mats.fabric2)
    if p.centred:
        for side in range(int(rng.integers(0, 5))):
            if side % 2 == 0:
                _chair(
                    rng,
                    mb,
                    mats,
                    p,
                    (rng.uniform(-w / 4, w / 4), (d / 2 + 0.25) * (1 if side == 0 else -1)),
                    (0.0 if side == 0 else np.pi) + rng.normal(0, 0.2),
                )
            else:
                _chair(
                    rng,
                    mb,
                    mats,
                    p,
                    ((w / 2 + 0.25) * (1 if side == 1 else -1), 0.0),
                    (-np.pi / 2 if side == 1 else np.pi / 2) + rng.normal(0, 0.2),
                )


def _coffee_table(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    h = rng.uniform(0.35, 0.48)
    if rng.random() < 0.6:
        p.box(mb, (0, 0, 0.004), (w + rng.uniform(0.6, 1.4), d + rng.uniform(0.6, 1.2), 0.008), mats.fabric2)
    _legs(p, mb, w, -d / 2, d / 2, h, 0.03, mats.wood_dark)
    p.box(mb, (0, 0, h), (w, d, 0.04), mats.wood)
    decorate(rng, mb, mats, p, (-w / 2, -d / 2, w / 2, d / 2), h + 0.02, int(rng.integers(0, 4)))


def _tv(rng, mb, mats, p: Placement, room: Room) -> None:
    _cabinet(rng, mb, mats, p, room)
    w = p.width
    tw = min(w * 0.9, rng.uniform(0.9, 1.5))
    h0 = 1.0
    p.box(mb, (0, 0.06, h0 + tw * 0.28), (tw, 0.05, tw * 0.56), mats.screen)


def _wardrobe(rng, mb, mats, p: Placement, room: Room) -> None:
    w, d = p.width, p.depth
    h = min(rng.uniform(1.8, 2.2), room.height - 0.1)
    m = mats.wood if rng.random() < 0.5 else mats.painted
    p.box(mb, (0, d / 2, h / 2), (w, d, h), m)
    doors = int(rng.integers(2, 4))
    for i in range(doors):
        cx = -w / 2 + (i + 0.5) * w / doors
        p.box(mb, (cx, d + 0.006, h / 2), (w / doors - 0.01, 0.012, h - 0.02), m)
        p.box(
            mb,
            (cx + (w / doors / 2 - 0.05) * (1 if i % 2 == 0 else -1), d + 0.02, h * 0.5),
            (0.015, 0.015, 0.25),
            mats.metal,
        )


def _armchair(rng, mb, mats, p: Placement, room: Room) -> None:
    sub = Placement(p.origin, p.yaw, p.width, p.depth, p.centred)
    _sofa(rng, mb, mats, sub, room)


def _floor_lamp(rng, mb, mats, p: Placement, room: Room) -> None:
    y = (p.y_range()[0] + p.y_range()[1]) / 2
    h = rng.uniform(1.3, 1.7)
    glow = mb.material(Material(mats.flat, emission=tuple(np.array([1.0, 0.82, 0.6]) * rng.uniform(2, 6))))
    p.cylinder(mb, (0, y, 0), 0.15, 0.03, mats.metal, segments=16)
    p.cylinder(mb, (0, y, 0.03), 0.015, h, mats.metal, segments=8, caps=False)
    p.cylinder(
        mb,
        (0, y, h - 0.1),
        rng.uniform(0.18, 0.25),
        0.3,
        glow,
        segments=18,
        top_radius=0.12,
        caps=False,
        surface=Surface.LIGHT,
    )


def _plant(rng, mb, mats, p: Placement, room: Room) -> None:
    y = (p.y_range()[0] + p.y_range()[1]) / 2
    r = rng.uniform(0.12, 0.22)
    h = rng.uniform(0.25, 0.5)
    p.cylinder(mb, (0, y, 0), r, h, mats.pot, segments=16, top_radius=r * 1.2)
    for _ in range(int(rng.integers(2, 5))):
        off = rng.normal(0, r * 0.6, 2)
        mb.add_sphere(
            p.to_world(np.array([off[0], y + off[1], h + rng.uniform(0.1, 0.6)])),
            rng.uniform(0.12, 0.25),
            mats.leaf,
            segments=12,
        )


def _side_table(rng, mb, mats, p: Placement, room: Room) -> None:
    y = (p.y_range()[0] + p.y_range()[1]) / 2
    h = rng.uniform(0.45, 0.65)
    if rng.random() < 0.5:
        p.cylinder(mb, (0, y, 0), p.width / 2, h, mats.wood, segments=20)
    else:
        _legs(p, mb, p.width, *p.y_range(), h, 0.025, mats.wood)
        p.box(mb, (0, y, h - 0.015), (p.width, p.depth, 0.03), mats.wood)
    decorate(
        rng,
        mb,
        mats,
        p,
        (-p.width / 3, y - p.depth / 3, p.width / 3, y + p.depth / 3),
        h,
        int(rng.integers(0, 3)),
    )


def _u(lo, hi):
    return lambda rng: (float(rng.uniform(*lo)), float(rng.uniform(*hi)))


FLOOR_ITEMS: dict[str, Item] = {
    "sofa": Item(2.0, True, False, _u((1.5, 2.4), (0.85, 1.0)), _sofa),
    "bed": Item(1.2, True, False, _u((0.9, 1.8), (1.95, 2.1)), _bed),
    "shelf": Item(1.5, True, True, _u((0.6, 1.4), (0.28, 0.4)), _shelf),
    "cabinet": Item(2.0, True, False, _u((0.6, 1.8), (0.4, 0.55)), _cabinet),
    "desk": Item(1.3, True, False, _u((0.9, 1.6), (0.55, 0.8)), _desk),
    "tv": Item(0.8, True, True, _u((1.2, 1.8), (0.4, 0.5)), _tv),
    "wardrobe": Item(0.7, True, True, _u((0.9, 2.0), (0.55, 0.62)), _wardrobe),
    "table": Item(1.2, False, False, _u((0.8, 1.8), (0.7, 1.0)), _table),
    "coffee_table": Item(1.0, False, False, _u((0.7, 1.2), (0.45, 0.7)), _coffee_table),
    "armchair": Item(0.8, False, False, _u((0.75, 0.95), (0.75, 0.9)), _armchair),
    "floor_lamp": Item(0.6, False, False, _u((0.35, 0.4), (0.35, 0.4)), _floor_lamp),
    "plant": Item(0.8, True, False, _u((0.35, 0.5), (0.35, 0.5)), _plant),
    "side_table": Item(0.7, False, False, _u((0.4, 0.6), (0.4, 0.6)), _side_table),
}


def place_clutter(rng: np.random.Generator, mb: MeshBuilder, mats: Materials, room: Room, count: int) -> None:
    """Boxes, balls and bins on the floor, wherever there is room."""
    for _ in range(count):
        x, y = room.random_point(rng, 0.3)
        s = rng.uniform(0.15, 0.5)
        if not room.try_take((x - s / 2, y - s / 2, x + s / 2, y + s / 2)):
            continue
        kind = rng.integers(3)
        col = mats.colors[rng.integers(len(mats.colors))]
        if kind == 0:
            h = rng.uniform(0.1, 0.5)
            mb.add_box(
                np.array([x, y, h / 2]),
                (s * 0.9, s * rng.uniform(0.5, 0.9), h),
                mats.cardboard,
                float(rng.uniform(0, np.pi)),
            )
        elif kind == 1:
            mb.add_sphere(np.array([x, y, s * 0.4]), s * 0.4, col, segments=16)
        else:
            mb.add_cylinder(np.array([x, y, 0.0]), s * 0.4, rng.uniform(0.2, 0.5), col, segments=16)
