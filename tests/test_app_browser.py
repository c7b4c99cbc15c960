"""`vidcolor app` in a real browser (headless Debian Chromium through selenium), on davis-mini.

test_browser_track_matches_command: open blackswan, upload its first-frame mask, run 4 frames, wait for the overlay,
download masks.zip and check its PNGs equal `vidcolor track`'s for the same settings byte for byte; a screenshot of
the page after the run is saved (VIDCOLOR_APP_SCREENSHOT=docs/img/app.png writes the README's).
test_browser_brush_rectangle: paint a filled rectangle with the brush and check that the mask the app takes is
that rectangle.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from app_browser import AppServer, chrome, wait_download, wait_for

pytestmark = pytest.mark.shared_data

SEQ = "blackswan"
FRAMES = 4


@pytest.fixture(scope="module")
def server(davis_root, tmp_path_factory):
    app = AppServer(tmp_path_factory.mktemp("app") / "out", f"app.videos={davis_root}")
    print(f"vidcolor app: usable page after {app.seconds_to_page:.1f} s")
    yield app
    app.close()


@pytest.fixture
def browser(tmp_path):
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    driver = chrome(downloads)
    driver.downloads = downloads
    yield driver
    driver.quit()


def by_css(driver, css):
    from selenium.webdriver.common.by import By

    return driver.find_element(By.CSS_SELECTOR, css)


def open_page(driver, server, seq=SEQ):
    from selenium.webdriver.common.by import By

    driver.get(server.url)
    wait_for(lambda: by_css(driver, "#video-list input"), what="the video list").click()
    wait_for(lambda: driver.find_element(By.CSS_SELECTOR, f"[role=option][aria-label='{seq}']"),
             what=f"{seq} in the list").click()
    wait_for(lambda: f"{seq}:" in by_css(driver, "#video-info").text, what="the video to open")


def tab(driver, title):
    from selenium.webdriver.common.by import By

    button = wait_for(lambda: next(b for b in driver.find_elements(By.CSS_SELECTOR, "button[role=tab]")
                                   if b.text.strip() == title), what=f"the {title} tab")
    button.click()


def choose_mark(driver, value):
    driver.execute_script("arguments[0].click()", by_css(driver, f"#mark input[value='{value}']"))
    wait_for(lambda: by_css(driver, f"#mark input[value='{value}']").is_selected(), what=f"mark {value}")


def set_frames(driver, n):
    box = by_css(driver, "#frames input")
    box.clear()
    box.send_keys(str(n))


def test_browser_track_matches_command(server, browser, davis_root, tmp_path):
    mask = davis_root / "Annotations" / "480p" / SEQ / "00000.png"
    open_page(browser, server)
    tab(browser, "Mask file")
    by_css(browser, "#mask-upload input[type=file]").send_keys(str(mask))
    # the uploaded file's row (its name is two spans, "00000" and ".png": the element's rendered text is not always
    # "00000.png", which made this wait time out in about half the runs although the upload was there)
    wait_for(lambda: browser.find_elements("css selector", "#mask-upload td.filename[aria-label='00000.png']"),
             what="the mask upload", detail=lambda: by_css(browser, "#mask-upload").get_attribute("outerHTML")[-1500:])
    assert by_css(browser, "#mark input[value='mask file']").is_selected()
    set_frames(browser, FRAMES)
    by_css(browser, "#run").click()
    wait_for(lambda: by_css(browser, "#overlay video").get_attribute("src"), timeout_sec=240, what="the overlay")
    link = wait_for(lambda: by_css(browser, "#download a[href*='masks.zip']"), what="the masks.zip link")
    status = by_css(browser, "#status").text
    assert f"Tracked {FRAMES} frames of {SEQ}" in status, status
    assert "J&F" in by_css(browser, "#figures").text
    shot = tmp_path / "app.png"
    browser.save_screenshot(str(shot))
    if os.environ.get("VIDCOLOR_APP_SCREENSHOT"):
        shutil.copyfile(shot, os.environ["VIDCOLOR_APP_SCREENSHOT"])
    link.click()
    archive = wait_download(browser.downloads, "masks.zip")

    cli_out = tmp_path / "cli"
    subprocess.run([sys.executable, "-m", "vidcolor.cli.main", "track", f"video={davis_root}/JPEGImages/480p/{SEQ}",
                    f"mask={mask}", f"max_frames={FRAMES}", f"out={cli_out}"], check=True, capture_output=True)
    expected = sorted((cli_out / "masks").glob("*.png"))
    assert len(expected) == FRAMES
    with zipfile.ZipFile(archive) as z:
        got = {Path(n).name: z.read(n) for n in z.namelist()}
    assert sorted(got) == [p.name for p in expected]
    for png in expected:
        assert got[png.name] == png.read_bytes(), f"{png.name} differs from vidcolor track's"


def test_browser_brush_rectangle(server, browser):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    open_page(browser, server)
    tab(browser, "Paint (colour = object id)")
    canvas = wait_for(lambda: browser.find_elements(By.CSS_SELECTOR, "#editor canvas")[-1], what="the canvas")
    zoom = wait_for(lambda: re.search(r"(\d+)%", by_css(browser, "#editor").text), what="the zoom")
    scale = int(zoom.group(1)) / 100
    width, height = 854, 480
    rect = canvas.rect
    left, top = (rect["width"] - width * scale) / 2, (rect["height"] - height * scale) / 2

    def at(x, y):  # image pixel -> offset from the canvas centre, in CSS pixels
        return int(left + x * scale - rect["width"] / 2), int(top + y * scale - rect["height"] / 2)

    x0, x1, y0, y1 = 300, 520, 160, 300  # the rectangle, image pixels
    strokes = ActionChains(browser, duration=0)
    for y in range(y0 + 10, y1 - 9, 15):  # brush radius 12: rows 15 px apart fill it
        strokes.move_to_element_with_offset(canvas, *at(x0 + 10, y)).click_and_hold()
        strokes.move_to_element_with_offset(canvas, *at((x0 + x1) // 2, y))
        strokes.move_to_element_with_offset(canvas, *at(x1 - 10, y)).release()
    strokes.perform()
    choose_mark(browser, "paint")  # blackswan opens on its annotation
    by_css(browser, "#check").click()
    info = wait_for(lambda: re.search(r"object 1: (\d+) px in x (\d+)\.\.(\d+), y (\d+)\.\.(\d+)",
                                      by_css(browser, "#mark-info").text), what="the mark's description")
    print(info.group(0))
    pixels, bx0, bx1, by0, by1 = map(int, info.groups())
    assert abs(bx0 - x0) <= 6 and abs(bx1 - x1) <= 6 and abs(by0 - y0) <= 6 and abs(by1 - y1) <= 6, info.group(0)
    area = (x1 - x0 + 1) * (y1 - y0 + 1)
    assert 0.85 * area <= pixels <= 1.1 * area, info.group(0)
    assert "object 2" not in by_css(browser, "#mark-info").text
