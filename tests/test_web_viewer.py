"""``--rerun serve`` as a user on a headless machine sees it: the web viewer in headless Chromium, opened after the run
has ended, shows the run."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


def _browser_missing() -> str | None:
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    if not (shutil.which(CHROMIUM) and shutil.which(DRIVER)):
        return "Debian's chromium and chromium-driver are not installed (apt-get install chromium chromium-driver)"
    return None


def test_serve_shows_the_whole_run_in_a_browser_opened_after_it_ended_and_stops_at_ctrl_c(tmp_path):
    missing = _browser_missing()
    if missing:
        if os.environ.get("CI"):  # .ci/run installs the browser: its absence there is a broken CI, not a skip
            pytest.fail(missing)
        pytest.skip(missing)
    shot = tmp_path / "viewer.png"
    # Software WebGL on a loaded 2-core machine took 148 s to draw the map (within the default 90 s when idle): the
    # stages' timeout is generous because this test is about what the viewer shows, not how fast.
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "web_viewer.py"), "--out", str(shot),
                           "--chromium", CHROMIUM, "--driver", DRIVER, "--timeout", "300"],
                          capture_output=True, text=True, timeout=1000)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "the web viewer showed the recording" in done.stdout and shot.stat().st_size > 10_000
