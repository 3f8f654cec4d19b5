"""Random streets: the outdoor scene layout of a synthetic sample (``SynthConfig.scene="streets"``).

A straight street along the world x axis: a road with lane markings between two raised
sidewalks, lined on both sides by a row of buildings of random widths, depths, heights and
setbacks, some gaps (alleys) between them, and, at either end, a building across the street or
an open view to the horizon. Facades (brick, plaster, paint, stone) carry a grid of windows
(glossy glass that reflects the sky), sills, floor ledges and cornices; ground floors have shop
windows, awnings and doors. Lamp posts, parked cars, trees and bollards stand along the curbs.
The sky is an emitting box around everything (its surface class ``SKY``: no ground truth there)
and the sun a small, bright emitter far away.

Everything is drawn from one ``numpy.random.Generator``, so a street is a pure function of its
seed, as a room is (:mod:`uprightnet.data.synthetic.rooms`). World frame z up, metres, road at
``z = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uprightnet.data.synthetic.camera import Camera, camera_rotation, intrinsics
from uprightnet.data.synthetic.config import CameraConfig
from uprightnet.data.synthetic.mesh import Material, MeshBuilder, Surface, TriangleMesh
from uprightnet.data.synthetic.render import RayScene
from uprightnet.data.synthetic.textures import TextureBank

SKY_HALF_SIZE = 600.0
"""Half the side of the sky box, metres (the ground reaches its walls)."""

MIN_VIEW_DISTANCE_M = 6.0
"""A street camera's view must reach this far (see :func:`sample_street_camera`)."""

FACADE_KINDS = ("brick", "brick", "plaster", "painted", "stone")


@dataclass(frozen=True)
class Street:
    """The street's plan: where a camera may stand and what it may look at."""

    half_length: float  # the buildings run from x = -half_length to +half_length
    road: float  # road width; the road spans |y| <= road / 2
    walk: float  # sidewalk width on each side
    kerb: float  # sidewalk height

    @property
    def front(self) -> float:
        """``|y|`` of the building line (the sidewalks' outer edge)."""
        return self.road / 2 + self.walk


@dataclass(frozen=True)
class StreetScene:
    mesh: TriangleMesh
    street: Street
    params: dict


def _material(
    rng: np.random.Generator,
    bank: TextureBank,
    kind: str,
    tile: tuple[float, float],
    tint=(0.8, 1.1),
    gloss=0.0,
) -> Material:
    t = tuple(float(v) for v in rng.uniform(tint[0], tint[1], 3))
    return Material(bank.pick(rng, kind), t, float(rng.uniform(*tile)), gloss=gloss)


def _flat(bank: TextureBank, rgb, gloss: float = 0.0, emission=(0.0, 0.0, 0.0)) -> Material:
    return Material(
        bank.kinds["flat"][0], tuple(float(v) for v in rgb), 1.0, tuple(float(v) for v in emission), gloss
    )


