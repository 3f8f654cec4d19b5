"""One synthetic sample, a pure function of (config, dataset seed, index).

Sample ``i`` of a dataset with seed ``s`` draws everything from ``numpy.random.SeedSequence([s, i])``,
split into independent streams for the scene, the camera, the renderer's noise and the photo's
development, so the same (s, i) gives the same room (or street), camera and ground truth in any process, any
worker and any order; changing the rendering quality keeps the room and the camera.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uprightnet.data.manifest import pitch_roll_deg
from uprightnet.data.synthetic.camera import Camera, camera_rotation, intrinsics
from uprightnet.data.synthetic.config import CameraConfig, SynthConfig
from uprightnet.data.synthetic.floorplan import Room
from uprightnet.data.synthetic.mesh import Surface
from uprightnet.data.synthetic.post import develop
from uprightnet.data.synthetic.render import PathTracer, RayScene
from uprightnet.data.synthetic.rooms import generate_room
from uprightnet.data.synthetic.streets import generate_street, sample_street_camera
from uprightnet.data.synthetic.textures import texture_bank


@dataclass
class Sample:
    image: np.ndarray  # (H, W, 3) uint8 sRGB
    normals: np.ndarray  # (H, W, 3) float32 camera-frame unit normals, 0 off the mask
    mask: np.ndarray  # (H, W) bool
    depth: np.ndarray  # (H, W) float32 metres, 0 off the mask
    surface: np.ndarray  # (H, W) uint8 Surface classes
    K: np.ndarray  # (3, 3)
    up: np.ndarray  # (3,)
    params: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def pitch_roll_deg(self) -> tuple[float, float]:
        return pitch_roll_deg(self.up)


def sample_camera(
    rng: np.random.Generator, room: Room, scene: RayScene, cfg: CameraConfig, width: int, height: int
) -> tuple[Camera, dict[str, float]]:
    """A camera inside ``room``, clear of furniture, looking into the room (not at a near wall)."""
    # the camera's own parameters are drawn once, so that the retries below (which look for a good
    # position and heading) cannot bias their distributions
    pitch = math.radians(cfg.pitch_deg.sample(rng))
    roll = math.radians(cfg.roll_deg.sample(rng))
    vfov = math.radians(cfg.vfov_deg.sample(rng))
    z = min(cfg.height_m.sample(rng), room.height - 0.3)
    best: tuple[float, Camera, dict[str, float]] | None = None
    for attempt in range(60):
        strict = attempt < 40  # then relax: a crowded room may leave no free spot
        x, y = room.random_point(rng, 0.45)
        if strict and not room.clear((x - 0.3, y - 0.3, x + 0.3, y + 0.3), gap=0.0):
            continue
        if room.footprints and rng.random() < 0.85:
            a, b, c, d = room.footprints[rng.integers(len(room.footprints))]
            target = np.array([(a + c) / 2, (b + d) / 2])
        else:
            target = room.random_point(rng, 0.3)
        if strict and math.hypot(target[0] - x, target[1] - y) < 1.5:  # step back from the target
            continue
        yaw = math.atan2(target[1] - y, target[0] - x) + rng.normal(0, 0.25)
        camera = Camera(
            intrinsics(width, height, vfov),
            camera_rotation(yaw, pitch, roll),
            np.array([x, y, z]),
            width,
            height,
        )
        # distance along a coarse grid of view rays: the view should not be blocked
        tri, dist = scene.probe(camera)
        things = int((scene.mesh.surface[np.maximum(tri, 0)] == Surface.OBJECT).sum())
        score = float(np.median(dist)) if things >= 4 or not strict else 0.0  # something in view
        params = {
            "yaw_deg": math.degrees(yaw),
            "vfov_deg": math.degrees(vfov),
            "camera_height_m": z,
            "view_distance_m": score,
        }
        if best is None or score > best[0]:
            best = (score, camera, params)
        if score >= cfg.min_view_distance_m:
            break
    assert best is not None, "no camera position could be drawn"
    return best[1], best[2]


def render_sample(config: SynthConfig, seed: int, index: int) -> Sample:
    """Render sample ``index`` of the dataset with seed ``seed``."""
    streams = np.random.SeedSequence([int(seed), int(index)]).spawn(4)
    rng_scene, rng_camera, rng_render, rng_post = (np.random.default_rng(s) for s in streams)
    bank = texture_bank()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if config.scene == "streets":
        street = generate_street(rng_scene, bank)
        mesh, scene_params = street.mesh, street.params
    else:
        room = generate_room(rng_scene, bank)
        mesh, scene_params = room.mesh, room.params
    rays = RayScene(mesh)
    if config.scene == "streets":
        camera, cam_params = sample_street_camera(
            rng_camera, street.street, rays, config.camera, config.width, config.height
        )
    else:
        camera, cam_params = sample_camera(
            rng_camera, room.room, rays, config.camera, config.width, config.height
        )
    t1 = time.perf_counter()
    tracer = PathTracer(bank, spp=config.spp, bounces=config.bounces, denoise=config.denoise)
    out = tracer.render(rays, camera, rng_render)
    t2 = time.perf_counter()
    image = develop(out.radiance, rng_post, config.effects)
    t3 = time.perf_counter()
    timings.update(scene=t1 - t0, render=t2 - t1, develop=t3 - t2, **tracer.timings)
    params = {**scene_params, **{k: round(v, 4) for k, v in cam_params.items()}}
    return Sample(image, out.normals, out.mask, out.depth, out.surface, camera.K, camera.up, params, timings)
