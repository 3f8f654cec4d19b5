"""The one image loader: every kind of file either loads correctly or fails with one clear line."""

import random
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from uprightnet.data.images import ImageError, load_image
from uprightnet.examples import example_path


@pytest.fixture(scope="module")
def photo():
    return np.asarray(Image.open(example_path()).convert("RGB"))


def save(tmp_path: Path, name: str, im: Image.Image, **kw) -> Path:
    path = tmp_path / name
    im.save(path, **kw)
    return path


def test_rgb_jpeg_and_png(tmp_path, photo):
    out = load_image(save(tmp_path, "a.png", Image.fromarray(photo)))
    assert out.rgb.shape == photo.shape and out.rgb.dtype == np.uint8
    np.testing.assert_array_equal(out.rgb, photo)


def test_sixteen_bit_png_is_scaled_not_white(tmp_path):
    ramp = (np.linspace(0, 65535, 64 * 48).reshape(48, 64)).astype(np.uint16)
    path = save(tmp_path, "g16.png", Image.fromarray(ramp))
    assert Image.open(path).mode.startswith("I")
    rgb = load_image(path).rgb
    assert rgb.shape == (48, 64, 3)
    assert rgb.min() == 0 and rgb.max() == 255 and 100 < rgb.mean() < 155  # a ramp, not all white


@pytest.mark.parametrize("mode", ["L", "CMYK", "P", "RGBA", "LA", "1", "I", "F"])
def test_modes_become_rgb(tmp_path, photo, mode):
    im = Image.fromarray(photo).convert(mode if mode not in ("I", "F") else "L")
    if mode in ("I", "F"):
        im = im.convert(mode)
    suffix = ".tif" if mode in ("CMYK", "I", "F") else ".png"
    rgb = load_image(save(tmp_path, f"m{suffix}", im)).rgb
    assert rgb.shape == photo.shape and rgb.dtype == np.uint8
    gray_photo = np.asarray(Image.fromarray(photo).convert("L"), dtype=float)
    if mode != "1":
        assert abs(rgb.mean() - gray_photo.mean()) < 25  # the same picture, not black or white


def test_rgba_is_composited_on_white(tmp_path):
    rgba = np.zeros((8, 8, 4), np.uint8)  # fully transparent black
    rgb = load_image(save(tmp_path, "t.png", Image.fromarray(rgba, "RGBA"))).rgb
    assert (rgb == 255).all()


def test_animated_gif_gives_its_first_frame(tmp_path):
    frames = [Image.new("RGB", (16, 12), c) for c in ((255, 0, 0), (0, 0, 255))]
    path = tmp_path / "anim.gif"
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=50)
    rgb = load_image(path).rgb
    assert rgb.shape == (12, 16, 3) and rgb[..., 0].mean() > 200 and rgb[..., 2].mean() < 50


def test_exif_orientation_is_applied(tmp_path, photo):
    # pixels stored rotated, with the tag that says how to show them
    stored = Image.fromarray(photo).transpose(Image.Transpose.ROTATE_90)
    exif = Image.Exif()
    exif[0x0112] = 6  # "rotate 90 degrees clockwise to view" undoes ROTATE_90 (counter-clockwise)
    path = save(tmp_path, "o.jpg", stored, exif=exif.tobytes(), quality=95)
    out = load_image(path)
    assert out.orientation == 6 and out.rgb.shape == photo.shape
    assert np.abs(out.rgb.astype(int) - photo).mean() < 6


@pytest.mark.parametrize("orientation", [None, 1, 6])
def test_the_exif_block_to_write_says_upright_and_keeps_the_rest(tmp_path, photo, orientation):
    exif = Image.Exif()
    exif[0x010F] = "uprightnet test camera"  # Make
    if orientation is not None:
        exif[0x0112] = orientation
    out = load_image(save(tmp_path, "e.jpg", Image.fromarray(photo), exif=exif.tobytes()))
    written = Image.Exif()
    written.load(out.exif)
    assert written.get(0x010F) == "uprightnet test camera"
    assert written.get(0x0112, 1) == 1  # the pixels are upright now