def generate_street(rng: np.random.Generator, bank: TextureBank) -> StreetScene:
    """One street with its buildings, street furniture, sky and sun."""
    mb = MeshBuilder()
    street = Street(
        half_length=float(rng.uniform(70, 140)),
        road=float(rng.uniform(6.0, 16.0)),
        walk=float(rng.uniform(1.8, 5.0)),
        kerb=float(rng.uniform(0.1, 0.18)),
    )
    L, S = street.half_length, SKY_HALF_SIZE
    grey = float(rng.uniform(0.22, 0.4))
    asphalt = mb.material(
        Material(bank.pick(rng, "stone"), (grey, grey, grey * 1.02), float(rng.uniform(1.5, 4.0)))
    )
    paving = mb.material(_material(rng, bank, rng.choice(["tiles", "stone"]), (0.8, 2.5), tint=(0.7, 1.0)))
    grass = mb.material(_flat(bank, rng.uniform(0.12, 0.3, 3) * np.array([0.8, 1.2, 0.6])))
    paint = mb.material(_flat(bank, rng.uniform(0.75, 0.9) * np.array([1.0, 1.0, rng.uniform(0.6, 1.0)])))
    # the ground: the road's material under everything, the verge beyond the buildings
    mb.add_quad(
        [-S, -S, 0.0], [2 * S, 0, 0], [0, 2 * S, 0], grass if rng.random() < 0.5 else asphalt, Surface.FLOOR
    )
    mb.add_quad([-S, -street.road / 2, 0.002], [2 * S, 0, 0], [0, street.road, 0], asphalt, Surface.FLOOR)
    for side in (-1, 1):
        y0 = street.road / 2 if side > 0 else -street.front
        mb.add_box(
            [0.0, y0 + street.walk / 2, street.kerb / 2],
            [2 * L + 40, street.walk, street.kerb],
            paving,
            surface=Surface.FLOOR,
        )
    _add_markings(rng, mb, street, paint)
    facades = [mb.material(_material(rng, bank, str(rng.choice(FACADE_KINDS)), (0.8, 2.5))) for _ in range(4)]
    glass = mb.material(_flat(bank, rng.uniform(0.03, 0.12, 3), gloss=float(rng.uniform(0.3, 0.7))))
    trim = mb.material(_flat(bank, rng.uniform(0.6, 0.9, 3)))
    dark = mb.material(_flat(bank, rng.uniform(0.05, 0.2, 3)))
    buildings = 0
    for side in (-1, 1):
        buildings += _add_row(rng, mb, street, side, facades, glass, trim, dark, bank)
    ends = 0
    for end in (-1, 1):
        if rng.random() < 0.5:  # a building across the street's end, else the horizon
            _add_end(rng, mb, street, end, facades, glass, trim)
            ends += 1
    metal = mb.material(_material(rng, bank, "metal", (0.5, 1.0)))
    _add_furniture(rng, mb, street, metal, bank)
    sky_color, sun_elevation = _add_sky(rng, mb, bank)
    params = {
        "scene": "street",
        "street_length": round(2 * L, 2),
        "road_width": round(street.road, 2),
        "sidewalk_width": round(street.walk, 2),
        "buildings": buildings,
        "street_ends_closed": ends,
        "sun_elevation_deg": round(sun_elevation, 1),
        "sky": sky_color,
    }
    return StreetScene(mb.build(), street, params)


def _add_markings(rng: np.random.Generator, mb: MeshBuilder, street: Street, paint: int) -> None:
    """Dashed centre line and, sometimes, solid edge lines (thin quads just above the road)."""
    L, z = street.half_length + 20, 0.004
    w = float(rng.uniform(0.1, 0.18))
    dash, gap = float(rng.uniform(2.0, 4.0)), float(rng.uniform(3.0, 8.0))
    x = -L + float(rng.uniform(0, dash + gap))
    while x < L:
        mb.add_quad([x, -w / 2, z], [dash, 0, 0], [0, w, 0], paint, Surface.FLOOR)
        x += dash + gap
    if rng.random() < 0.5:
        for side in (-1, 1):
            y = side * (street.road / 2 - 0.4)
            mb.add_quad([-L, y - w / 2, z], [2 * L, 0, 0], [0, w, 0], paint, Surface.FLOOR)


