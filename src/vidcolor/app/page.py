"""The page of `vidcolor app` (Gradio): a Track tab (open a video, mark its first frame, run, look, download;
then scrub to any frame, see its propagated mask, paint or upload a correction there and run again with every
given frame kept) and a Runs tab (browse `vidcolor eval` runs and sweeps). Handlers turn input errors into messages
in the page (`gr.Error`); all library work goes through `vidcolor.app.engine`, all file access through
`vidcolor.app.files`, the given frames of a job through `vidcolor.app.corrections`.

What the page shows belongs to the open video: opening another clears every panel (results, the first-frame mark,
the corrections), and a job's results are shown only while the video it ran on is still open (`Handlers._current`).
The mark setting and the mark tabs follow each other, and a painting a job does not use is said, never dropped
silently.
"""

# Function-local imports: the drawing and image modules only when a handler needs them.

from __future__ import annotations

import html
import itertools
import logging
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import gradio as gr
import numpy as np

from vidcolor.app import corrections, engine, files, marks, runs
from vidcolor.app.jobs import Cancelled, Runner
from vidcolor.errors import InputError, VidcolorError, first_line

log = logging.getLogger(__name__)

MARKS = ("paint", "mask file", "annotation", "points")
# a job's outputs: status, overlay, strip, J&F, J plot, download, first-frame mask, then the corrections' (the last
# job, the given frames' line, the suggested frames, the timeline)
RESULTS = 7
CORRECTION_OUTPUTS = 4
# what a job handler answers when its job was cancelled: the status line, every result cleared, the corrections kept
CANCELLED = ("Cancelled.", None, None, "", None, None, None, *[gr.update()] * CORRECTION_OUTPUTS)
NO_RUN = "No run yet: Run to see the propagated mask of every frame here."


@dataclass
class AppConfig:
    work: Path  # job folders (jobs/<n>/)
    upload: Path  # the upload area (Gradio's)
    videos: Path | None = None  # a folder of videos or a DAVIS root
    runs: list[Path] = field(default_factory=list)
    models: list[Path] = field(default_factory=list)
    max_frames: int = 300  # longer jobs are refused
    davis_resolution: str = "480p"


def paint_editor(colors: list[str], label: str, elem_id: str) -> gr.ImageEditor:
    """A frame to paint object ids on: RGBA numpy out, no sources or transforms, one layer, the fixed `colors`."""
    return gr.ImageEditor(
        type="numpy",
        image_mode="RGBA",
        format="png",
        sources=(),
        transforms=(),
        layers=False,
        brush=gr.Brush(colors=colors, color_mode="fixed", default_size=12),
        label=label,
        elem_id=elem_id,
    )


def user_error(err: Exception) -> gr.Error:
    """An input problem as a message in the page (one line, no traceback; the page shows it as HTML: escaped).
    Anything else (a bug, the machine) is a line too, naming its type, never a bare "Error"; it is logged whole."""
    if isinstance(err, gr.Error):
        return err
    line = first_line(err)
    if not isinstance(err, VidcolorError):
        log.error("unexpected error in the page", exc_info=err)
        line = f"{type(err).__name__}: {line}" if line != type(err).__name__ else line
    return gr.Error(html.escape(line), print_exception=False)