def test_exif_focal_length_35mm(tmp_path, photo):
    exif = Image.Exif()
    exif.get_ifd(0x8769)[0xA405] = 28
    out = load_image(save(tmp_path, "f.jpg", Image.fromarray(photo), exif=exif.tobytes()))
    assert out.focal_35mm == 28.0


def test_tiny_and_extreme_aspect(tmp_path):
    assert load_image(save(tmp_path, "1.png", Image.new("RGB", (1, 1)))).rgb.shape == (1, 1, 3)
    assert load_image(save(tmp_path, "w.png", Image.new("RGB", (10000, 10)))).rgb.shape == (10, 10000, 3)


def test_unicode_and_spaces_in_paths(tmp_path, photo):
    folder = tmp_path / "fotos del día"
    folder.mkdir()
    path = save(folder, "höhe 1 ☀.png", Image.fromarray(photo[:40, :40]))
    assert load_image(path).rgb.shape == (40, 40, 3)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: p, "no such file"),
        (lambda p: (p.mkdir(), p)[1], "directory"),
        (lambda p: (p.write_bytes(b""), p)[1], "empty file"),
        (lambda p: (p.write_text("hello, I am text"), p)[1], "not an image"),
    ],
    ids=["missing", "directory", "empty", "text"],
)
def test_unusable_files_are_one_line_errors(tmp_path, make, message):
    path = make(tmp_path / "x.jpg")
    with pytest.raises(ImageError, match=message) as info:
        load_image(path)
    assert "\n" not in str(info.value) and "x.jpg" in str(info.value)


def test_truncated_jpeg(tmp_path, photo):
    path = save(tmp_path, "t.jpg", Image.fromarray(photo), quality=90)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ImageError, match=r"t\.jpg"):
        load_image(path)


def test_decompression_bomb_limit_is_clear_and_can_be_raised(tmp_path, recwarn):
    path = save(tmp_path, "big.png", Image.new("RGB", (200, 100)))
    with pytest.raises(ImageError, match="over the limit of 10000 pixels"):
        load_image(path, max_pixels=10_000)
    assert load_image(path, max_pixels=20_000).rgb.shape == (100, 200, 3)
    assert not [w for w in recwarn if issubclass(w.category, Image.DecompressionBombWarning)]


def test_fuzz_never_raises_anything_but_image_error(tmp_path, photo):
    """Random bytes and mutated JPEG / PNG / TIFF files: a result or an ImageError, nothing else."""
    rng = random.Random(0)
    seeds = []
    for fmt in ("JPEG", "PNG", "TIFF"):
        path = tmp_path / f"seed.{fmt.lower()}"
        Image.fromarray(photo[:64, :64]).save(path, fmt)
        seeds.append(path.read_bytes())
    cases = [bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300))) for _ in range(40)]
    for data in seeds:
        for _ in range(40):
            b = bytearray(data)
            for _ in range(rng.randint(1, 12)):
                i = rng.randrange(0, min(len(b), 400))  # headers live near the start
                b[i] = rng.getrandbits(8)
            if rng.random() < 0.3:
                b = b[: rng.randint(1, len(b))]
            cases.append(bytes(b))
    loaded = 0
    for k, data in enumerate(cases):
        path = tmp_path / f"fuzz{k}.img"
        path.write_bytes(data)
        try:
            out = load_image(path)
        except ImageError as error:
            assert "\n" not in str(error)
            continue
        assert out.rgb.ndim == 3 and out.rgb.shape[2] == 3 and out.rgb.dtype == np.uint8
        loaded += 1
    assert loaded > 0  # some mutations are harmless: the loader is not just refusing everything


def test_a_heic_photo_is_read_or_named_with_what_it_needs(tmp_path, monkeypatch):
    import sys

    from PIL import Image

    from uprightnet.data.images import ImageError, load_image
    from uprightnet.examples import example_path

    pillow_heif = pytest.importorskip("pillow_heif", reason="pillow-heif (the heic extra) is not installed")
    pillow_heif.register_heif_opener()
    path = tmp_path / "phone.heic"
    Image.open(example_path()).save(path)
    assert load_image(path).rgb.shape == (480, 640, 3)
    monkeypatch.setitem(sys.modules, "pillow_heif", None)  # as where the package is not installed
    with pytest.raises(ImageError, match="a HEIC photo; reading it needs pillow-heif"):
        load_image(path)
