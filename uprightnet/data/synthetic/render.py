"""Rendering synthetic rooms and streets: exact ground truth from pixel-centre rays, a path-traced photo.

The renderer interface is :class:`Renderer`: ``render(mesh, camera, rng) -> RenderOutput``. The
implementation here, :class:`PathTracer`, casts rays with Embree (``embreex``), shades in numpy
(diffuse and glossy bounces, next-event estimation towards the emitters: ceiling lights, lamps,
glowing windows) and denoises with Intel Open Image Denoise (``pyoidn``), guided by albedo and
normals. Measured on this project's 2-core machine it gives soft shadows and light bouncing off
walls at about 0.5 s per 256x192 image (4 samples per pixel), far more realistic per CPU-second than
rasterisation.

Ground truth (normals, depth, mask, surface classes) comes from one ray through each pixel centre:
the normal is the hit triangle's geometric normal, turned to face the camera, never blended. A
pixel that sees the sky (``Surface.SKY``) is off the mask.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh as EmbreeMesh

from uprightnet.data.synthetic.camera import Camera
from uprightnet.data.synthetic.mesh import Surface, TriangleMesh
from uprightnet.data.synthetic.textures import TextureBank

EPS = 1e-4


@dataclass(frozen=True)
class RenderOutput:
    radiance: np.ndarray  # (H, W, 3) float32, linear HDR
    normals: np.ndarray  # (H, W, 3) float32 unit camera-frame normals, 0 where mask is off
    mask: np.ndarray  # (H, W) bool
    depth: np.ndarray  # (H, W) float32 z-depth in metres, 0 where mask is off
    surface: np.ndarray  # (H, W) uint8 Surface classes
    albedo: np.ndarray  # (H, W, 3) float32


class Renderer(Protocol):
    """What a renderer provides: ground truth and a linear HDR image of a scene seen by a camera."""

    timings: dict[str, float]

    def render(self, scene: RayScene, camera: Camera, rng: np.random.Generator) -> RenderOutput: ...


@dataclass
class _Tables:
    """Per-material lookup arrays."""

    texture: np.ndarray
    tint: np.ndarray
    emission: np.ndarray
    gloss: np.ndarray
    decal: np.ndarray


class RayScene:
    """A mesh with its Embree acceleration structure and emitter sampling tables."""

    def __init__(self, mesh: TriangleMesh) -> None:
        self.mesh = mesh
        self.embree = rtcore_scene.EmbreeScene()
        EmbreeMesh(self.embree, mesh.triangles.astype(np.float32))
        mats = mesh.materials
        self.tables = _Tables(
            texture=np.array([m.texture for m in mats], dtype=np.int64),
            tint=np.array([m.tint for m in mats], dtype=np.float32),
            emission=np.array([m.emission for m in mats], dtype=np.float32),
            gloss=np.array([m.gloss for m in mats], dtype=np.float32),
            decal=np.array([m.decal for m in mats], dtype=bool),
        )
        emit = self.tables.emission[mesh.material].sum(1)
        self.lights = np.flatnonzero(emit > 0)
        power = emit[self.lights] * mesh.areas[self.lights]
        self.light_cdf = np.cumsum(power) / power.sum() if len(self.lights) else np.zeros(0)
        self.light_pmf = power / power.sum() if len(self.lights) else np.zeros(0)
        self.total_power = float(power.sum()) if len(self.lights) else 0.0

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Triangle index (-1 on a miss) and distance of each ray's first hit."""
        res = self.embree.run(origins.astype(np.float32), dirs.astype(np.float32), output=1)
        return res["primID"].astype(np.int64), res["tfar"].astype(np.float64)

    def probe(self, camera: Camera, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
        """Triangle index (-1 on a miss) and distance along an ``n x n`` grid of the camera's view
        rays (10-90% of the width and height): ``(n * n,)`` each, for judging a view."""
        w, h = camera.width, camera.height
        px = np.stack(np.meshgrid(np.linspace(0.1, 0.9, n) * w, np.linspace(0.1, 0.9, n) * h), -1)
        rays = camera.rays(px.reshape(-1, 2))
        return self.intersect(np.broadcast_to(camera.position, rays.shape), rays)

    def occluded(self, origins: np.ndarray, dirs: np.ndarray, dists: np.ndarray) -> np.ndarray:
        """Whether something lies on each ray before ``dists``."""
        hit = self.embree.run(
            origins.astype(np.float32),
            dirs.astype(np.float32),
            dists=dists.astype(np.float32),
            query="OCCLUDED",
        )
        return hit >= 0


@dataclass
class PathTracer:
    """Embree + numpy path tracing + OIDN denoising (see the module docstring)."""

    bank: TextureBank
    spp: int = 4
    bounces: int = 2
    denoise: bool = True
    timings: dict[str, float] = field(default_factory=dict)

    def render(self, scene: RayScene, camera: Camera, rng: np.random.Generator) -> RenderOutput:
        mesh = scene.mesh
        t0 = time.perf_counter()
        h, w = camera.height, camera.width
        n_px = h * w
        origin = np.broadcast_to(camera.position, (n_px, 3))

        # ground truth and denoiser guides from the pixel-centre rays
        dirs = camera.pixel_rays()
        tri, dist = scene.intersect(origin, dirs)
        kind = np.where(tri >= 0, mesh.surface[np.maximum(tri, 0)], Surface.NONE)
        hit = (tri >= 0) & (kind != Surface.SKY)  # the sky has no ground truth
        normals_w = self._facing_normals(scene, tri, dirs)
        points = origin + dirs * dist[:, None]
        albedo, emission = self._shade_params(scene, tri, points)
        normals_c = normals_w @ camera.R_wc  # world -> camera
        depth = (dirs @ camera.R_wc)[:, 2] * dist
        surface = kind.astype(np.uint8)

        acc = np.zeros((n_px, 3))
        for _ in range(self.spp):
            jitter = rng.uniform(-0.5, 0.5, (n_px, 2))
            acc += self._trace(scene, origin, camera.pixel_rays(jitter), rng)
        guide_albedo = np.where(emission.sum(1, keepdims=True) > 0, 1.0, albedo)
        radiance = (acc / self.spp).reshape(h, w, 3).astype(np.float32)
        t1 = time.perf_counter()
        if self.denoise:
            radiance = denoise(radiance, guide_albedo.reshape(h, w, 3), normals_c.reshape(h, w, 3))
        self.timings = {"trace": t1 - t0, "denoise": time.perf_counter() - t1}
        mask = hit.reshape(h, w)
        return RenderOutput(
            radiance=radiance,
            normals=np.where(hit[:, None], normals_c, 0).reshape(h, w, 3).astype(np.float32),
            mask=mask,
            depth=np.where(hit, depth, 0).reshape(h, w).astype(np.float32),
            surface=surface.reshape(h, w),
            albedo=albedo.reshape(h, w, 3).astype(np.float32),
        )

    @staticmethod
    def _facing_normals(scene: RayScene, tri: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        n = scene.mesh.normals[np.maximum(tri, 0)]
        n = np.where(((n * dirs).sum(1) > 0)[:, None], -n, n)
        return np.where((tri >= 0)[:, None], n, 0.0)

    def _shade_params(
        self, scene: RayScene, tri: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Albedo (texture x tint) and emission at hit points."""
        t = np.maximum(tri, 0)
        mat = scene.mesh.material[t]
        uvf = scene.mesh.uv[t]  # (N, 3, 3): origin, axis_u, axis_v
        rel = points - uvf[:, 0]
        u = (rel * uvf[:, 1]).sum(1)
        v = (rel * uvf[:, 2]).sum(1)
        decal = scene.tables.decal[mat]
        u = np.where(decal, np.clip(u, 0, 0.9999), u - np.floor(u))
        v = np.where(decal, np.clip(1 - v, 0, 0.9999), v - np.floor(v))  # images have row 0 on top
        size = self.bank.atlas.shape[1]
        tex = self.bank.atlas[
            scene.tables.texture[mat], (v * size).astype(np.int64), (u * size).astype(np.int64)
        ]
        albedo = tex * scene.tables.tint[mat]
        emission = scene.tables.emission[mat]
        miss = (tri < 0)[:, None]
        return np.where(miss, 0.0, albedo), np.where(miss, 0.0, emission)

    def _trace(
        self, scene: RayScene, origin: np.ndarray, dirs: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        n = len(dirs)
        radiance = np.zeros((n, 3))
        throughput = np.ones((n, 3))
        alive = np.arange(n)
        o, d = origin, dirs
        emit_visible = np.ones(n, dtype=bool)  # camera rays and mirror bounces see emitters
        ambient = 0.02 * scene.total_power / max(scene.mesh.areas.sum(), 1.0)
        for bounce in range(self.bounces + 1):
            tri, dist = scene.intersect(o, d)
            hit = tri >= 0
            alive, o, d, tri, dist = alive[hit], o[hit], d[hit], tri[hit], dist[hit]
            throughput, emit_visible = throughput[hit], emit_visible[hit]
            if len(alive) == 0:
                break
            p = o + d * dist[:, None]
            nrm = self._facing_normals(scene, tri, d)
            albedo, emission = self._shade_params(scene, tri, p)
            radiance[alive] += throughput * emission * emit_visible[:, None]
            is_light = emission.sum(1) > 0
            gloss = scene.tables.gloss[scene.mesh.material[tri]]
            diffuse = throughput * albedo * (1 - gloss)[:, None]
            radiance[alive] += diffuse * self._direct(scene, p, nrm, rng) * ~is_light[:, None]
            if bounce == self.bounces:
                radiance[alive] += diffuse * ambient * ~is_light[:, None]
                break
            # continue the paths that did not end on an emitter
            keep = ~is_light
            alive, p, nrm, d, albedo, gloss = (
                alive[keep],
                p[keep],
                nrm[keep],
                d[keep],
                albedo[keep],
                gloss[keep],
            )
            throughput = throughput[keep]
            mirror = rng.random(len(alive)) < gloss
            new_d = _cosine_hemisphere(nrm, rng)
            refl = d - 2 * (d * nrm).sum(1, keepdims=True) * nrm + rng.normal(0, 0.04, d.shape)
            refl /= np.linalg.norm(refl, axis=1, keepdims=True)
            new_d = np.where(mirror[:, None], refl, new_d)
            throughput = np.where(mirror[:, None], throughput, throughput * albedo)
            emit_visible = mirror
            o = p + nrm * EPS
            d = new_d
        return radiance

    @staticmethod
    def _direct(scene: RayScene, p: np.ndarray, nrm: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One next-event-estimation sample of the light reaching ``p``, over pi (diffuse BRDF)."""
        if len(scene.lights) == 0 or len(p) == 0:
            return np.zeros_like(p)
        k = np.minimum(np.searchsorted(scene.light_cdf, rng.random(len(p))), len(scene.lights) - 1)
        lt = scene.lights[k]
        a, b = rng.random(len(p)), rng.random(len(p))
        flip = a + b > 1
        a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
        v = scene.mesh.triangles[lt]
        x = v[:, 0] + a[:, None] * (v[:, 1] - v[:, 0]) + b[:, None] * (v[:, 2] - v[:, 0])
        to = x - p
        d2 = (to * to).sum(1)
        dist = np.sqrt(d2)
        wi = to / dist[:, None]
        cos_p = (nrm * wi).sum(1)
        cos_l = np.abs((scene.mesh.normals[lt] * wi).sum(1))
        ok = (cos_p > 0) & (dist > 1e-3)
        origin = p + nrm * EPS
        blocked = np.ones(len(p), dtype=bool)
        if ok.any():
            blocked[ok] = scene.occluded(origin[ok], wi[ok], dist[ok] * (1 - 1e-3))
        le = scene.tables.emission[scene.mesh.material[lt]]
        pdf = scene.light_pmf[k] / scene.mesh.areas[lt]
        g = np.where(ok & ~blocked, cos_p * cos_l / np.maximum(d2, 1e-6) / pdf, 0.0)
        return le * (g / np.pi)[:, None]


def _cosine_hemisphere(nrm: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Cosine-weighted directions about unit normals ``(N, 3)``."""
    u1, u2 = rng.random(len(nrm)), rng.random(len(nrm))
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    local = np.stack((r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)), -1)
    helper = np.where((np.abs(nrm[:, 0]) < 0.9)[:, None], [1.0, 0, 0], [0, 1.0, 0])
    t = np.cross(nrm, helper)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(nrm, t)
    return local[:, :1] * t + local[:, 1:2] * b + local[:, 2:3] * nrm


_DENOISER: dict[str, object] = {}


def denoise(color: np.ndarray, albedo: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """OIDN on one HDR image with albedo and normal guides, on one thread (deterministic)."""
    import pyoidn

    if "device" not in _DENOISER:
        device = pyoidn.Device()
        device.set_int("numThreads", 1)
        device.commit()
        _DENOISER["device"] = device
        _DENOISER["filter"] = pyoidn.Filter(device, pyoidn.OIDN_FILTER_TYPE_RT)
    flt = _DENOISER["filter"]
    images = {
        pyoidn.OIDN_IMAGE_COLOR: np.ascontiguousarray(color, dtype=np.float32),
        pyoidn.OIDN_IMAGE_ALBEDO: np.ascontiguousarray(np.clip(albedo, 0, 1), dtype=np.float32),
        pyoidn.OIDN_IMAGE_NORMAL: np.ascontiguousarray(normal, dtype=np.float32),
    }
    out = np.empty_like(images[pyoidn.OIDN_IMAGE_COLOR])
    for name, img in images.items():
        flt.set_image(name, img, pyoidn.OIDN_FORMAT_FLOAT3)  # type: ignore[attr-defined]
    flt.set_image(pyoidn.OIDN_IMAGE_OUTPUT, out, pyoidn.OIDN_FORMAT_FLOAT3)  # type: ignore[attr-defined]
    flt.set_bool("hdr", True)  # type: ignore[attr-defined]
    flt.commit()  # type: ignore[attr-defined]
    flt.execute()  # type: ignore[attr-defined]
    return out
