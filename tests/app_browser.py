"""Helpers for the app's tests: start `vidcolor app` on a free local port, drive it with headless Chromium.

The browser is Debian's `chromium` with its `chromedriver` (apt-get install chromium chromium-driver), driven by
selenium with both paths given: nothing is downloaded at run time. Tests skip with the reason when either is
missing.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("VIDCOLOR_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = os.environ.get("VIDCOLOR_CHROMEDRIVER") or shutil.which("chromedriver")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class AppServer:
    """`vidcolor app` in a child process; `url`, `work` (its out=), `seconds_to_page` (start to a usable page)."""

    def __init__(self, work: Path, *overrides: str, timeout_sec: float = 180):
        pytest.importorskip("gradio", reason="the app needs gradio: pip install -e '.[app]'")
        self.port, self.work = free_port(), Path(work)
        self.url = f"http://127.0.0.1:{self.port}/"
        self.log = open(self.work.parent / f"app-{self.port}.log", "w")  # noqa: SIM115 - the server's log, open while it runs
        start = time.perf_counter()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "vidcolor.cli.main", "app", f"app.port={self.port}", f"out={self.work}", *overrides],
            stdout=self.log,
            stderr=subprocess.STDOUT,
        )
        while time.perf_counter() - start < timeout_sec:
            if self.proc.poll() is not None:
                raise RuntimeError(
                    f"vidcolor app exited with {self.proc.returncode}: {Path(self.log.name).read_text()[-2000:]}"
                )
            try:
                with urllib.request.urlopen(self.url + "config", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                time.sleep(0.3)
        else:
            self.close()
            raise RuntimeError(f"vidcolor app did not answer in {timeout_sec} s")
        self.seconds_to_page = time.perf_counter() - start

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.log.close()


def chrome(download_dir: Path):
    """A headless Chromium driven by selenium (skips when chromium, chromedriver or selenium is missing)."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="browser tests need selenium: pip install -e '.[app]'")
    from selenium.webdriver.chrome.service import Service

    if not CHROMIUM or not CHROMEDRIVER:
        pytest.skip(
            "browser tests need Debian's chromium and chromium-driver (apt-get install -y chromium "
            "chromium-driver); not found on PATH"
        )
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--window-size=1400,1700",
        "--disable-extensions",
        "--no-first-run",
        "--disable-background-networking",
        "--mute-audio",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})  # the page's console, for a failing wait's report
    opts.add_experimental_option(
        "prefs", {"download.default_directory": str(download_dir), "download.prompt_for_download": False}
    )
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    driver.set_page_load_timeout(120)
    driver.set_script_timeout(60)
    return driver


def wait_for(predicate, timeout_sec: float = 120, poll_sec: float = 0.5, what: str = "the page", detail=None):
    """predicate() until it returns something truthy (returned), else AssertionError after timeout_sec (with
    detail(), e.g. the element's HTML, when given)."""
    end = time.perf_counter() + timeout_sec
    while time.perf_counter() < end:
        try:
            value = predicate()
        except Exception:  # noqa: BLE001 - elements come and go while Gradio re-renders
            value = None
        if value:
            return value
        time.sleep(poll_sec)
    shown = ""
    if detail is not None:
        try:
            shown = f"; the page shows: {detail()}"
        except Exception as err:  # noqa: BLE001 - a report, not a check
            shown = f"; (could not read the page: {type(err).__name__})"
    raise AssertionError(f"timed out after {timeout_sec} s waiting for {what}{shown}")


def wait_download(folder: Path, name: str, timeout_sec: float = 60) -> Path:
    """The file `name` once the browser has finished downloading it into `folder`."""

    def done():
        path = folder / name
        partial = list(folder.glob("*.crdownload"))
        return path if path.is_file() and not partial else None

    return wait_for(done, timeout_sec, what=f"the download of {name}")