def _facade(
    rng: np.random.Generator,
    mb: MeshBuilder,
    origin: np.ndarray,
    along: np.ndarray,
    out: np.ndarray,
    width: float,
    height: float,
    glass: int,
    trim: int,
    dark: int | None,
) -> None:
    """Windows, sills, ledges and a cornice on the facade ``origin + a along + z ez`` (``a`` in
    ``[0, width]``), whose outward normal is ``out``; with ``dark``, a ground floor of shop
    windows or doors."""
    ez = np.array([0.0, 0.0, 1.0])
    storey = float(rng.uniform(2.8, 3.8))
    floors = max(1, int(height / storey))
    pitch = float(rng.uniform(2.0, 4.0))
    cols = max(1, int((width - 0.8) / pitch))
    margin = (width - cols * pitch) / 2
    win_w = float(rng.uniform(0.35, 0.7)) * pitch
    win_h = float(rng.uniform(0.4, 0.65)) * storey
    sill = float(rng.uniform(0.25, 0.4)) * (storey - win_h) + 0.3
    shop = dark is not None and rng.random() < 0.55
    ledges = rng.random() < 0.4
    sills = rng.random() < 0.6
    for f in range(floors):
        z0 = f * storey
        if f == 0 and shop:
            assert dark is not None
            h = min(storey * 0.8, float(rng.uniform(2.2, 3.0)))
            mb.add_quad(
                origin + along * 0.4 + out * 0.03 + ez * 0.3,
                along * (width - 0.8),
                ez * (h - 0.3),
                glass,
                Surface.WINDOW,
            )
            if rng.random() < 0.4:  # an awning over the shop window
                depth = float(rng.uniform(0.8, 1.6))
                centre = origin + along * width / 2 + out * depth / 2 + ez * (h + 0.25)
                mb.add_box(centre, [width - 0.6, depth, 0.12], dark, yaw=math.atan2(along[1], along[0]))
            continue
        for c in range(cols):
            a = margin + (c + 0.5) * pitch - win_w / 2
            if f == 0 and dark is not None and c == cols // 2:  # a door
                mb.add_quad(
                    origin + along * a + out * 0.03,
                    along * win_w,
                    ez * min(2.3, storey - 0.3),
                    dark,
                    Surface.OBJECT,
                )
                continue
            corner = origin + along * a + out * 0.03 + ez * (z0 + sill)
            mb.add_quad(corner, along * win_w, ez * win_h, glass, Surface.WINDOW)
            if sills:
                centre = corner + along * win_w / 2 + out * 0.05 - ez * 0.04
                mb.add_box(centre, [win_w + 0.15, 0.14, 0.08], trim, yaw=math.atan2(along[1], along[0]))
        if ledges and f > 0:
            centre = origin + along * width / 2 + out * 0.08 + ez * z0
            mb.add_box(centre, [width, 0.16, 0.15], trim, yaw=math.atan2(along[1], along[0]))
    if rng.random() < 0.6:  # a cornice at the roof line
        centre = origin + along * width / 2 + out * 0.2 + ez * (height - 0.2)
        mb.add_box(centre, [width + 0.2, 0.4, 0.4], trim, yaw=math.atan2(along[1], along[0]))


def _add_row(
    rng: np.random.Generator,
    mb: MeshBuilder,
    street: Street,
    side: int,
    facades: list[int],
    glass: int,
    trim: int,
    dark: int,
    bank: TextureBank,
) -> int:
    """The buildings along one side (``side`` = +1: y > 0); returns how many."""
    x, count = -street.half_length, 0
    out = np.array([0.0, -float(side), 0.0])  # the facade faces the street
    while x < street.half_length:
        width = float(rng.uniform(6.0, 24.0))
        if rng.random() < 0.12:  # an alley
            x += float(rng.uniform(3.0, 9.0))
            continue
        setback = float(rng.uniform(0.0, 2.0)) if rng.random() < 0.3 else 0.0
        depth = float(rng.uniform(8.0, 20.0))
        height = float(rng.uniform(5.0, 36.0))
        y_front = side * (street.front + setback)
        mat = facades[int(rng.integers(len(facades)))]
        mb.add_box(
            [x + width / 2, y_front + side * depth / 2, height / 2],
            [width, depth, height],
            mat,
            surface=Surface.WALL,
            skip_bottom=True,
        )
        # the facade's own axes: ``along`` runs left to right seen from the street
        along = np.array([float(side), 0.0, 0.0])
        start = x if side > 0 else x + width
        _facade(rng, mb, np.array([start, y_front, 0.0]), along, out, width, height, glass, trim, dark)
        x += width
        count += 1
    return count


