"""Watch a run through ``--rerun serve`` as a user on a headless machine would, in headless Chromium.

    python benchmarks/web_viewer.py --out docs/img/rerun-web-viewer.png

Starts ``python -m marl_uav.evaluate --baseline vmr --config configs/multi_uav.yaml --episodes K
--rerun serve WEB_PORT GRPC_PORT`` (the run), reads the viewer's URL from its stderr and waits until
the run says it has ended and is still serving, as a remote user who opens the page late would find
it. Then it opens the page in headless Chromium (selenium with Debian's ``chromium`` and
``chromium-driver``; the viewer draws with SwiftShader's WebGL, no GPU needed), and takes a
screenshot every second until the map shows the recording: each device rate class's colour covers at
least ``MIN_PIXELS`` pixels (before any data arrives the viewer shows none of them). It saves that
screenshot, sends the run SIGINT (Ctrl-C) and checks that it then exits with status 0. Exit status 0
when all of that held; 1 with the reason otherwise. ``tests/test_web_viewer.py`` runs it.
"""

from __future__ import annotations

import argparse
import io
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from marl_uav.viz.scene import RATE_CLASS_COLORS  # noqa: E402

#: Pixels each rate class's colour must cover (a device is a disc of 3 to 6 px radius; there are 100).
MIN_PIXELS = 60
#: Largest difference per channel for a pixel to count as a colour: the viewer shades its points.
TOLERANCE = 30
CHROMIUM_FLAGS = ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,850",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
                  "--force-device-scale-factor=1")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def class_pixels(png: bytes) -> list[int]:
    """How many pixels of the screenshot have each rate class's colour (within TOLERANCE)."""
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 1, 3).astype(np.int16)
    close = (np.abs(pixels - RATE_CLASS_COLORS[:4].astype(np.int16)[None]) <= TOLERANCE).all(axis=2)
    return close.sum(axis=0).tolist()


def browser(chromium: str, driver: str, profile: Path):
    """Headless Chromium under chromedriver, with a profile of its own in ``profile``: a browser left behind by an
    earlier run (one whose quit went unanswered on a busy machine) holds the default profile, and a new one started
    on that profile would hand its pages to the old one."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(driver), options=options)


def watch(out: Path, episodes: int, timeout_s: float, chromium: str, driver: str) -> str | None:
    """Run, watch and screenshot as the module docstring says; None if it all held, else what failed."""
    web_port, grpc_port = free_port(), free_port()
    run = subprocess.Popen(
        [sys.executable, "-m", "marl_uav.evaluate", "--baseline", "vmr", "--config", "configs/multi_uav.yaml",
         "--episodes", str(episodes), "--rerun", "serve", str(web_port), str(grpc_port)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url, ended = None, False
        for line in run.stderr:
            if "Rerun web viewer: open " in line:
                url = line.split("open ", 1)[1].strip()
            if "The run has ended; its recording is still served" in line:
                ended = True
                break
        if url is None or not ended:
            return f"the run printed {'no viewer URL' if url is None else 'no word that it still serves'} " \
                   f"(exit status {run.wait()})"
        errors: list[str] = []  # the rest of its stderr, read on as it comes so that the pipe never fills
        threading.Thread(target=lambda: errors.extend(run.stderr), daemon=True).start()
        print(f"the run has ended and still serves; viewer: {url}", flush=True)
        from selenium.common.exceptions import WebDriverException
        from urllib3.exceptions import HTTPError

        profile = Path(tempfile.mkdtemp(prefix="web_viewer_chromium_"))
        page = browser(chromium, driver, profile)
        try:
            began = time.monotonic()
            page.set_page_load_timeout(timeout_s)
            page.get(url)
            counts: list[int] = []
            while time.monotonic() - began < timeout_s:
                try:
                    png = page.get_screenshot_as_png()
                except (WebDriverException, HTTPError) as exc:  # a renderer or driver slow to answer (a busy machine)
                    print(f"{time.monotonic() - began:5.1f} s: no screenshot ({str(exc).splitlines()[0]})", flush=True)
                    continue
                counts = class_pixels(png)
                print(f"{time.monotonic() - began:5.1f} s: pixels of the four rate classes {counts}", flush=True)
                if min(counts) >= MIN_PIXELS:
                    out.parent.mkdir(parents=True, exist_ok=True)
                    out.write_bytes(png)
                    break
                time.sleep(1.0)
            else:
                return f"the map did not show the recording within {timeout_s:g} s (class pixels {counts})"
        finally:
            page.quit()
            # A browser that did not answer the quit would live on: every process of this profile is ended.
            subprocess.run(["pkill", "-f", f"user-data-dir={profile}"], check=False)
            shutil.rmtree(profile, ignore_errors=True)
        if run.poll() is not None:
            return f"the run stopped serving by itself (exit status {run.returncode})"
        run.send_signal(signal.SIGINT)
        try:
            status = run.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return f"the run had not stopped serving {timeout_s:g} s after Ctrl-C"
        return None if status == 0 else f"the run exited with status {status}: {''.join(errors)[-2000:]}"
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("rerun-web-viewer.png"), help="where the screenshot goes")
    parser.add_argument("--episodes", type=int, default=40,
                        help="episodes the run evaluates: it must outlast the browser's start (default 40)")
    parser.add_argument("--timeout", type=float, default=90.0, help="seconds to wait for each stage (default 90)")
    parser.add_argument("--chromium", default="/usr/bin/chromium", help="the browser (Debian's chromium)")
    parser.add_argument("--driver", default="/usr/bin/chromedriver", help="its driver (Debian's chromium-driver)")
    args = parser.parse_args(argv)
    failure = watch(args.out, args.episodes, args.timeout, args.chromium, args.driver)
    if failure:
        print(f"FAILED: {failure}", file=sys.stderr)
        return 1
    print(f"the web viewer showed the recording; screenshot in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
