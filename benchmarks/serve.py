"""The web page's cost beyond the estimate: a 640x480 photo posted to ``uprightnet serve``.

Run: ``python -m benchmarks.serve [--repeats 5] [--screenshot PNG]``. Starts the app on a free
local port (in this process), posts the example photo ``--repeats`` times and prints, per post,
the wall-clock seconds of the whole request beside the estimate's own (``Estimate.timings``,
summed), and their difference: what the page adds (upload, the straightened copy, the overlay as a
PNG, the JSON). ``--screenshot`` also drives headless Chromium to the page with the example's
answer and saves the page (the README's picture of it).
"""

from __future__ import annotations

import argparse
import socket
import threading
import time
import urllib.request
import uuid

from benchmarks.common import header
from uprightnet.examples import example_path


def _post(url: str, data: bytes) -> dict:
    import json

    boundary = uuid.uuid4().hex
    body = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="photo"; filename="room.jpg"\r\n\r\n'.encode()
        + data
        + f"\r\n--{boundary}--\r\n".encode()
    )
    headers = {"Content-Type": f"multipart/form-data; boundary={boundary}"}
    with urllib.request.urlopen(urllib.request.Request(url, body, headers), timeout=120) as response:
        return json.loads(response.read())  # type: ignore[no-any-return]


def main() -> None:
    import uvicorn

    from uprightnet.inference import Estimator
    from uprightnet.serve import ServeConfig, create_app

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--screenshot", default=None, help="save a screenshot of the page here")
    args = parser.parse_args()
    estimator = Estimator()
    seconds: list[float] = []
    original = estimator.estimate

    def timed(*a, **k):  # the estimate's own wall-clock time, as the page's request runs it
        start = time.perf_counter()
        try:
            return original(*a, **k)
        finally:
            seconds.append(time.perf_counter() - start)

    estimator.estimate = timed  # type: ignore[method-assign]
    app = create_app(ServeConfig(), estimator)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    url = f"http://127.0.0.1:{port}"
    data = example_path().read_bytes()
    _post(url + "/api/estimate", data)  # warm-up
    print(header("the web page: a 640x480 photo posted, against the estimate alone"))
    print("| post | request, s | estimate, s | the page's own, s |")
    print("|---|---|---|---|")
    for i in range(args.repeats):
        start = time.perf_counter()
        _post(url + "/api/estimate", data)
        total = time.perf_counter() - start
        print(f"| {i + 1} | {total:.3f} | {seconds[-1]:.3f} | {total - seconds[-1]:.3f} |", flush=True)
    if args.screenshot:
        _screenshot(url, args.screenshot)
    server.should_exit = True


def _screenshot(url: str, path: str) -> None:
    from selenium import webdriver
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions
    from selenium.webdriver.support.ui import WebDriverWait

    options = webdriver.ChromeOptions()
    for flag in ("--headless=new", "--no-sandbox", "--window-size=1100,1000"):
        options.add_argument(flag)
    browser = webdriver.Chrome(options=options)
    try:
        browser.get(url + "/")
        browser.find_element(By.ID, "photo").send_keys(str(example_path()))
        WebDriverWait(browser, 120).until(
            expected_conditions.visibility_of_element_located((By.ID, "result"))
        )
        time.sleep(0.5)  # the straightened image loads
        browser.save_screenshot(path)
    finally:
        browser.quit()
    print(f"# the page: {path}")


if __name__ == "__main__":
    main()
