"""``uprightnet serve``: the web page driven in a real headless browser, and its bad input.

The browser test needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them
where it can) and Selenium; it is skipped, with the reason, where they are missing.
"""

from __future__ import annotations

import io
import json
import shutil
import socket
import struct
import threading
import time
import urllib.error
import urllib.request
import uuid
import zlib

import numpy as np
import pytest
from PIL import Image

from uprightnet.examples import example_path, example_truth

fastapi = pytest.importorskip("fastapi", reason="the web extra is not installed")
uvicorn = pytest.importorskip("uvicorn", reason="the web extra is not installed")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server():
    """The app on a free local port, in a thread; stopped (and its folder removed) at the end."""
    from uprightnet.serve import ServeConfig, create_app

    app = create_app(ServeConfig(max_upload_mb=5.0))
    port = _free_port()
    instance = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=instance.run, daemon=True)
    thread.start()
    deadline = time.time() + 60
    while not instance.started and time.time() < deadline:
        time.sleep(0.05)
    assert instance.started, "the server did not start"
    yield f"http://127.0.0.1:{port}", app.state.folder
    instance.should_exit = True
    thread.join(timeout=30)
    assert not app.state.folder.exists()  # the uploads' folder goes with the server


def _post(url: str, name: str, data: bytes, **fields: str) -> tuple[int, dict]:
    boundary = uuid.uuid4().hex
    body = io.BytesIO()
    for key, value in fields.items():
        body.write(
            f'--{boundary}\r\nContent-Disposition: form-data; name="{key}"\r\n\r\n{value}\r\n'.encode()
        )
    body.write(
        f'--{boundary}\r\nContent-Disposition: form-data; name="photo"; filename="{name}"\r\n'
        f"Content-Type: application/octet-stream\r\n\r\n".encode()
    )
    body.write(data + f"\r\n--{boundary}--\r\n".encode())
    request = urllib.request.Request(
        url + "/api/estimate", body.getvalue(), {"Content-Type": f"multipart/form-data; boundary={boundary}"}
    )
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def _huge_png() -> bytes:
    """A PNG whose header says 12000 x 9000 pixels (108 megapixels), with no pixels behind it."""
    buffer = io.BytesIO()
    Image.new("L", (1, 1)).save(buffer, "PNG")
    data = bytearray(buffer.getvalue())
    ihdr = 8 + 8  # signature, then the IHDR chunk's length and type
    data[ihdr : ihdr + 8] = struct.pack(">II", 12000, 9000)
    crc = zlib.crc32(bytes(data[12 : ihdr + 13]))
    data[ihdr + 13 : ihdr + 17] = struct.pack(">I", crc)
    return bytes(data)


def test_the_api_answers_the_example_and_serves_its_straightened_copy(server):
    url, folder = server
    status, answer = _post(url, "room.jpg", example_path().read_bytes(), crop="max", maps="true")
    assert status == 200, answer
    assert abs(answer["pitch_deg"] - example_truth()["pitch_deg"]) < 1.0
    assert answer["overlay"].startswith("data:image/png;base64,") and answer["maps"]
    with urllib.request.urlopen(url + answer["straightened"], timeout=30) as response:
        level = Image.open(io.BytesIO(response.read()))
    assert level.format == "JPEG" and 0 < level.width <= 640
    assert not list(folder.glob("*.upload"))  # the upload itself is not kept


@pytest.mark.parametrize(
    "name, data, message",
    [
        ("notes.jpg", b"just some text, not a photo", "not an image"),
        ("cut.jpg", example_path().read_bytes()[:2000], "cut.jpg"),
        ("huge.png", _huge_png(), "too large"),
        ("empty.jpg", b"", "empty"),
        ("broken.heic", b"\x00\x00\x00\x18ftypheic\x00\x00\x00\x00" + b"\x00" * 64, "broken.heic"),
        ("big.jpg", b"\xff" * 6_000_001, "larger than 5 MB"),
    ],
)
def test_bad_uploads_are_one_readable_message_and_the_server_goes_on(server, name, data, message):
    url, folder = server
    status, answer = _post(url, name, data)
    assert 400 <= status < 500 and message in answer["detail"], answer
    assert str(folder) not in answer["detail"]  # the temporary path is not shown
    status, _ = _post(url, "room.jpg", example_path().read_bytes())
    assert status == 200  # and the next photo is answered


def _browser():
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if binary is None or driver_path is None:
        pytest.skip(
            "no Chromium here (apt-get install chromium chromium-driver): the browser test is skipped"
        )
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1280,1600"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(driver_path), options=options)


def test_a_heic_photo_is_read(server, tmp_path):
    pillow_heif = pytest.importorskip("pillow_heif", reason="pillow-heif (the heic extra) is not installed")
    pillow_heif.register_heif_opener()
    path = tmp_path / "room.heic"
    Image.open(example_path()).save(path)
    url, _ = server
    status, answer = _post(url, "room.heic", path.read_bytes())
    assert status == 200, answer
    assert abs(answer["pitch_deg"] - example_truth()["pitch_deg"]) < 1.0


def test_a_real_browser_drops_the_example_and_reads_its_angles(server, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions
    from selenium.webdriver.support.ui import WebDriverWait

    url, _ = server
    browser = _browser()
    try:
        browser.get(url + "/")
        assert "uprightnet" in browser.title
        browser.find_element(By.ID, "photo").send_keys(str(example_path()))  # submits on change
        wait = WebDriverWait(browser, 120)
        wait.until(expected_conditions.visibility_of_element_located((By.ID, "result")))
        pitch = float(browser.find_element(By.ID, "pitch").text.split("\u00b0")[0])
        roll = float(browser.find_element(By.ID, "roll").text.split("\u00b0")[0])
        truth = example_truth()
        assert abs(pitch - truth["pitch_deg"]) < 1.0 and abs(roll - truth["roll_deg"]) < 1.0
        assert browser.find_element(By.ID, "flags").text == "none"
        assert "\u00b1" in browser.find_element(By.ID, "fov").text  # estimated, with its uncertainty
        link = browser.find_element(By.ID, "download").get_attribute("href")
        with urllib.request.urlopen(link, timeout=30) as response:
            level = np.asarray(Image.open(io.BytesIO(response.read())))
        assert level.ndim == 3 and level.shape[1] > 100
        browser.save_screenshot(str(tmp_path / "page.png"))
        # a text file on the page: a readable message, and the page still works
        bad = tmp_path / "notes.jpg"
        bad.write_text("not a photo")
        browser.find_element(By.ID, "photo").send_keys(str(bad))
        wait.until(lambda b: "not an image" in b.find_element(By.ID, "error").text)
    finally:
        browser.quit()