def _add_end(
    rng: np.random.Generator,
    mb: MeshBuilder,
    street: Street,
    end: int,
    facades: list[int],
    glass: int,
    trim: int,
) -> None:
    """A building across the street's end (``end`` = +1: at x = +half_length)."""
    width = 2 * street.front + float(rng.uniform(10, 40))
    depth, height = float(rng.uniform(10, 20)), float(rng.uniform(8, 30))
    x_front = end * (street.half_length + float(rng.uniform(5, 20)))
    mat = facades[int(rng.integers(len(facades)))]
    mb.add_box(
        [x_front + end * depth / 2, 0.0, height / 2],
        [depth, width, height],
        mat,
        surface=Surface.WALL,
        skip_bottom=True,
    )
    out = np.array([-float(end), 0.0, 0.0])
    along = np.array([0.0, -float(end), 0.0])
    origin = np.array([x_front, end * width / 2, 0.0])
    _facade(rng, mb, origin, along, out, width, height, glass, trim, None)


def _add_furniture(
    rng: np.random.Generator, mb: MeshBuilder, street: Street, metal: int, bank: TextureBank
) -> None:
    """Lamp posts, parked cars, trees and bollards along the kerbs."""
    L = street.half_length
    spacing = float(rng.uniform(15, 35))
    post_h = float(rng.uniform(4.0, 8.0))
    for side in (-1, 1):
        y = side * (street.road / 2 + 0.5)
        x = -L + float(rng.uniform(0, spacing))
        while x < L:
            mb.add_cylinder([x, y, street.kerb], 0.08, post_h, metal, segments=8)
            mb.add_box([x, y - side * 0.6, street.kerb + post_h - 0.1], [0.25, 1.2, 0.12], metal)
            x += spacing
    bark = mb.material(_flat(bank, rng.uniform(0.15, 0.3, 3)))
    leaf = mb.material(_flat(bank, rng.uniform(0.6, 1.0, 3) * np.array([0.12, 0.25, 0.08])))
    if rng.random() < 0.5:
        tree_spacing = float(rng.uniform(8, 20))
        for side in (-1, 1):
            y = side * (street.road / 2 + street.walk * 0.6)
            x = -L + float(rng.uniform(0, tree_spacing))
            while x < L:
                h = float(rng.uniform(2.0, 3.5))
                mb.add_cylinder([x, y, street.kerb], 0.12, h, bark, segments=8)
                mb.add_sphere([x, y, street.kerb + h + 1.0], float(rng.uniform(1.2, 2.2)), leaf, segments=12)
                x += tree_spacing
    colors = [mb.material(_flat(bank, rng.uniform(0.05, 0.9, 3), gloss=0.3)) for _ in range(5)]
    window = mb.material(_flat(bank, (0.05, 0.06, 0.08), gloss=0.5))
    for side in (-1, 1):
        if street.road < 7.5 and side < 0:
            continue  # a narrow street parks on one side only
        y = side * (street.road / 2 - 1.1)
        x = -L + float(rng.uniform(0, 8))
        while x < L:
            if rng.random() < 0.55:
                length, width = float(rng.uniform(3.8, 4.8)), float(rng.uniform(1.7, 1.9))
                body = colors[int(rng.integers(len(colors)))]
                mb.add_box([x + length / 2, y, 0.65], [length, width, 0.7], body)
                mb.add_box([x + length / 2, y, 1.2], [length * 0.5, width * 0.9, 0.45], window)
                for dx in (0.7, length - 0.7):
                    for dy in (-width / 2, width / 2):
                        mb.add_box([x + dx, y + dy, 0.32], [0.6, 0.2, 0.6], window)
            x += float(rng.uniform(5.0, 7.0))
    if rng.random() < 0.4:
        for side in (-1, 1):
            y = side * (street.road / 2 + 0.25)
            for x in np.arange(-L, L, float(rng.uniform(1.5, 3.0))):
                if rng.random() < 0.15:
                    mb.add_cylinder([float(x), y, street.kerb], 0.06, 0.9, metal, segments=8)


