"""The page of `vidcolor app` (Gradio): a Track tab (open a video, mark its first frame, run, look, download) and
a Runs tab (browse `vidcolor eval` runs and sweeps). Handlers turn input errors into messages in the page
(`gr.Error`); all library work goes through `vidcolor.app.engine`, all file access through `vidcolor.app.files`.
"""

# Function-local imports: the drawing and image modules only when a handler needs them.

from __future__ import annotations

import html
import itertools
import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import gradio as gr
import numpy as np

from vidcolor.app import engine, files, marks, runs
from vidcolor.app.jobs import Cancelled, Runner
from vidcolor.errors import InputError, VidcolorError, first_line

log = logging.getLogger(__name__)

MARKS = ("paint", "mask file", "annotation", "points")
# what a job handler answers when its job was cancelled: the status line, every other output cleared
CANCELLED = ("Cancelled.", None, None, "", None, None, None)


@dataclass
class AppConfig:
    work: Path                                 # job folders (jobs/<n>/)
    upload: Path                               # the upload area (Gradio's)
    videos: Path | None = None                 # a folder of videos or a DAVIS root
    runs: list[Path] = field(default_factory=list)
    models: list[Path] = field(default_factory=list)
    max_frames: int = 300                      # longer jobs are refused
    davis_resolution: str = "480p"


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

    # -- opening a video --------------------------------------------------------------------------------------
    def video_names(self) -> list[str]:
        return [v.name for v in files.list_videos(self.config.videos, self.config.davis_resolution)]

    def uploaded(self, path) -> Path:
        """An upload's path, refused unless it lies in the upload area."""
        return files.inside(path, [self.config.upload])

    def open_listed(self, name):
        if not name:
            return self._nothing()
        try:
            video = files.find_video(self.config.videos, name, self.config.davis_resolution)
            return self._opened(video)
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err

    def open_upload(self, upload):
        if upload is None:
            return self._nothing()
        try:
            path = self.uploaded(upload)
            return self._opened(files.Video(path.name, path))
        except Exception as err:  # noqa: BLE001 - every failure is one line in the page (user_error)
            raise user_error(err) from err

    def _nothing(self):
        return None, "Open a video: pick one or upload one.", None, None, gr.update(), []

    def _opened(self, video: files.Video):
        frame = engine.first_frame(video.path)                                    # H W 3
        count = engine.probe_frames(video.path)
        state = dict(path=str(video.path), name=video.name, mask=str(video.mask) if video.mask else None,
                     davis_root=str(video.davis_root) if video.davis_root else None, seq=video.seq,
                     size=frame.shape[:2], frames=count)
        info = f"**{video.name}**: {count} frames, {frame.shape[1]}x{frame.shape[0]}"
        if video.mask:
            info += "; its first-frame annotation is available (mark: annotation)"
        if video.davis_root:
            info += "; ground truth: J&F is scored after the run"
        editor = {"background": frame, "layers": [], "composite": frame}
        mark = gr.update(value="annotation" if video.mask else "paint")
        return state, info, editor, frame, mark, []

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
        """The first-frame mask of the chosen mark, checked as `track` checks it, as folder/mask.png."""
        if not video:
            raise gr.Error("Open a video first.", print_exception=False)
        dest = folder / "mask.png"
        if mark == "annotation":
            if not video["mask"]:
                raise gr.Error(f"{video['name']} has no first-frame annotation; paint or upload a mask",
                               print_exception=False)
            shutil.copyfile(video["mask"], dest)
        elif mark == "mask file":
            if mask_file is None:
                raise gr.Error("Upload the first frame's mask (a palette or gray PNG of object ids).",
                               print_exception=False)
            shutil.copyfile(self.uploaded(mask_file), dest)
        elif mark == "paint":
            layers = (editor or {}).get("layers") or []
            ids = marks.layers_to_mask(layers, tuple(video["size"]))
            if not ids.any():
                raise gr.Error("Nothing is painted: paint at least one object on the first frame (or choose "
                               "another mark).", print_exception=False)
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
                continue                                  # an earlier run's job: the next number
            except OSError as err:
                raise InputError(f"{folder}: cannot make the job folder ({err.strerror or type(err).__name__}); "
                                 "free space or start the app with another out=") from err

    def _refuse_long(self, video, settings: engine.Settings) -> None:
        count = min(video["frames"], settings.max_frames) if settings.max_frames else video["frames"]
        if count > self.config.max_frames:
            raise gr.Error(f"{video['name']}: {count} frames to track, more than this app's limit of "
                           f"{self.config.max_frames} (app.max_frames); set Frames to at most "
                           f"{self.config.max_frames}, or start the app with a higher app.max_frames",
                           print_exception=False)

    def _job(self, video, choices: tuple, request: gr.Request, progress, prepare) -> tuple:
        """The one way a page job runs: its settings checked before any work (a bad choice, a video longer than
        app.max_frames: a message), its own job folder, the queue of one (waiting / starting shown), then its
        outputs. choices: the (embedder, model, model upload, preset, frames, adapt) of the page; prepare(settings,
        folder) -> (work(check), finish() -> the handler's outputs). A cancelled job answers CANCELLED."""
        if not video:
            raise gr.Error("Open a video first.", print_exception=False)
        try:
            settings = self.settings(*choices)
            settings.overrides()                                   # a bad choice is a message before any work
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

    def run(self, video, mark, editor, mask_file, embedder, model, model_upload, preset, frames, adapt,
            request: gr.Request, progress=gr.Progress()):
        def prepare(settings, folder):
            mask_path = self.first_mask(video, mark, editor, mask_file, folder)
            out = folder / "track"

            def work(check):
                def report(done, total):
                    check()
                    progress((done, total), desc="tracking", unit="frames")
                return engine.track(settings, video["path"], mask_path, out, report)

            return work, lambda: self._tracked(video, out, mask_path)

        return self._job(video, (embedder, model, model_upload, preset, frames, adapt), request, progress, prepare)

    @staticmethod
    def _tracked(video, out: Path, mask_path: Path) -> tuple:
        """The Track outputs of a finished job: status, overlay, strip, J&F (a DAVIS video), its plot, masks.zip."""
        scores = engine.score(video["davis_root"], video["seq"], out) if video["davis_root"] else None
        archive = engine.zip_masks(out)
        count = len(list((out / "masks").glob("*.png")))
        status = f"Tracked {count} frames of {video['name']} -> `{out}`"
        figures = ""
        if scores:
            fig = scores.figures
            figures = (f"J&F {fig['J&F-Mean']:.3f} (J {fig['J-Mean']:.3f}, F {fig['F-Mean']:.3f}) over frames "
                       f"1..{count - 2}")
        return (status, str(out / "overlay.mp4"), str(out / "strip.png"), figures,
                str(scores.plot) if scores else None, str(archive), str(mask_path))

    def run_points(self, video, points, embedder, model, model_upload, preset, frames, adapt, request: gr.Request,
                   progress=gr.Progress(track_tqdm=True)):
        if video and not points:
            raise gr.Error("Click at least one point on the first frame (mark: points).", print_exception=False)

        def prepare(settings, folder):
            points_path = engine.write_points(folder / "points0.csv", points)
            out = folder / "track_points"
            status = f"Tracked {len(points)} point(s) through {video['name']} -> `{out}`"
            return (lambda check: engine.track_points(settings, video["path"], points_path, out),
                    lambda: (status, str(out / "overlay.mp4"), str(out / "strip.png"), "", None,
                             str(out / "points.csv"), None))

        return self._job(video, (embedder, model, model_upload, preset, frames, adapt), request, progress, prepare)

    def cancel(self, request: gr.Request):
        return "Cancelling..." if self.runner.cancel(request.session_hash) else "No job of this page is running."

    # -- the runs tab -----------------------------------------------------------------------------------------
    def run_labels(self) -> list[str]:
        return [r.label for r in runs.find_runs(self.config.runs)]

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
        return (view.headline, view.sequences, overlays, j_plot, attr_plot,
                sweep if sweep else gr.update(value=[], visible=False))


