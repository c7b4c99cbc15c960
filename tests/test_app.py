"""`vidcolor app` without a browser: which files it reads (path traversal, by name and over HTTP), input errors as
messages in the page, one job at a time and cancelling, brush layers -> masks, the runs tab."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from vidcolor.app import engine, files, marks, runs
from vidcolor.app.jobs import Cancelled, Runner
from vidcolor.errors import InputError
from vidcolor.io.images import DAVIS_PALETTE, write_label_png
from vidcolor.resources import shipped_model

SEQ = "blackswan"


# ---------------------------------------------------------------------------------------------------------------
# files: only the upload area and the configured folders
# ---------------------------------------------------------------------------------------------------------------


def test_inside_refuses_paths_out_of_its_folders(tmp_path):
    root = tmp_path / "videos"
    (root / "a").mkdir(parents=True)
    (root / "a" / "clip.mp4").write_bytes(b"")
    (tmp_path / "secret.txt").write_text("no")
    (root / "link").symlink_to(tmp_path / "secret.txt")
    assert files.inside("a/clip.mp4", [root]) == (root / "a" / "clip.mp4").resolve()
    assert files.inside(root / "a" / "clip.mp4", [tmp_path / "other", root]) == (root / "a" / "clip.mp4").resolve()
    for crafted in (
        "../secret.txt",
        "a/../../secret.txt",
        str(tmp_path / "secret.txt"),
        "/etc/passwd",
        "link",
        str(root) + "/../secret.txt",
    ):
        with pytest.raises(InputError, match="outside the folders"):
            files.inside(crafted, [root])
    with pytest.raises(InputError, match="no folder"):
        files.inside("a/clip.mp4", [])


def test_listed_names_only(davis_root):
    assert SEQ in [v.name for v in files.list_videos(davis_root)]
    video = files.find_video(davis_root, SEQ)
    assert video.mask.name == "00000.png" and video.seq == SEQ
    for crafted in ("../davis-mini", "../../etc", f"{SEQ}/../{SEQ}", "/etc/passwd", "JPEGImages"):
        with pytest.raises(InputError, match="not a video of the app's video folder"):
            files.find_video(davis_root, crafted)


# ---------------------------------------------------------------------------------------------------------------
# the page's handlers, called as Gradio calls them
# ---------------------------------------------------------------------------------------------------------------


@pytest.fixture
def handlers(tmp_path, davis_root):
    gr = pytest.importorskip("gradio", reason="the app needs gradio: pip install -e '.[app]'")
    from vidcolor.app.page import AppConfig, Handlers

    upload = tmp_path / "uploads"
    upload.mkdir()
    h = Handlers(
        AppConfig(work=tmp_path / "work", upload=upload, videos=davis_root, runs=[tmp_path / "runs"], max_frames=60)
    )
    h.gr = gr
    return h


def request(session="test"):
    return SimpleNamespace(session_hash=session)


def opened(h):
    return h.open_listed(SEQ)[0]


def test_handlers_refuse_crafted_names_and_paths(handlers, tmp_path):
    gr = handlers.gr
    with pytest.raises(gr.Error, match="not a video"):
        handlers.open_listed("../../../etc")
    with pytest.raises(gr.Error, match="outside the folders"):
        handlers.open_upload("/etc/hostname")
    video = opened(handlers)
    with pytest.raises(gr.Error, match="outside the folders"):
        handlers.check(video, "mask file", None, str(tmp_path / "uploads" / ".." / "secret.png"))
    with pytest.raises(gr.Error, match="not a run"):
        handlers.show_run("runs/../../etc (sweep)")


def test_bad_input_is_a_message(handlers, tmp_path):
    gr, upload = handlers.gr, tmp_path / "uploads"
    (upload / "notes.mp4").write_text("not a video at all")
    with pytest.raises(gr.Error):
        handlers.open_upload(str(upload / "notes.mp4"))
    video = opened(handlers)
    write_label_png(upload / "small.png", np.ones((10, 12), np.uint8))
    with pytest.raises(gr.Error, match="mask is 12x10 but the video is 854x480"):
        handlers.check(video, "mask file", None, str(upload / "small.png"))
    with pytest.raises(gr.Error, match="Nothing is painted"):
        handlers.check(video, "paint", {"background": None, "layers": [], "composite": None}, None)
    (upload / "broken.ckpt").write_bytes(b"this is not a checkpoint")
    args = (
        video,
        "annotation",
        None,
        None,
        {},
        "checkpoint or export",
        None,
        str(upload / "broken.ckpt"),
        engine.STORED_PRESET,
        3,
        engine.MODEL_ADAPT,
        request(),
    )
    with pytest.raises(gr.Error, match="broken.ckpt"):
        handlers.run(*args, progress=lambda *a, **k: None)
    too_long = (
        video,
        "annotation",
        None,
        None,
        {},
        "shipped model",
        None,
        None,
        engine.STORED_PRESET,
        0,
        engine.MODEL_ADAPT,
        request(),
    )
    with pytest.raises(gr.Error, match="50 frames to track, more than this app's limit of 40"):
        handlers.config.max_frames = 40
        handlers.run(*too_long, progress=lambda *a, **k: None)


def test_points_as_track_points_writes_them(handlers, davis_root, tmp_path):
    video = opened(handlers)
    points = [(400.0, 200.0), (500.5, 150.25)]
    status, overlay, strip, _, _, csv_path, *_ = handlers.run_points(
        video,
        points,
        "identity baseline",
        None,
        None,
        engine.STORED_PRESET,
        3,
        engine.MODEL_ADAPT,
        request(),
        progress=lambda *a, **k: None,
    )
    assert "Tracked 2 point(s)" in status and Path(overlay).is_file() and Path(strip).is_file()
    points_file = Path(csv_path).parents[1] / "points0.csv"
    cli_out = tmp_path / "cli"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "vidcolor.cli.main",
            "track-points",
            f"video={video['path']}",
            f"points={points_file}",
            "method=identity",
            "max_frames=3",
            f"out={cli_out}",
        ],
        check=True,
        capture_output=True,
    )
    assert Path(csv_path).read_bytes() == (cli_out / "points.csv").read_bytes()


# ---------------------------------------------------------------------------------------------------------------
# over HTTP: the file route serves the app's own outputs and nothing by traversal
# ---------------------------------------------------------------------------------------------------------------


def get(url):
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as err:
        return err.code, b""


def test_http_refuses_path_traversal(handlers, tmp_path, davis_root):
    from vidcolor.app.page import build

    secret = tmp_path / "secret.txt"
    secret.write_text("top secret")
    work = handlers.config.work
    (work / "jobs").mkdir(parents=True)
    (work / "jobs" / "served.txt").write_text("an output")
    page = build(handlers.config)
    page.launch(
        server_name="127.0.0.1", server_port=None, prevent_thread_lock=True, allowed_paths=[str(work)], quiet=True
    )
    try:
        base = page.local_url.rstrip("/") + "/gradio_api/file="
        status, body = get(base + str(work / "jobs" / "served.txt"))
        assert status == 200 and body == b"an output"  # the route works: the refusals below mean something
        mask = davis_root / "Annotations" / "480p" / SEQ / "00000.png"
        for crafted in (
            f"{work}/jobs/../../secret.txt",
            f"{work}/jobs/..%2F..%2Fsecret.txt",
            f"{work}/%2E%2E/secret.txt",
            str(secret),
            "/etc/passwd",
            "../../../../etc/passwd",
            str(mask),
            f"{work}/../{mask.relative_to('/')}",
        ):
            status, body = get(base + crafted)
            assert status != 200 and b"top secret" not in body, crafted
        # a crafted call of the upload handler naming a file that was never uploaded
        api = page.local_url.rstrip("/") + "/gradio_api/call/open_upload"
        payload = json.dumps({"data": [{"path": str(secret), "meta": {"_type": "gradio.FileData"}}]}).encode()
        req = urllib.request.Request(api, data=payload, headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            event = json.loads(r.read())["event_id"]
        with urllib.request.urlopen(f"{api}/{event}", timeout=60) as r:
            stream = r.read().decode()
        assert "event: error" in stream and "top secret" not in stream, stream
    finally:
        page.close()


# ---------------------------------------------------------------------------------------------------------------
# jobs, marks, runs
# ---------------------------------------------------------------------------------------------------------------


def test_one_job_at_a_time_and_cancel():
    runner, spans, started = Runner(), [], threading.Event()

    def work(check, name, loops=20):
        t0 = time.perf_counter()
        started.set()
        for _ in range(loops):
            check()
            time.sleep(0.02)
        spans.append((name, t0, time.perf_counter()))
        return name

    threads = [threading.Thread(target=runner.run, args=(f"page{i}", lambda c, i=i: work(c, i))) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    (_, a0, a1), (_, b0, b1) = sorted(spans, key=lambda s: s[1])
    assert a1 <= b0, "two jobs ran at once"

    errors = []

    def cancelled(owner, fn):
        try:
            runner.run(owner, fn)
        except Cancelled as err:
            errors.append(str(err))

    def busy(check):  # never calls check(): stopped in its thread
        started.set()
        end = time.perf_counter() + 30
        while time.perf_counter() < end:
            sum(range(100))
        return "finished"

    for fn in (lambda c: work(c, "slow", loops=1500), busy):
        started.clear()
        t = threading.Thread(target=cancelled, args=("page", fn))
        t0 = time.perf_counter()
        t.start()
        started.wait(10)
        assert runner.cancel("page")
        t.join(10)
        assert not t.is_alive() and time.perf_counter() - t0 < 10
    assert len(errors) == 2  # both stopped: the frame loop and the job that never calls check()
    assert not runner.cancel("page") and not runner.busy()


def test_brush_layers_to_mask():
    size = (40, 60)
    layer = np.zeros((*size, 4), np.uint8)
    layer[5:15, 10:30, :3] = DAVIS_PALETTE[2]
    layer[5:15, 10:30, 3] = 255
    layer[5:15, 30, :3], layer[5:15, 30, 3] = DAVIS_PALETTE[2], 60  # faint edge: not painted
    over = np.zeros((*size, 4), np.uint8)
    over[10:20, 20:40, :3] = np.clip(DAVIS_PALETTE[1].astype(int) + 9, 0, 255)  # near id 1's colour
    over[10:20, 20:40, 3] = 200
    mask = marks.layers_to_mask([layer, over], size)
    expected = np.zeros(size, np.uint8)
    expected[5:15, 10:30] = 2
    expected[10:20, 20:40] = 1
    np.testing.assert_array_equal(mask, expected)
    assert marks.describe(mask).startswith("object 1: 200 px in x 20..39, y 10..19")
    with pytest.raises(InputError, match="painted layer is 60x40 but the video is 61x40"):
        marks.layers_to_mask([layer], (40, 61))


def test_correction_edits_the_shown_mask():
    base = np.zeros((20, 30), np.uint8)
    base[2:10, 2:10] = 1
    layer = np.zeros((20, 30, 4), np.uint8)
    layer[5:8, 5:8] = (0, 0, 0, 255)  # black: taken off the mask
    layer[12:15, 20:25] = (*DAVIS_PALETTE[3], 200)  # a new object 3
    layer[0:2, 0:2] = (*DAVIS_PALETTE[2], 60)  # faint: not painted
    expected = base.copy()
    expected[5:8, 5:8] = 0
    expected[12:15, 20:25] = 3
    np.testing.assert_array_equal(marks.layers_to_edit([layer], base), expected)
    assert (
        marks.is_painted([layer])
        and not marks.is_painted([np.zeros((20, 30, 4), np.uint8)])
        and not marks.is_painted(None)
    )
    assert marks.edit_colors()[-1] == "rgb(0, 0, 0)" and marks.edit_colors()[:-1] == marks.brush_colors()


def write_run(folder: Path, name: str, j: float, overrides=()):
    (folder / "davis" / "overlays").mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({"name": name, "tasks": {"davis": {"J&F-Mean": j}}}))
    per_object = {f"{SEQ}_1": {"J": j, "F": j + 0.1}, "dog_1": {"J": 0.2, "F": 0.4}, "dog_2": {"J": 0.4, "F": 0.6}}
    (folder / "davis" / "metrics.json").write_text(json.dumps({"per_object": per_object}))
    from vidcolor.io.images import write_rgb

    write_rgb(folder / "davis" / "overlays" / f"{SEQ}.png", np.zeros((4, 6, 3), np.uint8))
    write_rgb(folder / "davis" / "j_over_time.png", np.zeros((4, 6, 3), np.uint8))
    if overrides:
        (folder / ".hydra").mkdir()
        (folder / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))


def test_runs_and_sweeps(tmp_path):
    root = tmp_path / "eval"
    write_run(root / "2026-01-01_10-00-00", "pointer", 0.5)
    for job, t in enumerate((0.25, 0.5)):
        write_run(
            tmp_path / "multi" / "2026-01-02" / str(job),
            "pointer",
            0.3 + job / 10,
            [f"propagator.temperature={t}", "tasks=[davis]"],
        )
    (tmp_path / "multi" / "2026-01-02" / "multirun.yaml").write_text("hydra: {}\n")
    found = runs.find_runs([root, tmp_path / "multi", tmp_path / "missing"])
    labels = [f.label for f in found]
    assert labels == [
        "eval/2026-01-01_10-00-00",
        "multi/2026-01-02 (sweep)",
        "multi/2026-01-02/0",
        "multi/2026-01-02/1",
    ]
    view = runs.view_run(runs.pick([root, tmp_path / "multi"], labels[0]).path)
    assert view.headline == [["davis", "J&F-Mean", 0.5]]
    assert view.sequences == [[SEQ, 1, 0.5, 0.6, 0.55], ["dog", 2, 0.3, 0.5, 0.4]]
    assert [c for _, c in view.overlays] == [SEQ] and view.j_over_time and view.per_attribute is None
    sweep = runs.view_sweep(runs.pick([root, tmp_path / "multi"], labels[1]).path)
    columns, rows = sweep.sweep
    assert columns[:2] == ["job", "setting"] and [r[1] for r in rows] == [
        "propagator.temperature=0.25",
        "propagator.temperature=0.5",
    ]
    with pytest.raises(InputError, match="not a run"):
        runs.pick([root], "eval/../multi/2026-01-02 (sweep)")


def test_settings_make_the_model_the_command_line_makes():
    """The page's settings become the API's model (`engine.model_of`, no override strings): the same propagator,
    adaptation and method as `vidcolor track` with the command line those settings stand for."""
    from vidcolor.api import Model
    from vidcolor.config import compose

    def command(*said):
        return Model.from_config(compose("track", ["video=v.mp4", *said]), list(said))

    for settings, said in (
        (engine.Settings(), []),
        (engine.Settings("random weights", preset="crw"), ["ckpt=random", "propagator=crw"]),
        (engine.Settings(adapt="first_mask"), ["adapt=first_mask"]),
        (engine.Settings(preset="paper", adapt="none"), ["propagator=paper", "adapt=none"]),
    ):
        got, want = engine.model_of(settings), command(*said)
        assert (got.method, got.propagator, got.adaptation) == (want.method, want.propagator, want.adaptation), said
    ckpt = engine.model_of(engine.Settings("checkpoint or export", ckpt=str(shipped_model())))
    assert ckpt.propagator == command().propagator
    for name in ("flow", "identity"):
        baseline = engine.model_of(engine.Settings(f"{name} baseline", preset="crw"))  # a baseline: no preset
        assert baseline.method == name and baseline.embedder is None
    for bad, match in (
        (engine.Settings("magic"), "unknown embedder"),
        (engine.Settings(preset="fast"), "preset"),
        (engine.Settings("checkpoint or export"), "choose a checkpoint"),
        (engine.Settings(adapt="everything"), "unknown adaptation"),
    ):
        with pytest.raises(InputError, match=match):
            bad.check()


# ---------------------------------------------------------------------------------------------------------------
# what the page shows belongs to the open video; the mark follows the tab; the Runs tab says what fills it
# ---------------------------------------------------------------------------------------------------------------


def no_progress(*args, **kwargs):
    return None


def identity_run(h, video, given=None, frames=3, session="test", mark="annotation", editor=None):
    return h.run(
        video,
        mark,
        editor,
        None,
        given or {},
        "identity baseline",
        None,
        None,
        engine.STORED_PRESET,
        frames,
        engine.MODEL_ADAPT,
        request(session),
        progress=no_progress,
    )


def test_opening_another_video_clears_every_panel(handlers, davis_root):
    gr = handlers.gr
    from vidcolor.app.page import NO_RUN

    first = handlers.open_listed(SEQ, request())
    blackswan = first[0]
    shown = identity_run(handlers, blackswan)
    assert shown[0].startswith(f"Tracked 3 frames of {SEQ}") and shown[7]["token"] == blackswan["token"]
    given = {2: ("x.png", "correction, painted")}
    opened = handlers.open_listed("kite-surf", request())
    kite = opened[0]
    assert kite["name"] == "kite-surf" and kite["token"] != blackswan["token"]
    # the mark (its annotation) and its tab, then: the mask upload, status, overlay, strip, J&F, J plot, download,
    # mask.png, the mark's preview and its line, the given frames, the last job, the slider, the frame, its line,
    # the correction editor and upload, the given line, the suggested frames, the timeline: all reset
    assert opened[4]["value"] == "annotation"
    assert opened[6].selected == "annotation"  # the Annotation tab open with it
    assert opened[7].shape[:2] == tuple(kite["size"])  # kite-surf's annotation, not blackswan's
    mask_file, *results, preview, preview_line = opened[8:18]
    assert mask_file is None and preview is None and preview_line == "" and all(not r for r in results), results
    kept_given, last, slider, frame, frame_line, fix, fix_file, given_line, suggested, timeline = opened[18:]
    assert kept_given == {} and last is None and slider["value"] == 0 and slider["maximum"] == kite["frames"] - 1
    assert frame_line == NO_RUN and fix_file is None and suggested["choices"] == [] and timeline is None
    assert "frames 0 (the first-frame mark)." in given_line
    # the frame view is kite-surf's, with no mask of blackswan's run on it
    from vidcolor.app.corrections import frame_at

    view, line, _ = handlers.show_frame(kite, shown[7], given, 1)
    np.testing.assert_array_equal(view, frame_at(kite["path"], 1))
    assert line == f"frame 1: {NO_RUN}"
    # blackswan's job ending after kite-surf was opened: only its status line, no panel of blackswan's
    late = identity_run(handlers, blackswan)
    assert "not shown: another video is open now" in late[0]
    assert all(r == gr.update() for r in late[1:]), late[1:]
    handlers.open_listed(None, request())  # the list cleared: no video open
    assert "not shown" in identity_run(handlers, kite)[0]


def test_paint_with_another_mark_is_said_not_ignored(handlers, monkeypatch):
    from vidcolor.app import page

    said = []
    monkeypatch.setattr(page.gr, "Warning", lambda message, *a, **k: said.append(message))
    video = opened(handlers)
    layer = np.zeros((*video["size"], 4), np.uint8)
    layer[100:200, 300:400] = (*DAVIS_PALETTE[1], 255)
    editor = {"background": None, "layers": [layer], "composite": None}
    identity_run(handlers, video, editor=editor)  # mark: the annotation; the painting is said
    assert said and "painting on the first frame is not used" in said[0] and "Paint tab" in said[0]
    said.clear()
    status = identity_run(handlers, video, editor=editor, mark="paint")[0]
    assert not said and status.startswith("Tracked 3 frames")
    mask = np.asarray(page.corrections.read_mask(Path(status.split("`")[1]) / "masks" / "00000.png"))
    assert (mask[100:200, 300:400] == 1).all() and mask.sum() == 100 * 100  # the painting was tracked


def test_runs_tab_says_what_fills_it(handlers, tmp_path):
    hint = handlers.runs_hint()
    assert "No evaluation run yet" in hint and "vidcolor eval 'tasks=[davis]'" in hint and "app.runs=" in hint
    assert str(tmp_path / "runs") in hint
    write_run(tmp_path / "runs" / "2026-01-01_10-00-00", "pointer", 0.5)
    assert handlers.runs_hint().startswith("1 run(s) and sweep(s) found in")


# ---------------------------------------------------------------------------------------------------------------
# corrections: scrub, see the propagated mask, give a later frame's mask, run again as `track annotations=DIR`
# ---------------------------------------------------------------------------------------------------------------


def test_correction_on_a_later_frame_runs_as_track_annotations(handlers, davis_root, tmp_path, monkeypatch):
    import zipfile

    from vidcolor.app import page

    gr = handlers.gr
    video = opened(handlers)
    shown = identity_run(handlers, video, frames=5)
    last = shown[7]
    view, line, fix = handlers.show_frame(video, last, {}, 3)
    assert line.startswith("frame 3: propagated mask of the last run: object 1:")
    assert view.shape == (*video["size"], 3)
    with pytest.raises(gr.Error, match="Nothing is painted on frame 3"):
        handlers.add_correction(video, 3, fix, None, {}, last)
    with pytest.raises(gr.Error, match="Frame 0 is the first-frame mark"):
        handlers.add_correction(video, 0, fix, None, {}, last)
    layer = np.zeros((*video["size"], 4), np.uint8)
    layer[50:150, 60:260] = (*DAVIS_PALETTE[2], 255)  # a second object, from frame 3 on
    layer[300:340, 200:240] = (0, 0, 0, 255)  # black: background
    said = []
    monkeypatch.setattr(page.gr, "Warning", lambda message, *a, **k: said.append(message))
    handlers.unsaved_correction(video, 3, fix)  # the editor as it opened: nothing to say
    handlers.unsaved_correction(video, 3, {**fix, "layers": [layer]})
    assert len(said) == 1 and "painting on frame 3 is not given" in said[0]
    given, line, *_, fresh = handlers.add_correction(video, 3, {**fix, "layers": [layer]}, None, {}, last)
    handlers.unsaved_correction(video, 3, fresh)  # given: the editor opens clean again
    assert len(said) == 1 and fresh["layers"] == []
    assert list(given) == [3] and "3 (correction, painted)" in line
    assert "given (correction, painted)" in handlers.show_frame(video, last, given, 3)[1]
    status, *_rest = again = identity_run(handlers, video, given=given, frames=5)
    assert "masks given on frames 0, 3" in status
    out = Path(status.split("`")[1])
    masks = engine.read_masks(out)
    expected = engine.read_masks(last["out"])[3]  # the shown (propagated) mask, edited
    expected[50:150, 60:260] = 2
    expected[300:340, 200:240] = 0
    assert expected[300:340, 200:240].size and engine.read_masks(last["out"])[3][300:340, 200:240].any()
    np.testing.assert_array_equal(masks[3], expected)  # a given frame is output as given
    np.testing.assert_array_equal(masks[4], expected)  # identity: the nearest earlier given frame
    with zipfile.ZipFile(again[5]) as z:
        names = z.namelist()
        record = z.read("given/given.csv").decode()
    assert [n for n in names if n.startswith("masks/")] == [f"masks/{t:05d}.png" for t in range(5)]
    assert {"given/00000.png", "given/00003.png"} <= set(names)  # identity: no confidence.csv
    assert record == "frame,source\n0,first-frame mark\n3,correction, painted\n"
    # the command with the job's given/ folder writes the same masks, byte for byte
    cli_out = tmp_path / "cli"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "vidcolor.cli.main",
            "track",
            f"video={video['path']}",
            f"annotations={out.parent / 'given'}",
            "method=identity",
            "max_frames=5",
            f"out={cli_out}",
        ],
        check=True,
        capture_output=True,
    )
    for t in range(5):
        assert (out / "masks" / f"{t:05d}.png").read_bytes() == (cli_out / "masks" / f"{t:05d}.png").read_bytes()
    # removing it: the next run is the first-frame mark's alone
    given, line = handlers.remove_correction(video, 3, given)
    assert given == {} and "frames 0 (the first-frame mark)." in line