class Handlers:
    """The page's callbacks over one AppConfig; one Runner: one tracking job at a time."""

    def __init__(self, config: AppConfig):
        self.config = config
        self.runner = Runner()
        self._jobs = itertools.count(1)
        self._current: dict[str, str | None] = {}  # page (session) -> the token of the video it has open

    # -- opening a video --------------------------------------------------------------------------------------
    def video_names(self) -> list[str]:
        return [v.name for v in files.list_videos(self.config.videos, self.config.davis_resolution)]

    def uploaded(self, path) -> Path:
        """An upload's path, refused unless it lies in the upload area."""
        return files.inside(path, [self.config.upload])

    def open_listed(self, name, request: gr.Request = None):
        if not name:
            return self._nothing(request)
        try:
            video = files.find_video(self.config.videos, name, self.config.davis_resolution)
            return self._opened(video, request)
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err

    def open_upload(self, upload, request: gr.Request = None):
        if upload is None:
            return self._nothing(request)
        try:
            path = self.uploaded(upload)
            return self._opened(files.Video(path.name, path), request)
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err

    def _nothing(self, request=None):
        self._current[session(request)] = None  # no video open: no job's results are shown
        return (
            None,
            "Open a video: pick one or upload one.",
            None,
            None,
            gr.update(),
            [],
            gr.update(),
            None,
            *self._cleared(None, 1),
        )

    def _opened(self, video: files.Video, request=None):
        """A video opened: its state (with a token of this opening) and every panel of the page refreshed for it:
        the first frame in the editor and the points image, the mark (its annotation on a DAVIS video, else paint)
        and its tab, and the results, the first-frame mark's preview, the corrections and the timeline cleared."""
        from vidcolor.viz.overlay import overlay

        frame = engine.first_frame(video.path)  # H W 3
        count = engine.probe_frames(video.path)
        state = dict(
            path=str(video.path),
            name=video.name,
            mask=str(video.mask) if video.mask else None,
            davis_root=str(video.davis_root) if video.davis_root else None,
            seq=video.seq,
            size=frame.shape[:2],
            frames=count,
            token=uuid.uuid4().hex[:12],
        )
        self._current[session(request)] = state["token"]
        info = f"**{video.name}**: {count} frames, {frame.shape[1]}x{frame.shape[0]}"
        if video.mask:
            info += "; its first-frame annotation is available (mark: annotation)"
        if video.davis_root:
            info += "; ground truth: J&F is scored after the run"
        editor = {"background": frame, "layers": [], "composite": frame}
        chosen = "annotation" if video.mask else "paint"
        annotation = overlay(frame, engine.check_mask(video.mask, video.path)) if video.mask else None
        return (
            state,
            info,
            editor,
            frame,
            gr.update(value=chosen),
            [],
            gr.Tabs(selected=chosen),
            annotation,
            *self._cleared(frame, count),
        )

    @staticmethod
    def _cleared(frame, count: int) -> tuple:
        """What opening a video resets: the mask upload, the job's results, the first-frame mark's preview, the
        corrections (given frames, the last job, the frame slider at 0, its view, the correction editor and upload,
        the suggested frames, the timeline)."""
        fix = {"background": frame, "layers": [], "composite": frame} if frame is not None else None
        results = (None, "", None, None, "", None, None, None, None, "")  # mask file, 7 results, preview, its line
        return (
            *results,
            {},
            None,
            gr.update(value=0, minimum=0, maximum=max(count - 1, 1)),
            frame,
            NO_RUN if frame is not None else "",
            fix,
            None,
            given_line({}, None),
            gr.update(choices=[], value=None),
            None,
        )

    # -- marking the first frame ------------------------------------------------------------------------------
    def click(self, video, points, evt: gr.SelectData):
        from vidcolor.viz.skeleton import draw_tracks

        if not video:
            raise gr.Error("Open a video first.", print_exception=False)
        points = marks.clicked(points, evt.index)
        frame = engine.first_frame(video["path"])
        xy = np.asarray(points, np.float64).reshape(1, -1, 2)
        drawn = draw_tracks(frame[None], xy, trail=1, radius=4)[0] if points else frame
        return points, drawn, f"{len(points)} point(s): " + ", ".join(f"({x:.0f}, {y:.0f})" for x, y in points)

    def clear_points(self, video):
        return [], engine.first_frame(video["path"]) if video else None, "no points"

    def first_mask(self, video, mark, editor, mask_file, folder: Path) -> Path:
        """The first-frame mask of the chosen mark, checked as `track` checks it, as folder/mask.png. A painting
        that another mark leaves unused is said (a warning), never dropped silently."""
        if not video:
            raise gr.Error("Open a video first.", print_exception=False)
        dest = folder / "mask.png"
        if mark != "paint" and marks.layers_to_mask((editor or {}).get("layers") or [], tuple(video["size"])).any():
            gr.Warning(
                f"The painting on the first frame is not used: the mark is {mark!r}. Choose the Paint tab "
                "(mark: paint) to track the painting."
            )
        if mark == "annotation":
            if not video["mask"]:
                raise gr.Error(
                    f"{video['name']} has no first-frame annotation; paint or upload a mask", print_exception=False
                )
            shutil.copyfile(video["mask"], dest)
        elif mark == "mask file":
            if mask_file is None:
                raise gr.Error(
                    "Upload the first frame's mask (a palette or gray PNG of object ids).", print_exception=False
                )
            shutil.copyfile(self.uploaded(mask_file), dest)
        elif mark == "paint":
            layers = (editor or {}).get("layers") or []
            ids = marks.layers_to_mask(layers, tuple(video["size"]))
            if not ids.any():
                raise gr.Error(
                    "Nothing is painted: paint at least one object on the first frame (or choose another mark).",
                    print_exception=False,
                )
            engine.write_mask(dest, ids)
        else:
            raise gr.Error(f"mark {mark!r} is for points; use Run points", print_exception=False)
        engine.check_mask(dest, video["path"])
        return dest

    def check(self, video, mark, editor, mask_file):
        from vidcolor.viz.overlay import overlay

        try:
            folder = self._job_folder()
            mask_path = self.first_mask(video, mark, editor, mask_file, folder)
            mask = engine.check_mask(mask_path, video["path"])
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err
        return overlay(engine.first_frame(video["path"]), mask), str(mask_path), marks.describe(mask)

    # -- running ----------------------------------------------------------------------------------------------
    def settings(self, embedder, model, model_upload, preset, frames, adapt=engine.MODEL_ADAPT) -> engine.Settings:
        ckpt = None
        if embedder == "checkpoint or export":
            if model_upload is not None:
                ckpt = str(self.uploaded(model_upload))
            elif model:
                ckpt = str(files.inside(model, self.config.models))
        return engine.Settings(embedder, ckpt, preset, int(frames) if frames else None, adapt or engine.MODEL_ADAPT)

    def _job_folder(self) -> Path:
        """A new job folder ``<work>/jobs/<n>``: the next number no earlier run of the app (a restart with the same
        work folder, another app beside it) has taken."""
        jobs = self.config.work / "jobs"
        while True:
            folder = jobs / f"{next(self._jobs):04d}"
            try:
                folder.mkdir(parents=True, exist_ok=False)
                return folder
            except FileExistsError:
                continue  # an earlier run's job: the next number
            except OSError as err:
                raise InputError(
                    f"{folder}: cannot make the job folder ({err.strerror or type(err).__name__}); "
                    "free space or start the app with another out="
                ) from err

    def _refuse_long(self, video, settings: engine.Settings) -> None:
        count = min(video["frames"], settings.max_frames) if settings.max_frames else video["frames"]
        if count > self.config.max_frames:
            raise gr.Error(
                f"{video['name']}: {count} frames to track, more than this app's limit of "
                f"{self.config.max_frames} (app.max_frames); set Frames to at most "
                f"{self.config.max_frames}, or start the app with a higher app.max_frames",
                print_exception=False,
            )

    def _job(self, video, choices: tuple, request: gr.Request, progress, prepare) -> tuple:
        """The one way a page job runs: its settings checked before any work (a bad choice, a video longer than
        app.max_frames: a message), its own job folder, the queue of one (waiting / starting shown), then its
        outputs. choices: the (embedder, model, model upload, preset, frames, adapt) of the page; prepare(settings,
        folder) -> (work(check), finish() -> the handler's outputs). A cancelled job answers CANCELLED."""
        if not video:
            raise gr.Error("Open a video first.", print_exception=False)
        try:
            settings = self.settings(*choices)
            settings.check()  # a bad choice is a message before any work
            self._refuse_long(video, settings)
            work, finish = prepare(settings, self._job_folder())
            progress(0, desc="waiting for the job before" if self.runner.busy() else "starting")
            self.runner.run(request.session_hash, work)
            return finish()
        except Cancelled:
            gr.Warning("Cancelled.")
            return CANCELLED
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err

    def run(
        self,
        video,
        mark,
        editor,
        mask_file,
        given,
        embedder,
        model,
        model_upload,
        preset,
        frames,
        adapt,
        request: gr.Request,
        progress=gr.Progress(),  # noqa: B008 - gradio finds the bar in the default
    ):
        """Track the open video from its first-frame mark and every correction given so far (`given`: frame ->
        (PNG, source)), as `vidcolor track annotations=<job>/given` tracks them."""
        given = given or {}

        def prepare(settings, folder):
            mask_path = self.first_mask(video, mark, editor, mask_file, folder)
            annotations = corrections.write_given(
                folder,
                mask_path,
                {t: p for t, (p, _) in given.items()},
                {t: source for t, (_, source) in given.items()},
            )
            out = folder / "track"

            def work(check):
                def report(done, total):
                    check()
                    progress((done, total), desc="tracking", unit="frames")

                return engine.track(settings, video["path"], None, out, report, annotations=annotations)

            return work, lambda: self._tracked(video, out, mask_path, annotations, given, request)

        return self._job(video, (embedder, model, model_upload, preset, frames, adapt), request, progress, prepare)

    def _tracked(self, video, out: Path, mask_path: Path, annotations: Path, given: dict, request) -> tuple:
        """The Track outputs of a finished job: status, overlay, strip, J&F (a DAVIS video), its plot, masks.zip
        (every frame's mask and the frames given), mask.png, then the corrections' (the job, the given frames, the
        suggested ones, the timeline). Another video opened meanwhile: only the status line says it finished."""
        count = corrections.tracked_count(out)
        if self._current.get(session(request), video["token"]) != video["token"]:
            return (
                f"The run on {video['name']} finished ({count} frames -> `{out}`); not shown: another video is "
                f"open now.",
                *[gr.update()] * (RESULTS - 1 + CORRECTION_OUTPUTS),
            )
        scores = engine.score(video["davis_root"], video["seq"], out) if video["davis_root"] else None
        archive = corrections.zip_results(out, annotations)
        frames_given = corrections.read_given(annotations)
        status = (
            f"Tracked {count} frames of {video['name']} (masks given on frames "
            f"{', '.join(map(str, frames_given))}) -> `{out}`"
        )
        figures = ""
        if scores:
            fig = scores.figures
            figures = (
                f"J&F {fig['J&F-Mean']:.3f} (J {fig['J-Mean']:.3f}, F {fig['F-Mean']:.3f}) over frames 1..{count - 2}"
            )
        suggested = [t for t in corrections.suggested(out) if t < count]
        last = dict(token=video["token"], out=str(out), given=str(annotations), frames=count, suggested=suggested)
        timeline = out / "confidence.png"
        return (
            status,
            str(out / "overlay.mp4"),
            str(out / "strip.png"),
            figures,
            str(scores.plot) if scores else None,
            str(archive),
            str(mask_path),
            last,
            given_line(given, last),
            gr.update(choices=[str(t) for t in suggested], value=None),
            str(timeline) if timeline.is_file() else None,
        )

    def run_points(
        self,
        video,
        points,
        embedder,
        model,
        model_upload,
        preset,
        frames,
        adapt,
        request: gr.Request,
        progress=gr.Progress(track_tqdm=True),  # noqa: B008 - gradio finds the bar in the default
    ):
        if video and not points:
            raise gr.Error("Click at least one point on the first frame (mark: points).", print_exception=False)

        def prepare(settings, folder):
            points_path = engine.write_points(folder / "points0.csv", points)
            out = folder / "track_points"
            status = f"Tracked {len(points)} point(s) through {video['name']} -> `{out}`"
            return (
                lambda check: engine.track_points(settings, video["path"], points_path, out),
                lambda: self._points_tracked(video, status, out, request),
            )

        return self._job(video, (embedder, model, model_upload, preset, frames, adapt), request, progress, prepare)

    def _points_tracked(self, video, status: str, out: Path, request) -> tuple:
        if self._current.get(session(request), video["token"]) != video["token"]:
            return (
                f"The points run on {video['name']} finished (-> `{out}`); not shown: another video is open now.",
                *[gr.update()] * (RESULTS - 1 + CORRECTION_OUTPUTS),
            )
        return (
            status,
            str(out / "overlay.mp4"),
            str(out / "strip.png"),
            "",
            None,
            str(out / "points.csv"),
            None,
            *[gr.update()] * CORRECTION_OUTPUTS,
        )

    # -- corrections: scrub, see the propagated mask, give a frame's mask -------------------------------------
    def show_frame(self, video, last, given, t):
        """Frame t with the mask it has: the given one (a correction), else the last job's propagated mask; its
        line; the correction editor on that frame."""
        from vidcolor.viz.overlay import overlay

        if not video:
            return None, "", None
        try:
            t = int(t or 0)
            frame = corrections.frame_at(video["path"], t)
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err
        given = given or {}
        ours = last if last and last.get("token") == video["token"] else None
        if t in given:
            mask = corrections.read_mask(given[t][0])
            line = f"frame {t}: given ({given[t][1]}): {marks.describe(mask)}"
        elif ours is None:
            mask, line = None, f"frame {t}: {NO_RUN}"
        else:
            mask = corrections.tracked_mask(ours["out"], t)
            if mask is None:
                line = (
                    f"frame {t}: not tracked by the last run ({ours['frames']} frames, 0..{ours['frames'] - 1}); "
                    "raise Frames to track it"
                )
            else:
                kind = "given" if t in corrections.read_given(ours["given"]) else "propagated"
                line = f"frame {t}: {kind} mask of the last run: {marks.describe(mask)}"
        if ours and ours["suggested"]:
            line += f". Fix next: {', '.join(map(str, ours['suggested']))}"
        view = overlay(frame, mask) if mask is not None else frame
        return view, line, {"background": view, "layers": [], "composite": view}

    def shown_mask(self, video, last, given, t) -> np.ndarray | None:
        """Frame t's mask as the page shows it: the given one, else the last run's (of this video), else None."""
        if t in (given or {}):
            return corrections.read_mask(given[t][0])
        if last and last.get("token") == video["token"]:
            return corrections.tracked_mask(last["out"], t)
        return None

    def add_correction(self, video, t, fix_editor, fix_file, given, last=None):
        """Frame t's mask as edited (the shown mask with the painted pixels replaced: colour = object id, black =
        background) or uploaded, kept as a given frame for the next runs: frame -> (PNG, source). Written under
        <work>/corrections/<video token>/; the editor then opens on the given mask."""
        from vidcolor.viz.overlay import overlay

        try:
            if not video:
                raise gr.Error("Open a video first.", print_exception=False)
            t = int(t or 0)
            if t == 0:
                raise gr.Error(
                    "Frame 0 is the first-frame mark: set it with 'Mark the first frame' above; "
                    "corrections are for later frames.",
                    print_exception=False,
                )
            if t >= video["frames"]:
                raise gr.Error(
                    f"{video['name']} has {video['frames']} frames (0..{video['frames'] - 1}); frame {t} "
                    "is not one of them",
                    print_exception=False,
                )
            size = tuple(video["size"])
            layers = (fix_editor or {}).get("layers") or []
            painted = marks.is_painted(layers)
            folder = self.config.work / "corrections" / video["token"]
            folder.mkdir(parents=True, exist_ok=True)
            dest = folder / corrections.frame_name(t)
            if fix_file is not None:
                if painted:
                    raise gr.Error(
                        f"Frame {t} has both a painting and an uploaded mask; clear one of them.", print_exception=False
                    )
                mask = corrections.read_mask(self.uploaded(fix_file), size)
                source = "correction, uploaded"
            elif painted:
                base = self.shown_mask(video, last, given, t)
                base = np.zeros(size, np.uint8) if base is None else base
                mask, source = marks.layers_to_edit(layers, base), "correction, painted"
            else:
                raise gr.Error(
                    f"Nothing is painted on frame {t}: paint over its mask where it is wrong (colour = "
                    "object id, black = background), or upload its mask.",
                    print_exception=False,
                )
            engine.write_mask(dest, mask)
            frame = corrections.frame_at(video["path"], t)
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err
        given = {**(given or {}), t: (str(dest), source)}
        view = overlay(frame, mask)
        return (
            given,
            given_line(given, None),
            view,
            f"frame {t}: given ({source}): {marks.describe(mask)}. Run again to track with it.",
            None,
            {"background": view, "layers": [], "composite": view},
        )

    def unsaved_correction(self, video, t, fix_editor) -> None:
        """Before a run: a painting in the correction editor that was not given is said in a warning, since the
        run does not use it (giving a frame's mask clears the editor)."""
        if video and marks.is_painted((fix_editor or {}).get("layers")):
            gr.Warning(
                f"The painting on frame {int(t or 0)} is not given, so this run does not use it: press "
                "'Give this frame's mask as painted' first to track with it."
            )

    def remove_correction(self, video, t, given):
        given = dict(given or {})
        t = int(t or 0)
        if t not in given:
            raise gr.Error(f"No correction is given on frame {t}.", print_exception=False)
        del given[t]
        return given, given_line(given, None)

    def clear_corrections(self):
        return {}, given_line({}, None)

    def cancel(self, request: gr.Request):
        return "Cancelling..." if self.runner.cancel(request.session_hash) else "No job of this page is running."

    # -- the runs tab -----------------------------------------------------------------------------------------
    def run_labels(self) -> list[str]:
        return [r.label for r in runs.find_runs(self.config.runs)]

    def runs_hint(self) -> str:
        """What fills the Runs tab, and how: said above the list (its command when there is none yet)."""
        where = ", ".join(f"`{p}`" for p in self.config.runs) or "no folder"
        found = len(self.run_labels())
        what = (
            "the output folders of `vidcolor eval` (a run: its folder with summary.json; a sweep: the folder "
            "of `vidcolor eval -m ...`)"
        )
        if found:
            return f"{found} run(s) and sweep(s) found in {where}: {what}."
        return (
            f"No evaluation run yet in {where}. This tab shows {what}. Fill it with "
            "`vidcolor eval 'tasks=[davis]'` (writes `outputs/eval/<date>_<time>/`), then press Refresh; or "
            "start the app on the folders that hold your runs: `vidcolor app 'app.runs=[PATH, ...]'`."
        )

    def show_run(self, label):
        from vidcolor.io.images import read_rgb

        if not label:
            return [], [], [], None, None, None
        try:
            found = runs.pick(self.config.runs, label)
            view = runs.view_sweep(found.path) if found.sweep else runs.view_run(found.path)
            overlays = [(read_rgb(p), caption) for p, caption in view.overlays]
            j_plot = read_rgb(view.j_over_time) if view.j_over_time else None
            attr_plot = read_rgb(view.per_attribute) if view.per_attribute else None
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err
        sweep = None
        if view.sweep:
            sweep = gr.update(value=view.sweep[1], headers=view.sweep[0], visible=True)
        return (
            view.headline,
            view.sequences,
            overlays,
            j_plot,
            attr_plot,
            sweep if sweep else gr.update(value=[], visible=False),
        )