def _add_sky(rng: np.random.Generator, mb: MeshBuilder, bank: TextureBank) -> tuple[str, float]:
    """The sky box (an emitter of surface class ``SKY``) and the sun; returns the sky's kind and
    the sun's elevation (degrees)."""
    S = SKY_HALF_SIZE
    overcast = rng.random() < 0.35
    if overcast:
        color = np.full(3, rng.uniform(0.7, 1.1)) * rng.uniform(0.95, 1.05, 3)
    else:
        color = np.array([0.45, 0.62, 1.0]) * rng.uniform(0.6, 1.2) * rng.uniform(0.9, 1.1, 3)
    sky = mb.material(_flat(bank, (1.0, 1.0, 1.0), emission=color))
    mb.add_box([0.0, 0.0, S - 1.0], [2 * S, 2 * S, 2 * S], sky, surface=Surface.SKY, skip_bottom=True)
    elevation = float(rng.uniform(15, 65))
    azimuth = float(rng.uniform(0, 2 * math.pi))
    if not overcast:
        e, a = math.radians(elevation), azimuth
        d = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        dist, size = 0.8 * S, 8.0
        # the sun's irradiance about 4-8 times the sky's (pi * L_sky on a level surface)
        radiance = float(rng.uniform(4, 8)) * math.pi * float(color.mean()) * dist**2 / size**2
        sun = mb.material(_flat(bank, (1.0, 1.0, 1.0), emission=radiance * np.array([1.0, 0.95, 0.85])))
        e1 = np.cross(d, [0.0, 0.0, 1.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d, e1)
        mb.add_quad(d * dist - (e1 + e2) * size / 2, e1 * size, e2 * size, sun, Surface.SKY)
    return ("overcast" if overcast else "clear"), elevation


def sample_street_camera(
    rng: np.random.Generator,
    street: Street,
    scene: RayScene,
    cfg: CameraConfig,
    width: int,
    height: int,
) -> tuple[Camera, dict[str, float]]:
    """A camera on a sidewalk or the road, looking along the street or at its buildings.

    The view, probed by ``scene`` (:meth:`RayScene.probe`), must show buildings, and what it sees
    must lie farther than :data:`MIN_VIEW_DISTANCE_M` (median over the probe's rays, the sky left
    out): not a wall in front of the lens, nor only the pavement at the camera's feet.
    """
    pitch = math.radians(cfg.pitch_deg.sample(rng))
    roll = math.radians(cfg.roll_deg.sample(rng))
    vfov = math.radians(cfg.vfov_deg.sample(rng))
    z = cfg.height_m.sample(rng)
    best: tuple[float, Camera, dict[str, float]] | None = None
    for _ in range(30):
        x = float(rng.uniform(-0.6, 0.6)) * street.half_length
        if rng.random() < 0.6:
            side = 1 if rng.random() < 0.5 else -1
            y = side * float(rng.uniform(street.road / 2 + 0.4, street.front - 0.4))
            ground = street.kerb
        else:
            y, ground = float(rng.uniform(-0.4, 0.4)) * street.road, 0.0
        if rng.random() < 0.5:  # along the street
            yaw = (0.0 if rng.random() < 0.5 else math.pi) + float(rng.normal(0, 0.35))
        else:  # at the buildings of one side, more or less obliquely
            yaw = (math.pi / 2 if rng.random() < 0.5 else -math.pi / 2) + float(rng.uniform(-1.1, 1.1))
        camera = Camera(
            intrinsics(width, height, vfov),
            camera_rotation(yaw, pitch, roll),
            np.array([x, y, ground + z]),
            width,
            height,
        )
        tri, dist = scene.probe(camera)
        kind = np.where(tri >= 0, scene.mesh.surface[np.maximum(tri, 0)], Surface.SKY)
        built = int(np.isin(kind, (Surface.WALL, Surface.WINDOW)).sum())
        solid = dist[kind != Surface.SKY]
        score = float(np.median(solid)) if built >= 3 and len(solid) else 0.0  # buildings in view
        params = {
            "yaw_deg": math.degrees(yaw),
            "vfov_deg": math.degrees(vfov),
            "camera_height_m": ground + z,
            "view_distance_m": score,
        }
        if best is None or score > best[0]:
            best = (score, camera, params)
        if score >= max(cfg.min_view_distance_m, MIN_VIEW_DISTANCE_M):
            break
    assert best is not None, "no camera position could be drawn"
    return best[1], best[2]
