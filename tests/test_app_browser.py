"""`vidcolor app` in a real browser (headless Debian Chromium through selenium), on davis-mini.

test_browser_track_matches_command: open blackswan, upload its first-frame mask, run 4 frames (adapt: none, as
every test here: the shipped model's default adaptation costs ~80 s a video), wait for the overlay,
download masks.zip and check its PNGs equal `vidcolor track`'s for the same settings byte for byte; a screenshot of
the page after the run is saved (VIDCOLOR_APP_SCREENSHOT=docs/img/app.png writes the README's).
test_browser_brush_rectangle: paint a filled rectangle with the brush and check that the mask the app takes is
that rectangle.
test_browser_mark_follows_tab_and_video_change_clears: the mark setting and the mark tabs follow each other; opening
another video after a run clears the upload, the status, the overlay and the download.
test_browser_runs_tab_says_what_fills_it: the Runs tab's line names `vidcolor eval` and app.runs=.
test_browser_correction_matches_command (issue 30): a correction painted on a later frame, run again, masks.zip
equal to `vidcolor track annotations=DIR` with the zip's given frames, byte for byte.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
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
    wait_for(
        lambda: driver.find_element(By.CSS_SELECTOR, f"[role=option][aria-label='{seq}']"), what=f"{seq} in the list"
    ).click()
    wait_for(lambda: f"{seq}:" in by_css(driver, "#video-info").text, what="the video to open")


def tab(driver, title):
    from selenium.webdriver.common.by import By

    button = wait_for(
        lambda: next(b for b in driver.find_elements(By.CSS_SELECTOR, "button[role=tab]") if b.text.strip() == title),
        what=f"the {title} tab",
    )
    button.click()


def choose_mark(driver, value):
    driver.execute_script("arguments[0].click()", by_css(driver, f"#mark input[value='{value}']"))
    wait_for(lambda: by_css(driver, f"#mark input[value='{value}']").is_selected(), what=f"mark {value}")


def no_adaptation(driver):
    """Adapt: none (the shipped model adapts to each video's first mask by default, ~80 s a video on the CPU
    machine: these tests compare the page with the command at the same settings, adapt=none on both sides)."""
    from selenium.webdriver.common.by import By

    box = by_css(driver, "#adapt input")
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", box)
    box.click()
    wait_for(
        lambda: driver.find_element(By.CSS_SELECTOR, "[role=option][aria-label='none']"), what="adapt: none in the list"
    ).click()
    wait_for(lambda: by_css(driver, "#adapt input").get_attribute("value") == "none", what="adapt: none")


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
    wait_for(
        lambda: browser.find_elements("css selector", "#mask-upload td.filename[aria-label='00000.png']"),
        what="the mask upload",
        detail=lambda: by_css(browser, "#mask-upload").get_attribute("outerHTML")[-1500:],
    )
    assert by_css(browser, "#mark input[value='mask file']").is_selected()
    set_frames(browser, FRAMES)
    no_adaptation(browser)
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
    subprocess.run(
        [
            sys.executable,
            "-m",
            "vidcolor.cli.main",
            "track",
            f"video={davis_root}/JPEGImages/480p/{SEQ}",
            f"mask={mask}",
            f"max_frames={FRAMES}",
            "adapt=none",
            f"out={cli_out}",
        ],
        check=True,
        capture_output=True,
    )
    expected = sorted((cli_out / "masks").glob("*.png"))
    assert len(expected) == FRAMES
    with zipfile.ZipFile(archive) as z:
        got = {Path(n).name: z.read(n) for n in z.namelist() if n.startswith("masks/")}
        assert z.read("given/given.csv") == b"frame,source\n0,first-frame mark\n"
    assert sorted(got) == [p.name for p in expected]
    for png in expected:
        assert got[png.name] == png.read_bytes(), f"{png.name} differs from vidcolor track's"


def paint_rectangle(driver, editor, x0, x1, y0, y1, width=854, height=480):
    """Fill the image rectangle x0..x1, y0..y1 (pixels) with the brush's first colour (object 1) on the image
    editor `editor` (a CSS selector)."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    box = by_css(driver, editor)
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", box)
    canvas = wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, f"{editor} canvas")[-1], what="the canvas")
    zoom = wait_for(lambda: re.search(r"(\d+)%", by_css(driver, editor).text), what="the zoom")
    scale = int(zoom.group(1)) / 100
    rect = canvas.rect
    left, top = (rect["width"] - width * scale) / 2, (rect["height"] - height * scale) / 2

    def at(x, y):  # image pixel -> offset from the canvas centre, in CSS pixels
        return int(left + x * scale - rect["width"] / 2), int(top + y * scale - rect["height"] / 2)

    strokes = ActionChains(driver, duration=0)
    for y in range(y0 + 10, y1 - 9, 15):  # brush radius 12: rows 15 px apart fill it
        strokes.move_to_element_with_offset(canvas, *at(x0 + 10, y)).click_and_hold()
        strokes.move_to_element_with_offset(canvas, *at((x0 + x1) // 2, y))
        strokes.move_to_element_with_offset(canvas, *at(x1 - 10, y)).release()
    strokes.perform()


def test_browser_brush_rectangle(server, browser):
    open_page(browser, server)
    tab(browser, "Paint (colour = object id)")
    x0, x1, y0, y1 = 300, 520, 160, 300  # the rectangle, image pixels
    paint_rectangle(browser, "#editor", x0, x1, y0, y1)
    assert by_css(browser, "#mark input[value='paint']").is_selected()  # the Paint tab set the mark
    by_css(browser, "#check").click()
    info = wait_for(
        lambda: re.search(
            r"object 1: (\d+) px in x (\d+)\.\.(\d+), y (\d+)\.\.(\d+)", by_css(browser, "#mark-info").text
        ),
        what="the mark's description",
    )
    print(info.group(0))
    pixels, bx0, bx1, by0, by1 = map(int, info.groups())
    assert abs(bx0 - x0) <= 6 and abs(bx1 - x1) <= 6 and abs(by0 - y0) <= 6 and abs(by1 - y1) <= 6, info.group(0)
    area = (x1 - x0 + 1) * (y1 - y0 + 1)
    assert 0.85 * area <= pixels <= 1.1 * area, info.group(0)
    assert "object 2" not in by_css(browser, "#mark-info").text


def selected_tab(driver) -> str:
    from selenium.webdriver.common.by import By

    return next(
        b.text.strip()
        for b in by_css(driver, "#mark-tabs").find_elements(By.CSS_SELECTOR, "button[role=tab]")
        if b.get_attribute("aria-selected") == "true"
    )


def test_browser_mark_follows_tab_and_video_change_clears(server, browser, davis_root):
    """A DAVIS video opens on its annotation with the Annotation tab shown; the Paint tab sets the mark to paint
    (the painting is what runs); another video clears the mask upload and every result."""
    open_page(browser, server)
    assert by_css(browser, "#mark input[value='annotation']").is_selected()
    wait_for(lambda: selected_tab(browser) == "Annotation", what="the Annotation tab")
    tab(browser, "Paint (colour = object id)")
    wait_for(lambda: by_css(browser, "#mark input[value='paint']").is_selected(), what="mark: paint")
    choose_mark(browser, "mask file")  # the setting moves the tab too
    wait_for(lambda: selected_tab(browser) == "Mask file", what="the Mask file tab")
    by_css(browser, "#mask-upload input[type=file]").send_keys(
        str(davis_root / "Annotations" / "480p" / SEQ / "00000.png")
    )
    wait_for(lambda: browser.find_elements("css selector", "#mask-upload td.filename"), what="the mask upload")
    set_frames(browser, 3)
    no_adaptation(browser)
    by_css(browser, "#run").click()
    wait_for(lambda: f"Tracked 3 frames of {SEQ}" in by_css(browser, "#status").text, timeout_sec=240, what="the run")
    open_page(browser, server, "kite-surf")
    wait_for(lambda: by_css(browser, "#status").text.strip() == "", what="the status cleared")
    assert not browser.find_elements("css selector", "#mask-upload td.filename"), "blackswan's mask still there"
    assert not browser.find_elements("css selector", "#download a"), "blackswan's masks.zip still offered"
    assert not browser.find_elements("css selector", "#overlay video"), "blackswan's overlay still shown"
    assert by_css(browser, "#mark input[value='annotation']").is_selected()
    assert selected_tab(browser) == "Annotation"


def test_browser_runs_tab_says_what_fills_it(server, browser):
    browser.get(server.url)
    tab(browser, "Runs")
    hint = wait_for(lambda: by_css(browser, "#runs-hint").text, what="the Runs tab's hint")
    assert "vidcolor eval" in hint and "app.runs=" in hint, hint


def settled(driver, css, quiet_sec=1.5, timeout_sec=90):
    """Wait until the image editor `css` shows its image (its zoom) and no pending update (Gradio's "processing"
    mark or its timer, "10.6s") for quiet_sec: strokes made while it loads its value are lost."""
    end, give_up = None, time.perf_counter() + timeout_sec
    while time.perf_counter() < give_up:
        text = by_css(driver, css).text
        busy = not re.search(r"\d+%", text) or bool(re.search(r"processing|\d\.\ds\b", text))
        now = time.perf_counter()
        if busy:
            end = None
        elif end is None:
            end = now + quiet_sec
        elif now >= end:
            return
        time.sleep(0.2)
    raise AssertionError(f"{css} still busy after {timeout_sec} s: {by_css(driver, css).text!r}")


def set_slider(driver, elem_id, value):
    from selenium.webdriver.common.keys import Keys

    box = by_css(driver, f"#{elem_id} input[type=number]")
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", box)
    box.clear()
    box.send_keys(str(value), Keys.TAB)


def test_browser_correction_matches_command(server, browser, davis_root, tmp_path):
    """The issue's test: run blackswan from its annotation, scrub to a later frame, paint a correction there
    (object 1 as a rectangle over the propagated mask, which the rest of the frame keeps), run again, download
    masks.zip: its masks are those of `vidcolor track annotations=DIR` with the same given frames (the zip's
    given/: the first-frame mark and the painting), byte for byte; the painted frame is output as painted."""
    frames, fixed = 4, 2
    open_page(browser, server)
    set_frames(browser, frames)
    no_adaptation(browser)
    by_css(browser, "#run").click()
    wait_for(
        lambda: f"Tracked {frames} frames of {SEQ}" in by_css(browser, "#status").text,
        timeout_sec=240,
        what="the first run",
    )
    first_run = Path(re.search(r"->\s*(\S+)", by_css(browser, "#status").text).group(1).strip("`"))
    wait_for(lambda: by_css(browser, "#suggested input"), what="the suggested frames")
    set_slider(browser, "frame-slider", fixed)
    wait_for(
        lambda: by_css(browser, "#frame-info").text.startswith(f"frame {fixed}: propagated mask"),
        what="the propagated mask of the frame",
        detail=lambda: by_css(browser, "#frame-info").text,
    )
    assert "Fix next:" in by_css(browser, "#frame-info").text
    assert by_css(browser, "#timeline img").get_attribute("src")  # confidence.png: the timeline
    x0, x1, y0, y1 = 380, 560, 140, 300
    settled(browser, "#fix-editor", timeout_sec=240)  # the editor holds the frame and its mask: strokes before lost
    paint_rectangle(browser, "#fix-editor", x0, x1, y0, y1)
    by_css(browser, "#add-fix").click()
    wait_for(
        lambda: f"{fixed} (correction, painted)" in by_css(browser, "#given-info").text,
        what="the correction given",
        detail=lambda: by_css(browser, "#given-info").text,
    )
    by_css(browser, "#rerun").click()
    wait_for(
        lambda: f"masks given on frames 0, {fixed})" in by_css(browser, "#status").text,
        timeout_sec=240,
        what="the second run",
        detail=lambda: by_css(browser, "#status").text,
    )
    if os.environ.get("VIDCOLOR_APP_CORRECTIONS_SCREENSHOT"):  # docs/images/app_corrections.jpg, cropped
        shot = tmp_path / "app_corrections.png"
        settled(browser, "#fix-editor", timeout_sec=300)
        browser.execute_script("arguments[0].scrollIntoView({block: 'start'})", by_css(browser, "#frame-slider"))
        browser.save_screenshot(str(shot))
        shutil.copyfile(shot, os.environ["VIDCOLOR_APP_CORRECTIONS_SCREENSHOT"])
    link = wait_for(lambda: by_css(browser, "#download a[href*='masks.zip']"), what="the masks.zip link")
    browser.execute_script("arguments[0].click()", link)
    archive = wait_download(browser.downloads, "masks.zip")

    given = tmp_path / "given"
    with zipfile.ZipFile(archive) as z:
        z.extractall(tmp_path / "zip")
    shutil.copytree(tmp_path / "zip" / "given", given)
    assert (given / "given.csv").read_text() == f"frame,source\n0,first-frame mark\n{fixed},correction, painted\n"
    from vidcolor.io.images import read_label_png

    painted = read_label_png(given / f"{fixed:05d}.png")
    assert (painted[y0 + 12 : y1 - 12, x0 + 12 : x1 - 12] == 1).all()  # the rectangle, painted
    propagated = read_label_png(first_run / "masks" / f"{fixed:05d}.png")
    kept = propagated.astype(bool)
    kept[y0 - 12 : y1 + 12, x0 - 12 : x1 + 12] = False
    assert kept.any() and (painted[kept] == propagated[kept]).all()  # unpainted pixels keep the shown mask
    assert (read_label_png(tmp_path / "zip" / "masks" / f"{fixed:05d}.png") == painted).all()  # output as given
    cli_out = tmp_path / "cli"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "vidcolor.cli.main",
            "track",
            f"video={davis_root}/JPEGImages/480p/{SEQ}",
            f"annotations={given}",
            f"max_frames={frames}",
            "adapt=none",
            f"out={cli_out}",
        ],
        check=True,
        capture_output=True,
    )
    expected = sorted((cli_out / "masks").glob("*.png"))
    got = sorted((tmp_path / "zip" / "masks").glob("*.png"))
    assert [p.name for p in got] == [p.name for p in expected] and len(expected) == frames
    for mine, theirs in zip(got, expected):
        assert mine.read_bytes() == theirs.read_bytes(), f"{mine.name} differs from vidcolor track's"