def session(request) -> str:
    """The page (browser tab) a call comes from; calls without a request (tests, scripts) share one."""
    return getattr(request, "session_hash", None) or "local"


def given_line(given: dict, last: dict | None) -> str:
    """The frames given for the next run (frame 0: the first-frame mark; then each correction) and the frames
    the last run suggests fixing next."""
    parts = ["0 (the first-frame mark)"] + [f"{t} ({source})" for t, (_, source) in sorted((given or {}).items())]
    line = "Given for the next run: frames " + ", ".join(parts) + "."
    if last and last.get("suggested"):
        line += f" Fix next (the tracker's least sure frames): {', '.join(map(str, last['suggested']))}."
    return line


def build(config: AppConfig) -> gr.Blocks:
    """The app's page over `config`."""
    h = Handlers(config)
    with gr.Blocks(title="vidcolor", analytics_enabled=False) as page:
        gr.Markdown("## vidcolor: track by colorization")
        with gr.Tab("Track"):
            video = gr.State(None)
            points = gr.State([])
            given = gr.State({})  # frame -> (PNG, source): the corrections of the open video
            last = gr.State(None)  # the last job shown for the open video (its token, out, given, frames)
            with gr.Row():
                with gr.Column(scale=1):
                    listed = gr.Dropdown(
                        h.video_names(), value=None, label=f"Video from {config.videos or '-'}", elem_id="video-list"
                    )
                    upload = gr.File(label="or upload a video", file_types=["video", ".zip"], elem_id="video-upload")
                    info = gr.Markdown("Open a video: pick one or upload one.", elem_id="video-info")
                    mark = gr.Radio(list(MARKS), value="paint", label="Mark the first frame", elem_id="mark")
                    with gr.Tabs(selected="paint", elem_id="mark-tabs") as mark_tabs:
                        with gr.Tab("Paint (colour = object id)", id="paint") as paint_tab:
                            editor = paint_editor(marks.brush_colors(), "first frame", "editor")
                        with gr.Tab("Mask file", id="mask file") as mask_tab:
                            mask_file = gr.File(
                                label="first-frame mask (PNG of object ids)", file_types=[".png"], elem_id="mask-upload"
                            )
                        with gr.Tab("Annotation", id="annotation") as annotation_tab:
                            annotation_view = gr.Image(
                                type="numpy",
                                interactive=False,
                                elem_id="annotation-view",
                                label="the video's first-frame annotation (DAVIS videos "
                                "and videos with <name>.png beside them)",
                            )
                        with gr.Tab("Points (click)", id="points") as points_tab:
                            point_image = gr.Image(
                                type="numpy", interactive=False, label="click keypoints", elem_id="points-image"
                            )
                            points_info = gr.Markdown("no points")
                            clear = gr.Button("Clear points", size="sm")
                    with gr.Row():
                        embedder = gr.Dropdown(
                            list(engine.EMBEDDERS), value="shipped model", label="Embedder", elem_id="embedder"
                        )
                        preset = gr.Dropdown(
                            [engine.STORED_PRESET, *engine.presets()],
                            value=engine.STORED_PRESET,
                            label="Propagator preset",
                            elem_id="preset",
                        )
                    with gr.Row():
                        model = gr.Dropdown(
                            files.list_models(config.models),
                            value=None,
                            label="checkpoint or export",
                            allow_custom_value=False,
                        )
                        model_upload = gr.File(label="or upload a checkpoint", file_types=list(files.MODEL_EXTS))
                    with gr.Row():
                        frames = gr.Number(value=0, precision=0, minimum=0, label="Frames (0: all)", elem_id="frames")
                        adapt = gr.Dropdown(
                            [engine.MODEL_ADAPT, *engine.ADAPT_KINDS],
                            value=engine.MODEL_ADAPT,
                            label="Adapt to the video first (test-time training)",
                            elem_id="adapt",
                        )
                    with gr.Row():
                        check_btn = gr.Button("Check mark", elem_id="check")
                        run_btn = gr.Button("Run", variant="primary", elem_id="run")
                        run_points_btn = gr.Button("Run points", elem_id="run-points")
                        cancel_btn = gr.Button("Cancel", variant="stop", elem_id="cancel")
                with gr.Column(scale=1):
                    status = gr.Markdown("", elem_id="status")
                    overlay = gr.Video(label="overlay", interactive=False, elem_id="overlay")
                    strip = gr.Image(
                        type="filepath", label="strip (first, middle, last)", interactive=False, elem_id="strip"
                    )
                    figures = gr.Markdown("", elem_id="figures")
                    j_plot = gr.Image(type="filepath", label="J over time", interactive=False, elem_id="j-plot")
                    download = gr.File(
                        label="download: masks.zip (masks/ of every frame, given/ the frames given "
                        "and given.csv, confidence.csv) / points.csv",
                        interactive=False,
                        elem_id="download",
                    )
                    mark_preview = gr.Image(
                        type="numpy", label="first-frame mark", interactive=False, elem_id="mark-preview"
                    )
                    mask_out = gr.File(label="first-frame mask (mask.png)", interactive=False, elem_id="mask-out")
                    mark_info = gr.Markdown("", elem_id="mark-info")
            gr.Markdown(
                "### Correct a frame where the mask drifts: scrub to it, paint (or upload) its mask, run "
                "again; every given frame stays a reference for the frames after it"
            )
            with gr.Row():
                with gr.Column(scale=1):
                    with gr.Row():
                        slider = gr.Slider(0, 1, value=0, step=1, label="Frame", elem_id="frame-slider", scale=3)
                        suggested = gr.Dropdown(
                            [], value=None, label="Fix next (suggested)", elem_id="suggested", scale=1
                        )
                    frame_info = gr.Markdown("", elem_id="frame-info")
                    frame_view = gr.Image(
                        type="numpy", interactive=False, label="the frame with its mask", elem_id="frame-view"
                    )
                    timeline = gr.Image(
                        type="filepath",
                        interactive=False,
                        elem_id="timeline",
                        label="timeline: confidence per frame (green: given, red dashed: suggested)",
                    )
                with gr.Column(scale=1):
                    with gr.Tabs():
                        with gr.Tab("Paint the correction"):
                            fix_editor = paint_editor(
                                marks.edit_colors(),
                                "this frame: paint over its mask where it is wrong (colour = object id, "
                                "black = background; unpainted pixels keep the shown mask)",
                                "fix-editor",
                            )
                        with gr.Tab("Upload the correction"):
                            fix_file = gr.File(
                                label="this frame's mask (PNG of object ids)", file_types=[".png"], elem_id="fix-upload"
                            )
                    with gr.Row():
                        add_btn = gr.Button("Give this frame's mask as painted", elem_id="add-fix")
                        remove_btn = gr.Button("Remove it", elem_id="remove-fix")
                        clear_fix_btn = gr.Button("Clear corrections", elem_id="clear-fix")
                    given_info = gr.Markdown(given_line({}, None), elem_id="given-info")
                    rerun_btn = gr.Button("Run again with the corrections", variant="primary", elem_id="rerun")
        for tab, chosen in (
            (paint_tab, "paint"),
            (mask_tab, "mask file"),
            (annotation_tab, "annotation"),
            (points_tab, "points"),
        ):
            tab.select(lambda chosen=chosen: chosen, None, mark)
        mark.input(lambda chosen: gr.Tabs(selected=chosen), mark, mark_tabs)  # the tab follows the setting
        opened = [
            video,
            info,
            editor,
            point_image,
            mark,
            points,
            mark_tabs,
            annotation_view,
            mask_file,
            status,
            overlay,
            strip,
            figures,
            j_plot,
            download,
            mask_out,
            mark_preview,
            mark_info,
            given,
            last,
            slider,
            frame_view,
            frame_info,
            fix_editor,
            fix_file,
            given_info,
            suggested,
            timeline,
        ]
        listed.change(h.open_listed, listed, opened)
        upload.upload(h.open_upload, upload, opened)
        point_image.select(h.click, [video, points], [points, point_image, points_info])
        clear.click(h.clear_points, video, [points, point_image, points_info])
        check_btn.click(h.check, [video, mark, editor, mask_file], [mark_preview, mask_out, mark_info])
        choice = [embedder, model, model_upload, preset, frames, adapt]
        results = [status, overlay, strip, figures, j_plot, download, mask_out, last, given_info, suggested, timeline]
        shown = [frame_view, frame_info, fix_editor]
        unsaved = [video, slider, fix_editor]  # a correction painted but not given: said
        run_evt = run_btn.click(h.unsaved_correction, unsaved, None).then(
            h.run,
            [video, mark, editor, mask_file, given, *choice],
            results,
            concurrency_limit=1,
            concurrency_id="track",
        )
        rerun_evt = rerun_btn.click(h.unsaved_correction, unsaved, None).then(
            h.run,
            [video, mark, editor, mask_file, given, *choice],
            results,
            concurrency_limit=1,
            concurrency_id="track",
        )
        for evt in (run_evt, rerun_evt):
            evt.success(h.show_frame, [video, last, given, slider], shown)
        points_evt = run_points_btn.click(
            h.run_points, [video, points, *choice], results, concurrency_limit=1, concurrency_id="track"
        )
        cancel_btn.click(h.cancel, None, status, cancels=[run_evt, rerun_evt, points_evt])
        slider.change(h.show_frame, [video, last, given, slider], shown, trigger_mode="always_last")
        suggested.input(lambda t: int(t) if t not in (None, "") else gr.update(), suggested, slider)
        add_btn.click(
            h.add_correction,
            [video, slider, fix_editor, fix_file, given, last],
            [given, given_info, frame_view, frame_info, fix_file, fix_editor],
        )
        remove_btn.click(h.remove_correction, [video, slider, given], [given, given_info]).success(
            h.show_frame, [video, last, given, slider], shown
        )
        clear_fix_btn.click(h.clear_corrections, None, [given, given_info]).success(
            h.show_frame, [video, last, given, slider], shown
        )

        with gr.Tab("Runs"):
            runs_hint = gr.Markdown(h.runs_hint(), elem_id="runs-hint")
            with gr.Row():
                run_list = gr.Dropdown(
                    h.run_labels(), value=None, label="Evaluation run or sweep", elem_id="run-list", scale=4
                )
                refresh = gr.Button("Refresh", size="sm", scale=1, elem_id="runs-refresh")
            headline = gr.Dataframe(headers=["task", "figure", "value"], label="headline", interactive=False)
            sweep = gr.Dataframe(label="sweep table", interactive=False, visible=False)
            sequences = gr.Dataframe(
                headers=["sequence", "objects", "J", "F", "J&F"], label="per sequence", interactive=False
            )
            with gr.Row():
                run_j = gr.Image(type="numpy", label="J over time", interactive=False)
                run_attr = gr.Image(type="numpy", label="J per attribute", interactive=False)
            gallery = gr.Gallery(label="overlays (first, middle, last frame)", columns=2)
        run_list.change(h.show_run, run_list, [headline, sequences, gallery, run_j, run_attr, sweep])
        refresh.click(lambda: (gr.update(choices=h.run_labels()), h.runs_hint()), None, [run_list, runs_hint])
        page.load(lambda: (gr.update(choices=h.run_labels()), h.runs_hint()), None, [run_list, runs_hint])
    page.queue(default_concurrency_limit=4)
    page.handlers = h
    return page
