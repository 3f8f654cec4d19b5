"""A local web page over the one inference path: drop a photo, see its horizon, download it
straightened (``uprightnet serve``).

Built on FastAPI (a small page of our own rather than Gradio: one HTML file with no asset from the
internet, the same JSON as ``predict --json``, and no large dependency for a page of one form).
The networks are loaded once, at start. Every upload is written only into a temporary folder the
app owns (removed when it stops), under a name of its own, and refused beyond
:attr:`ServeConfig.max_upload_mb`; bad input (not an image, truncated, too many pixels, empty) is
a readable message on the page, and the server goes on.

Routes: ``GET /`` the page; ``POST /api/estimate`` (form fields ``photo``, optional
``focal_px``, ``fov_deg``, ``crop`` = ``max|auto|none``, ``roll_only``, ``maps``) -> the estimate's
JSON with ``overlay`` (a PNG data URL of the photo with its horizon and segments), ``maps`` (the
labelled maps, on request) and ``straightened`` (the URL of the straightened JPEG, EXIF and ICC
kept); ``GET /api/straightened/{id}`` that file.
"""

# no ``from __future__ import annotations``: FastAPI reads the route functions' annotations, which
# name classes imported inside create_app (the web extra is imported only when the app is made)
import base64
import contextlib
import io
import shutil
import tempfile
import threading
import uuid
from collections.abc import AsyncIterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from uprightnet.inference import Estimator, EstimatorConfig

__all__ = ["ServeConfig", "create_app"]


@dataclass(frozen=True)
class ServeConfig:
    """The web app's settings (``uprightnet serve`` sets them from its flags)."""

    method: str = "hybrid"
    max_upload_mb: float = 40.0
    """Uploads larger than this are refused (stated on the page)."""
    keep: int = 50
    """Straightened files kept for download at once (the oldest go first)."""


def _data_url(image: Any, kind: str = "PNG") -> str:
    buffer = io.BytesIO()
    image.save(buffer, kind)
    return f"data:image/{kind.lower()};base64," + base64.b64encode(buffer.getvalue()).decode()


def create_app(config: ServeConfig | None = None, estimator: Estimator | None = None) -> Any:
    """The FastAPI app (needs the ``web`` extra: ``pip install uprightnet[web]``)."""
    from fastapi import FastAPI, File, Form, HTTPException, UploadFile
    from fastapi.responses import FileResponse, HTMLResponse
    from PIL import Image

    from uprightnet.data.images import ImageError, load_image
    from uprightnet.io import atomic_write
    from uprightnet.straighten import save_options, straighten
    from uprightnet.visualize import maps_panel, overlay

    config = config or ServeConfig()
    estimator = estimator or Estimator(EstimatorConfig(method=config.method))  # type: ignore[arg-type]
    estimator.load_networks(return_maps=True)
    folder = Path(tempfile.mkdtemp(prefix="uprightnet-serve-"))
    made: list[str] = []
    lock = threading.Lock()
    page = resources.files("uprightnet").joinpath("web/index.html").read_text(encoding="utf-8")
    page = page.replace("{{MAX_MB}}", f"{config.max_upload_mb:g}")

    @contextlib.asynccontextmanager
    async def lifespan(_: Any) -> AsyncIterator[None]:
        try:
            yield
        finally:  # the uploads' and the straightened photos' folder goes with the server
            shutil.rmtree(folder, ignore_errors=True)

    app = FastAPI(title="uprightnet", docs_url=None, redoc_url=None, openapi_url=None, lifespan=lifespan)

    @app.get("/", response_class=HTMLResponse)
    def index() -> str:
        return page

    @app.post("/api/estimate")
    def estimate(
        photo: UploadFile = File(...),  # noqa: B008 (FastAPI's way of declaring a form field)
        focal_px: float | None = Form(None),
        fov_deg: float | None = Form(None),
        crop: str = Form("max"),
        roll_only: bool = Form(False),
        maps: bool = Form(False),
    ) -> dict[str, Any]:
        if crop not in ("max", "auto", "none"):
            raise HTTPException(400, f"crop must be max, auto or none, got {crop!r}")
        data = photo.file.read(int(config.max_upload_mb * 1e6) + 1)
        if not data:
            raise HTTPException(400, "the upload is empty: choose a photo")
        if len(data) > config.max_upload_mb * 1e6:
            raise HTTPException(413, f"the photo is larger than {config.max_upload_mb:g} MB")
        key = uuid.uuid4().hex
        upload = folder / f"{key}.upload"
        upload.write_bytes(data)
        name = Path(photo.filename or "photo").name
        try:
            loaded = load_image(upload)
            est = estimator.estimate(loaded, focal_px=focal_px, fov_deg=fov_deg, return_maps=maps)
            result = straighten(loaded.rgb, est.K, est.up, roll_only=roll_only, crop=crop)  # type: ignore[arg-type]
        except ImageError as error:
            raise HTTPException(400, str(error).replace(str(upload), name)) from None
        except ValueError as error:
            raise HTTPException(400, str(error)) from None
        finally:
            upload.unlink(missing_ok=True)
        out = folder / f"{key}.jpg"
        picture = Image.fromarray(result.image)
        atomic_write(out, lambda tmp: picture.save(tmp, "JPEG", **save_options(loaded, ".jpg")))
        with lock:
            made.append(key)
            while len(made) > config.keep:
                (folder / f"{made.pop(0)}.jpg").unlink(missing_ok=True)
        answer = est.to_json()
        answer["image"] = name
        answer["orientation_note"] = est.orientation_note
        answer["overlay"] = _data_url(overlay(loaded.rgb, est))
        answer["maps"] = _data_url(maps_panel(est.maps)) if maps and est.maps is not None else None
        answer["straightened"] = f"/api/straightened/{key}"
        answer["straightened_name"] = f"{Path(name).stem}.level.jpg"
        answer["straightened_note"] = result.note
        return answer

    @app.get("/api/straightened/{key}")
    def straightened(key: str) -> FileResponse:
        path = folder / f"{key}.jpg"
        if not key.isalnum() or not path.is_file():
            raise HTTPException(404, "no such straightened photo (the server keeps the latest ones)")
        return FileResponse(path, media_type="image/jpeg", filename=f"{key}.level.jpg")

    app.state.folder = folder
    return app