def build(config: AppConfig) -> gr.Blocks:
    """The app's page over `config`."""
    h = Handlers(config)
    with gr.Blocks(title="vidcolor", analytics_enabled=False) as page:
        gr.Markdown("## vidcolor: track by colorization")
        with gr.Tab("Track"):
            video = gr.State(None)
            points = gr.State([])
            with gr.Row():
                with gr.Column(scale=1):
                    listed = gr.Dropdown(h.video_names(), value=None, label=f"Video from {config.videos or '-'}",
                                         elem_id="video-list")
                    upload = gr.File(label="or upload a video", file_types=["video", ".zip"], elem_id="video-upload")
                    info = gr.Markdown("Open a video: pick one or upload one.", elem_id="video-info")
                    mark = gr.Radio(list(MARKS), value="paint", label="Mark the first frame", elem_id="mark")
                    with gr.Tab("Paint (colour = object id)") as paint_tab:
                        editor = gr.ImageEditor(
                            type="numpy", image_mode="RGBA", format="png", sources=(), transforms=(),
                            layers=False, brush=gr.Brush(colors=marks.brush_colors(), color_mode="fixed",
                                                         default_size=12),
                            label="first frame", elem_id="editor")
                    with gr.Tab("Mask file") as mask_tab:
                        mask_file = gr.File(label="first-frame mask (PNG of object ids)", file_types=[".png"],
                                            elem_id="mask-upload")
                    with gr.Tab("Points (click)") as points_tab:
                        point_image = gr.Image(type="numpy", interactive=False, label="click keypoints",
                                               elem_id="points-image")
                        points_info = gr.Markdown("no points")
                        clear = gr.Button("Clear points", size="sm")
                    with gr.Row():
                        embedder = gr.Dropdown(list(engine.EMBEDDERS), value="shipped model", label="Embedder",
                                               elem_id="embedder")
                        preset = gr.Dropdown([engine.STORED_PRESET, *engine.presets()], value=engine.STORED_PRESET,
                                             label="Propagator preset", elem_id="preset")
                    with gr.Row():
                        model = gr.Dropdown(files.list_models(config.models), value=None,
                                            label="checkpoint or export", allow_custom_value=False)
                        model_upload = gr.File(label="or upload a checkpoint", file_types=list(files.MODEL_EXTS))
                    with gr.Row():
                        frames = gr.Number(value=0, precision=0, minimum=0, label="Frames (0: all)", elem_id="frames")
                        adapt = gr.Dropdown([engine.MODEL_ADAPT, *engine.ADAPT_KINDS], value=engine.MODEL_ADAPT,
                                            label="Adapt to the video first (test-time training)", elem_id="adapt")
                    with gr.Row():
                        check_btn = gr.Button("Check mark", elem_id="check")
                        run_btn = gr.Button("Run", variant="primary", elem_id="run")
                        run_points_btn = gr.Button("Run points", elem_id="run-points")
                        cancel_btn = gr.Button("Cancel", variant="stop", elem_id="cancel")
                with gr.Column(scale=1):
                    status = gr.Markdown("", elem_id="status")
                    overlay = gr.Video(label="overlay", interactive=False, elem_id="overlay")
                    strip = gr.Image(type="filepath", label="strip (first, middle, last)", interactive=False,
                                     elem_id="strip")
                    figures = gr.Markdown("", elem_id="figures")
                    j_plot = gr.Image(type="filepath", label="J over time", interactive=False, elem_id="j-plot")
                    download = gr.File(label="download (masks.zip / points.csv)", interactive=False,
                                       elem_id="download")
                    mark_preview = gr.Image(type="numpy", label="first-frame mark", interactive=False,
                                            elem_id="mark-preview")
                    mask_out = gr.File(label="first-frame mask (mask.png)", interactive=False, elem_id="mask-out")
                    mark_info = gr.Markdown("", elem_id="mark-info")
        for tab, chosen in ((paint_tab, "paint"), (mask_tab, "mask file"), (points_tab, "points")):
            tab.select(lambda chosen=chosen: chosen, None, mark)
        opened = [video, info, editor, point_image, mark, points]
        listed.change(h.open_listed, listed, opened)
        upload.upload(h.open_upload, upload, opened)
        point_image.select(h.click, [video, points], [points, point_image, points_info])
        clear.click(h.clear_points, video, [points, point_image, points_info])
        check_btn.click(h.check, [video, mark, editor, mask_file], [mark_preview, mask_out, mark_info])
        choice = [embedder, model, model_upload, preset, frames, adapt]
        results = [status, overlay, strip, figures, j_plot, download, mask_out]
        run_evt = run_btn.click(h.run, [video, mark, editor, mask_file, *choice], results,
                                concurrency_limit=1, concurrency_id="track")
        points_evt = run_points_btn.click(h.run_points, [video, points, *choice], results,
                                          concurrency_limit=1, concurrency_id="track")
        cancel_btn.click(h.cancel, None, status, cancels=[run_evt, points_evt])

        with gr.Tab("Runs"):
            with gr.Row():
                run_list = gr.Dropdown(h.run_labels(), value=None, label="Evaluation run or sweep",
                                       elem_id="run-list", scale=4)
                refresh = gr.Button("Refresh", size="sm", scale=1)
            headline = gr.Dataframe(headers=["task", "figure", "value"], label="headline", interactive=False)
            sweep = gr.Dataframe(label="sweep table", interactive=False, visible=False)
            sequences = gr.Dataframe(headers=["sequence", "objects", "J", "F", "J&F"], label="per sequence",
                                     interactive=False)
            with gr.Row():
                run_j = gr.Image(type="numpy", label="J over time", interactive=False)
                run_attr = gr.Image(type="numpy", label="J per attribute", interactive=False)
            gallery = gr.Gallery(label="overlays (first, middle, last frame)", columns=2)
        run_list.change(h.show_run, run_list, [headline, sequences, gallery, run_j, run_attr, sweep])
        refresh.click(lambda: gr.update(choices=h.run_labels()), None, run_list)
    page.queue(default_concurrency_limit=4)
    page.handlers = h
    return page
