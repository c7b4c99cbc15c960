"""The Python API: load a model once, then track masks and points, colorize and embed any video.

    import vidcolor

    model = vidcolor.load()                              # the shipped model, with its stored preset (cpu_track)
    baseline = vidcolor.load("flow")                     # or "identity": the paper's baselines, the same calls
    masks = model.track("dog.mp4", "dog_first_mask.png")     # np.uint8 T H W object ids (0 = background)
    for mask in model.stream("long.mp4", first_mask):    # one np.uint8 H W mask per frame, as they come
        ...
    masks = model.track("dog.mp4", {0: "m0.png", 40: m40})   # masks on any frames: corrections kept as references
    t = model.tracker()                                   # frame by frame: t.step(frame, mask=None) -> np.uint8 H W
    masks, confidence = model.track("dog.mp4", "m0.png", return_confidence=True)
    vidcolor.suggest_frames(confidence, k=2)              # the frames a user should fix next
    tracks = model.track_points("dog.mp4", [[120.0, 85.5]])  # (x, y) pixels of frame 0 -> PointTracks
    colors = model.colorize("gray.mp4", reference_frames=[0])  # np.uint8 T H W 3
    feats = model.embed(frames)                          # torch.float32 T D h w

Argument types (the names in the signatures that ``help(vidcolor.Model.track)`` shows; conventions as everywhere
in vidcolor):
- ``VideoLike``: the path (str or os.PathLike) of a video file (mp4/avi/mkv/webm/mov) or of a folder of frame
  images (read in name order at ``folder_fps``), an array ``np.uint8 T H W 3`` RGB, or an iterable of
  ``np.uint8 H W 3`` RGB frames of one size (an iterator is read once, frame by frame). `track_to` takes a path.
- ``MaskLike``: one frame's mask, an ``int H W`` array of object ids 1..K (0 background; 255, DAVIS void, counts
  as background) or the path of a PNG (palette or gray ids, or a 0/255 binary PNG), read as `vidcolor track`
  reads it; the size of the video's frames.
- ``MasksLike``: the first frame's ``MaskLike``, a mapping ``{frame index: MaskLike}`` (annotations on any
  frames), or the path of a folder of PNGs named by frame index (`vidcolor track ... annotations=DIR`): each given
  frame is output as given and stays a reference for the rest of the video (the first one as the propagator's
  window or keep_first says, as the paper's first frame); a new object id may start on any of them; frames before
  the first are background; the first must show an object, later ones may be empty.
- ``PointsLike``: ``(x, y)`` pixels of the first frame as read, 0-based, x to the right and y down: a ``J 2``
  array or a sequence of (x, y) pairs, a mapping ``{name: (x, y)}``, or the path of a .json / .csv file
  (`vidcolor.io.points`).
- ``PropagatorLike``: ``None`` (the model's own: its stored preset, else `cpu_track`), a preset name of
  ``conf/propagator/`` (``"paper"``, ``"crw"``, ``"local"``, ...), a mapping of `vidcolor.propagate.Propagator`
  fields changed on the model's own (``{"temperature": 0.1}``: the command line's ``propagator.temperature=0.1``),
  or a `Propagator`.
- ``AdaptLike``: ``None`` (the model's own: its stored one, the shipped model's first_mask at 200 steps; else
  none), a kind (``"colorize"``, ``"first_mask"``, ``"both"``, ``"none"``), a mapping of
  `vidcolor.adapt.Adaptation` fields changed on the model's (``{"kind": "colorize", "steps": 50}``), or an
  Adaptation: a copy of the net is trained on each video before it is tracked (`vidcolor.adapt`); the loaded net
  never changes.

Conventions:
- baselines: ``load("identity")`` (the given masks / points repeated) and ``load("flow", flow={"method": "dis"})``
  (OpenCV dense optical flow warping them; fields of conf/flow/default.yaml) are Models too: `track`, `stream`,
  `track_to` and `track_points` run them (no propagator, adaptation or confidence); `colorize`, `embed` and
  `tracker` need an embedding network.
- bad input (a missing file, a mask of the wrong size, a point outside the frame) raises one-line
  `vidcolor.InputError` / `vidcolor.CheckpointError`.

The same code runs the commands: `vidcolor track`, `track-points` and `colorize` build their `Model` with
`Model.from_config` and give the same masks, points and colors bit for bit at the same settings.

Heavy imports (torch, Hydra, the model code) are made inside the functions that need them, so that
``import vidcolor`` stays light; this module itself imports only the standard library and numpy.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Union, cast

import numpy as np

from vidcolor.config import compose
from vidcolor.errors import InputError
from vidcolor.io.atomic import check_apart, writable_dir
from vidcolor.io.points import check_inside, read_points
from vidcolor.options import check_values
from vidcolor.presets import baseline_preset, choose, compose_preset
from vidcolor.tasks.annotations import suggest_frames as suggest
from vidcolor.tasks.trackers import check_method, keypoint_tracker, segment_tracker, step_tracker

if TYPE_CHECKING:
    import torch
    from omegaconf import DictConfig

    from vidcolor.adapt import Adaptation
    from vidcolor.presets import Preset
    from vidcolor.propagate import Propagator
    from vidcolor.tasks.segments import PointerSegmentTracker, StepTracker
    from vidcolor.tasks.videos import Progress

VideoLike = str | os.PathLike | np.ndarray | Iterable[np.ndarray]
MaskLike = str | os.PathLike | np.ndarray
MasksLike = MaskLike | Mapping[int, MaskLike]
PointsLike = str | os.PathLike | np.ndarray | Sequence[Sequence[float]] | Mapping[str, Sequence[float]]
PropagatorLike = Union[None, str, Mapping[str, Any], "Propagator"]
AdaptLike = Union[None, str, Mapping[str, Any], "Adaptation"]
DEFAULT_FOLDER_FPS = 30.0  # frame rate given to a folder of frames (the commands' folder_fps)
BASELINES = ("identity", "flow")  # load(<name>): the paper's baselines (the commands' method=identity|flow)

__all__ = ["Model", "PointTracks", "load", "suggest_frames"]


@dataclass
class PointTracks:
    """Tracks of J points over T frames (as `vidcolor track-points` writes them to points.csv / points.json).

    names: J point names (from the file, else "0", "1", ...);
    xy: ``float32 T J 2`` (x, y) pixels, NaN where a point is not visible; frame 0 is the given points exactly;
    visible: ``bool T J`` (carried from frame 0; False from the frame a point's label mass vanished, score < 0.001);
    score: ``float32 T J`` the peak of each point's propagated label map.
    """

    names: list[str]
    xy: np.ndarray
    visible: np.ndarray
    score: np.ndarray


def load(
    model: str | os.PathLike | None = None,
    *,
    embedder: str | Mapping[str, Any] | None = None,
    propagator: PropagatorLike = None,
    adapt: AdaptLike = None,
    flow: Mapping[str, Any] | None = None,
    device: str = "auto",
) -> Model:
    """A `Model`: the embedding network loaded once, with the propagator it tracks with by default.

    model: None (the shipped model, `vidcolor.resources.shipped_model`), a checkpoint from `vidcolor train`, a
      folder from `vidcolor export`, ``"random"`` (the paper net with random weights, the no-learning reference),
      or a baseline, ``"identity"`` / ``"flow"`` (no network: module docstring; a file of that name: ``./flow``);
    embedder: an ``embedder=`` option of the commands (``"onnx"``, ``"module"``, ...; `model` is then its
      ``path``), or a mapping with its ``kind`` and fields, e.g. ``{"kind": "module", "net": {"_target_": ...},
      "layers": [...], "input": "rgb"}`` (conf/embedder/<kind>.yaml fills in the rest);
    propagator: the default of every call (module docstring); None: the model's stored preset, else `cpu_track`
      (the `track` command's default);
    adapt: the test-time adaptation of every call (module docstring); None: the model's stored one (the shipped
      model adapts to each video's first mask, about 80 s a video on a CPU), "none": off;
    flow: the flow baseline's fields changed (conf/flow/default.yaml: ``method`` farneback | dis, ...);
    device: "auto" (cuda when available), "cpu", "cuda", ...

    Argument types (PropagatorLike, AdaptLike): ``help(vidcolor.api)``.
    """
    from omegaconf import OmegaConf

    if isinstance(model, str) and model in BASELINES:
        return _load_baseline(model, flow, embedder=embedder, propagator=propagator, adapt=adapt)
    if flow is not None:
        raise InputError("flow= sets the flow baseline: give it with vidcolor.load('flow', flow=...)")
    overrides: list[str] = []
    fields: dict[str, Any] = {}
    if isinstance(embedder, str):
        overrides.append(f"embedder={embedder}")
    elif isinstance(embedder, Mapping):
        fields = {str(k): v for k, v in embedder.items() if k != "kind"}
        if "kind" in embedder:
            overrides.append(f"embedder={embedder['kind']}")
    elif embedder is not None:
        raise InputError(f"embedder={embedder!r}: give an embedder= option name or a mapping of its fields")
    cfg = compose("track", overrides)
    known = sorted(str(k) for k in cfg.embedder.keys() if k != "kind")  # noqa: SIM118 - with mandatory (???) ones
    unknown = sorted(k for k in fields if k not in known)
    if unknown:  # a typo would be ignored silently (the struct flag is lifted below)
        raise InputError(
            f"embedder fields {unknown} are not known for embedder={cfg.embedder.kind}; choose among {', '.join(known)}"
        )
    with _open_struct(cfg):
        if model is not None:
            key = "embedder.path" if "path" in cfg.embedder.keys() else "ckpt"  # noqa: SIM118 - a mandatory (???) too
            OmegaConf.update(cfg, key, str(model).replace("${", "\\${"), merge=False)  # a path, never interpolated
        if fields:
            cfg.embedder = OmegaConf.merge(cfg.embedder, fields)
        cfg.device = device
    loaded = Model.from_config(cfg, overrides=[])  # no command line: the stored preset wins, as in the commands
    if propagator is not None:
        loaded.preset = dataclasses.replace(
            loaded.preset,
            propagator=loaded.resolve_propagator(propagator),
            name=_describe(propagator),
            why="given to vidcolor.load",
            config=None,
        )
    if adapt is not None:
        loaded.preset = dataclasses.replace(loaded.preset, adaptation=loaded.resolve_adaptation(adapt))
    return loaded


def _load_baseline(method: str, flow: Mapping[str, Any] | None, **pointer_only: Any) -> Model:
    """The `Model` of a baseline (`vidcolor.load("identity" | "flow")`), its flow fields as the command line's
    ``flow.KEY=VALUE`` (composed from conf/track.yaml with ``method=<name>``)."""
    from omegaconf import OmegaConf

    given = sorted(k for k, v in pointer_only.items() if v is not None)
    if given:
        raise InputError(f"{', '.join(given)}: the {method} baseline has no network to set; these are for a model")
    if flow is not None and method != "flow":
        raise InputError(f"flow= sets the flow baseline, not {method}")
    cfg = compose("track", [f"method={method}"])
    if flow:
        unknown = sorted(str(k) for k in flow if k not in cfg.flow)
        if unknown:
            raise InputError(f"flow fields {unknown} are not known; choose among {', '.join(map(str, cfg.flow))}")
        with _open_struct(cfg):
            cfg.flow = OmegaConf.merge(cfg.flow, {str(k): v for k, v in flow.items()})
    return Model.from_config(cfg, overrides=[])


class Model:
    """An embedding network and its default propagator, or a baseline; every method is stateless between calls.

    embedder: the network (`vidcolor.inference` states what it is fed: gray L/50 - 1, lab or rgb, and its
      stride); centroids: ``float32 K 2`` Lab ab color bins it was trained with, or None (exports, modules,
      random weights without a checkpoint); preset: the `vidcolor.presets.Preset` a call runs with when it gives
      none: its ``propagator`` (`Propagator`, also `Model.propagator`), ``adaptation`` (`vidcolor.adapt.Adaptation`,
      also `Model.adaptation`) and ``describe()``, one line saying which and why (e.g. ``cpu_track (stored in the
      model ...)``); method: ``"pointer"`` (the network's embeddings propagated), or a baseline, ``"identity"`` /
      ``"flow"`` (no embedder nor propagator; `flow`: the flow baseline's fields).
    """

    def __init__(
        self,
        embedder: Any,
        preset: Preset,
        centroids: Any = None,
        method: str = "pointer",
        flow: Mapping[str, Any] | None = None,
    ):
        self.embedder, self.preset, self.centroids = embedder, preset, centroids
        self.method, self.flow = method, dict(flow or {})

    @property
    def propagator(self) -> Propagator | None:
        """The `Propagator` a call runs with when it gives none (``preset.propagator``; None for a baseline)."""
        return self.preset.propagator

    @property
    def adaptation(self) -> Adaptation:
        """The `vidcolor.adapt.Adaptation` a call runs with when it gives none (``preset.adaptation``)."""
        return self.preset.adaptation

    @classmethod
    def baseline(cls, method: str, flow: Mapping[str, Any] | None = None) -> Model:
        """A baseline as a Model (`vidcolor.tasks.trackers`: ``identity``, ``flow`` with its `flow` fields)."""
        if check_method(method) == "pointer":
            raise InputError("method=pointer needs an embedder: use vidcolor.load() or Model.from_config")
        return cls(None, baseline_preset(method), method=method, flow=flow)

    @classmethod
    def from_config(cls, cfg: DictConfig, overrides: Sequence[str] | None = None) -> Model:
        """The model of a command config (conf/track.yaml, track_points.yaml, colorize.yaml, ...): its ``embedder``
        group and short keys (``ckpt=``, ``device=``), and the `Preset` `vidcolor.presets.choose` makes: the
        propagator and the adaptation of the command line (overrides None: the running Hydra job's), else the
        model's stored ones, else the config's. A config whose ``method`` is a baseline gives `Model.baseline`
        (nothing loaded)."""
        from omegaconf import OmegaConf

        from vidcolor.embedders import from_config

        method = check_method(str(cfg.get("method", "pointer")))
        if method != "pointer":
            flow = cfg.get("flow")
            fields = cast("dict[str, Any] | None", OmegaConf.to_container(flow) if flow is not None else None)
            return cls.baseline(method, fields)
        loaded = from_config(cfg)  # the model file read once: weights and preset
        return cls(loaded.net, choose(cfg, overrides, (loaded.preset, loaded.source)), loaded.centroids)

    def __repr__(self) -> str:
        if self.method != "pointer":
            return f"Model({self.preset.describe()})"
        return f"Model({type(self.embedder).__name__}, propagator={self.preset.describe()})"

    def _needs_embedder(self, what: str) -> None:
        if self.embedder is None:
            raise InputError(
                f"{what} needs an embedding network; the {self.method} baseline has none "
                "(vidcolor.load() or a checkpoint)"
            )

    # -- presets ---------------------------------------------------------------------------------------------------

    def resolve_propagator(self, propagator: PropagatorLike = None) -> Propagator | None:
        """The `Propagator` a call runs with: None -> the model's (None for a baseline); a name ->
        conf/propagator/<name>.yaml; a mapping -> the model's with those fields changed; a Propagator -> itself.
        Argument types: ``help(vidcolor.api)``."""
        from vidcolor.propagate import Propagator

        if propagator is None:
            return self.propagator
        if self.method != "pointer":
            raise InputError(
                f"propagator={_shown_arg(propagator)}: the {self.method} baseline propagates no "
                "embeddings; a propagator is for a model"
            )
        if isinstance(propagator, Propagator):
            return propagator
        if isinstance(propagator, str):
            return Propagator(**compose_preset(propagator)["propagator"])
        if isinstance(propagator, Mapping):
            known = {f.name for f in dataclasses.fields(Propagator)}
            unknown = sorted(str(k) for k in propagator if k not in known)
            if unknown:
                raise InputError(f"propagator fields {unknown} are not known; choose among {', '.join(sorted(known))}")
            return dataclasses.replace(cast("Propagator", self.propagator), **propagator)
        raise InputError(f"propagator={propagator!r}: give a preset name, a mapping of fields or a Propagator")

    def resolve_adaptation(self, adapt: AdaptLike = None) -> Adaptation:
        """The `vidcolor.adapt.Adaptation` a call runs with: None -> the model's; a kind -> the model's with that
        kind; a mapping -> the model's with those fields changed; an Adaptation -> itself.
        Argument types: ``help(vidcolor.api)``."""
        from vidcolor.adapt import as_adaptation

        return as_adaptation(adapt, self.adaptation)

    # -- masks ------------------------------------------------------------------------------------------------------

    def segment_tracker(
        self,
        propagator: PropagatorLike = None,
        progress: bool = False,
        adapt: AdaptLike = None,
        adapt_progress: bool | None = None,
    ) -> PointerSegmentTracker:
        """The SegmentTracker behind `track` / `stream` (`vidcolor.tasks.segments.PointerSegmentTracker`, or the
        baseline's; built by `vidcolor.tasks.trackers.segment_tracker`): ``tracker(frames uint8 T H W 3, first_mask
        int H W) -> uint8 T H W`` and ``tracker.stream(frames, first_mask)`` yielding ``(frame, mask)`` pairs;
        adapt_progress: the adaptation's bar (None: as progress). Argument types: ``help(vidcolor.api)``."""
        return segment_tracker(
            self.method,
            self.resolve_propagator(propagator),
            self.embedder,
            self.flow,
            progress=progress,
            adaptation=self.resolve_adaptation(adapt),
            centroids=self.centroids,
            adapt_progress=adapt_progress,
        )

    def keypoint_tracker(
        self,
        propagator: PropagatorLike = None,
        keypoints: Mapping[str, Any] | None = None,
        progress: bool = False,
        adapt: AdaptLike = None,
    ):
        """The KeypointTracker behind `track_points` (`vidcolor.tasks.keypoints.PointerKeypointTracker`, or the
        baseline's; built by `vidcolor.tasks.trackers.keypoint_tracker`): ``tracker(frames uint8 T H W 3,
        keypoints0 J 2 (x, y), visible0 bool J) -> float T J 2``; keypoints: conf/keypoints/default.yaml's fields.
        Argument types: ``help(vidcolor.api)``."""
        return keypoint_tracker(
            self.method,
            self.resolve_propagator(propagator),
            self.embedder,
            dict(keypoints or {}),
            self.flow,
            self.resolve_adaptation(adapt),
            self.centroids,
            progress=progress,
        )

    def tracker(self, propagator: PropagatorLike = None, *, num_frames: int | None = None) -> StepTracker:
        """A frame-by-frame tracker (`vidcolor.tasks.segments.StepTracker`, as Cutie's ``InferenceCore.step``):
        ``t.step(frame uint8 H W 3, mask=None) -> np.uint8 H W`` object ids, taking a mask (``int H W``) on any
        frame (output as given, kept as a reference; a new object id may start there); ``t.confidence`` per frame
        so far, ``t.suggest_frames(k)`` the frames to fix next. It holds only the propagator's context: memory
        does not grow with the number of frames. num_frames (if known) lets the last frame let go of it. Every
        call below is a loop over `step`. No test-time adaptation (it reads the video first: use `stream`).
        Argument types: ``help(vidcolor.api)``."""
        self._needs_embedder("tracker()")
        chosen = cast("Propagator", self.resolve_propagator(propagator))  # a model's: never None
        return step_tracker(self.embedder, chosen, num_frames)

    def stream(
        self,
        video: VideoLike,
        masks: MasksLike,
        *,
        propagator: PropagatorLike = None,
        max_frames: int | None = None,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        progress: bool = False,
        adapt: AdaptLike = None,
        confidence: list[float] | None = None,
    ) -> Iterator[np.ndarray]:
        """Track the objects of `masks` (the first frame's, or ``{frame index: mask}``: module docstring) through
        `video`, yielding one ``np.uint8 H W`` mask of object ids per frame as soon as it exists (a given frame:
        its mask, void as background). Frames are read, embedded and propagated one at a time: memory does not
        grow with the video's length. max_frames: only the first N. adapt: a copy of the net trained on this
        video first (module docstring; from the mask of frame 0); an iterator video then holds the frames the
        adaptation reads ahead (``adapt.max_frames``), a file is read twice instead. confidence (optional): a list
        that gets each frame's confidence when the video ends (`vidcolor.tasks.segments.label_confidence`).
        Argument types: ``help(vidcolor.api)``."""
        _check_options(max_frames=max_frames, folder_fps=folder_fps)
        frames, annotations, num_frames, reread = _open_frames(video, masks, max_frames, folder_fps)
        tracker = self.segment_tracker(propagator, progress, adapt)
        for _, out in tracker.stream(frames, annotations, num_frames=num_frames, reread=reread, confidence=confidence):
            yield out

    def track(
        self,
        video: VideoLike,
        masks: MasksLike,
        *,
        propagator: PropagatorLike = None,
        max_frames: int | None = None,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        progress: bool = False,
        adapt: AdaptLike = None,
        return_confidence: bool = False,
    ):
        """Track the objects of `masks` (the first frame's, or ``{frame index: mask}``) through `video`:
        ``np.uint8 T H W`` object ids (0 = background), the masks `vidcolor track` writes (masks/<t>.png). The
        masks are held; frames are not (see `stream`). return_confidence: ``(masks, float32 T)`` with each frame's
        confidence (1 on given frames; `vidcolor.suggest_frames` turns it into the frames to fix next).
        Argument types: ``help(vidcolor.api)``."""
        confidence: list[float] = []
        masks_out = list(
            self.stream(
                video,
                masks,
                propagator=propagator,
                max_frames=max_frames,
                folder_fps=folder_fps,
                progress=progress,
                adapt=adapt,
                confidence=confidence,
            )
        )
        stacked = np.stack(masks_out)  # T H W
        return (stacked, np.asarray(confidence, np.float32)) if return_confidence else stacked

    def track_to(
        self,
        video: str | os.PathLike,
        masks: MasksLike,
        out: str | os.PathLike,
        *,
        propagator: PropagatorLike = None,
        max_frames: int | None = None,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        progress: bool | Progress = False,
        adapt: AdaptLike = None,
        overwrite: bool = False,
    ) -> Path:
        """Track a video file or frame folder and write what `vidcolor track` writes into `out`, frame by frame:
        ``masks/00000.png ...`` (palette PNGs; the folder appears whole or not at all), ``overlay.mp4``,
        ``strip.png``, ``confidence.csv`` and ``confidence.png``. masks: the first frame's, ``{frame index:
        mask}`` or a folder of PNGs named by frame index (`vidcolor track ... annotations=DIR`). Returns `out`.
        An ``out/masks/`` holding files an earlier run did not write is refused (InputError) unless `overwrite`.
        progress: bars (frames, and the adaptation's steps), or a callback ``progress(frames done, frames in all or
        None)`` told of each frame (a GUI's; it may raise to stop the job), the adaptation's bar then shown too.
        Argument types: ``help(vidcolor.api)``."""
        from vidcolor.tasks import videos

        _check_options(max_frames=max_frames, folder_fps=folder_fps)
        if not isinstance(video, (str, os.PathLike)):
            raise InputError(
                f"video={_shown_arg(video)}: track_to reads a video file or frame folder (its path); "
                "for frames in memory use track() or stream() and write the masks yourself"
            )
        check_apart(out, {"video": video, "masks": masks if isinstance(masks, (str, os.PathLike)) else None})
        out = writable_dir(out)
        opened = _open_video(video, masks, folder_fps, max_frames)
        tracker = self.segment_tracker(propagator, adapt=adapt, adapt_progress=bool(progress))
        videos.track_video(
            tracker, opened, out, max_frames, progress=progress, folder_fps=folder_fps, overwrite=overwrite
        )
        return out

    # -- points -----------------------------------------------------------------------------------------------------

    def track_points(
        self,
        video: VideoLike,
        points: PointsLike,
        *,
        propagator: PropagatorLike = None,
        max_frames: int | None = None,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        keypoints: Mapping[str, Any] | None = None,
        progress: bool = False,
        adapt: AdaptLike = None,
        annotations: Mapping[int, PointsLike] | None = None,
    ) -> PointTracks:
        """Track first-frame points through `video` (read whole): `PointTracks` with ``xy float32 T J 2`` (x, y)
        pixels. A point whose label mass vanishes (score < 0.001) is not visible from then on (NaN position);
        occlusion is otherwise not detected. keypoints: how points become labels (conf/keypoints/default.yaml:
        encode binary | gaussian, sigma, decode argmax | soft_topk). annotations: points given on later frames,
        ``{frame index: points}`` (a file, a mapping by name or ``J 2`` in frame 0's order; a named point left out
        is not visible from that frame until it is given again), output as given and kept as references.
        Argument types: ``help(vidcolor.api)``."""
        _check_options(max_frames=max_frames, folder_fps=folder_fps)
        if annotations and self.method != "pointer":
            raise InputError(f"annotations: points on later frames need the pointer, not the {self.method} baseline")
        frames = _read_frames(video, max_frames, folder_fps)  # T H W 3
        names, xy0, source = _read_points(points)
        check_inside(xy0, names, frames.shape[1:3], source)
        tracker = self.keypoint_tracker(propagator, keypoints, progress, adapt)
        if self.method != "pointer":  # positions only
            xy = np.asarray(tracker(frames, xy0, np.ones(len(xy0), bool)), np.float32)  # T J 2
            visible = np.asarray(np.isfinite(xy).all(-1))  # T J
            return PointTracks(names, xy, visible, np.asarray(visible, np.float32))
        given = {}
        for t, later in (annotations or {}).items():
            given[t] = _points_on(later, names, frames.shape[1:3], t)
        track = tracker.track(frames, xy0, np.ones(len(xy0), bool), given).without_lost()
        return PointTracks(names, track.xy, track.visible, track.score)

    # -- colors -----------------------------------------------------------------------------------------------------

    def colorize(
        self,
        video: VideoLike,
        reference_frames: Sequence[int] | Mapping[int, np.ndarray] = (0,),
        *,
        decode: Literal["expected", "argmax"] = "expected",
        propagator: PropagatorLike = None,
        max_frames: int | None = None,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        num_colors: int = 16,
        seed: int = 0,
        progress: bool = False,
    ) -> np.ndarray:
        """Colorize `video` (read whole; only each frame's L is used) from the true colors of its reference frames:
        ``np.uint8 T H W 3`` RGB, each frame's own L with propagated ab (paper Sec. 4.2).

        reference_frames: frame indices whose own colors are given (the paper: [0]), or {index: ``uint8 H W 3``
        RGB image}; decode: "expected" (sum_k p_k centroid_k) or "argmax". A model without color bins (random
        weights, exports, modules) gets `num_colors` k-means bins fitted on the references (seeded by `seed`).
        Argument types: ``help(vidcolor.api)``."""
        from vidcolor.data.bins import fit_colors_from_frames
        from vidcolor.tasks.colors import Colorizer, reference_indices

        _check_options(max_frames=max_frames, folder_fps=folder_fps, num_colors=num_colors, seed=seed)
        self._needs_embedder("colorize")
        frames = _read_frames(video, max_frames, folder_fps)  # T H W 3
        if isinstance(reference_frames, Mapping):
            indices = reference_indices(list(reference_frames), len(frames))  # non-empty, in 0..T-1: else one line
            refs = {}
            for t, (key, image) in zip(indices, reference_frames.items()):
                image = np.asarray(image)
                if image.dtype != np.uint8 or image.shape != frames.shape[1:]:
                    raise InputError(
                        f"reference_frames[{key}]: a reference is a uint8 H W 3 RGB image of the "
                        f"video's size {frames.shape[1:]}, got {image.dtype} {image.shape}"
                    )
                refs[t] = image
            references = np.stack(list(refs.values()))  # R H W 3
        else:
            indices = reference_indices(reference_frames, len(frames))
            refs, references = {t: frames[t] for t in indices}, frames[indices]  # R H W 3
        centroids = self.centroids
        if centroids is None:  # no bins of its own: the refs'
            centroids = fit_colors_from_frames([references], k=int(num_colors), seed=int(seed))
        colorizer = Colorizer(
            self.embedder, self.resolve_propagator(propagator), centroids, decode=decode, progress=progress
        )
        return colorizer(frames, refs)  # T H W 3

    # -- embeddings -------------------------------------------------------------------------------------------------

    def embed(
        self,
        frames: VideoLike,
        *,
        clip_len: int = 4,
        max_frames: int | None = None,
        folder_fps: float = DEFAULT_FOLDER_FPS,
        progress: bool = False,
    ) -> torch.Tensor:
        """Embeddings of every frame as read (no resize): ``torch.float32 T D h w`` on the CPU, h w = ceil(H / s),
        ceil(W / s) for the net's stride s (8); a clip-wise net embeds consecutive clips of `clip_len` frames, as
        `vidcolor embed-pca` does. Argument types: ``help(vidcolor.api)``."""
        from vidcolor.inference import embed_video, embedder_input

        _check_options(max_frames=max_frames, folder_fps=folder_fps, clip_len=clip_len)
        self._needs_embedder("embed")
        video = _read_frames(frames, max_frames, folder_fps)  # T H W 3
        x, _ = embedder_input(self.embedder, video)  # T C H W, as the net declares
        return embed_video(self.embedder, x, clip_len=int(clip_len), progress=progress)  # T D h w


# -- configs ----------------------------------------------------------------------------------------------------------


class _open_struct:  # noqa: N801 - a context manager used like a function
    """Lift a composed config's struct flag for the block (keys it does not have may be added)."""

    def __init__(self, cfg: DictConfig):
        self.cfg = cfg

    def __enter__(self) -> DictConfig:
        from omegaconf import OmegaConf

        OmegaConf.set_struct(self.cfg, False)
        return self.cfg

    def __exit__(self, *exc: object) -> None:
        from omegaconf import OmegaConf

        OmegaConf.set_struct(self.cfg, True)


def _describe(propagator: PropagatorLike) -> str:
    """A propagator given to `load`, as a preset's name."""
    if isinstance(propagator, str):
        return propagator
    if isinstance(propagator, Mapping):
        return f"the model's with {dict(propagator)}"
    return repr(propagator)


# -- inputs -----------------------------------------------------------------------------------------------------------


def _check_options(**values: Any) -> None:
    """An API call's option values, each by the rule the commands use (`vidcolor.options.check_values`)."""
    check_values(values)


def _shown_arg(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"<array {value.dtype} {value.shape}>"
    text = repr(value)
    return text if len(text) <= 80 else f"<{type(value).__name__}>"


def _check_video_arg(video: Any) -> None:
    """A video as the API takes it (a path, ``uint8 T H W 3``, an iterable of frames), else one InputError."""
    if isinstance(video, (str, os.PathLike, np.ndarray)):
        return
    if video is None or isinstance(video, (bytes, Mapping)) or not isinstance(video, Iterable):
        raise InputError(
            f"video={_shown_arg(video)}: give a video file or frame folder path, a uint8 T H W 3 "
            "array or an iterable of uint8 H W 3 frames"
        )


def _check_frames(frames: np.ndarray, what: str = "video") -> np.ndarray:
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise InputError(f"{what}: frames must be uint8 T H W 3 RGB with T >= 1, got {frames.dtype} {frames.shape}")
    return frames


def _open_frames(
    video: VideoLike, masks: MasksLike, max_frames: int | None, folder_fps: float
) -> tuple[Iterator[np.ndarray], dict[int, np.ndarray], int | None, Callable[[], Iterator[np.ndarray]] | None]:
    """(frames one at a time ``uint8 H W 3``, the checked masks ``{t: uint8 H W}``, the frame count if known, a
    function giving a fresh iterator over the same frames when the video can be read again, else None)."""
    from vidcolor.io.video import frame_limit, iter_video, one_size
    from vidcolor.tasks import videos

    max_frames = frame_limit(max_frames)
    _check_video_arg(video)
    reread: Callable[[], Iterator[np.ndarray]] | None = None
    if isinstance(video, (str, os.PathLike)):
        opened = _open_video(video, masks, folder_fps, max_frames)

        def reread() -> Iterator[np.ndarray]:
            return iter_video(opened.video, folder_fps, max_frames)

        return reread(), opened.annotations, opened.num_frames, reread
    if isinstance(video, np.ndarray):
        array = _check_frames(video[:max_frames] if max_frames else video)
        frames: Iterator[np.ndarray] = iter(array)
        num_frames: int | None = len(array)

        def reread() -> Iterator[np.ndarray]:
            return iter(array)
    else:
        frames = iter(itertools.islice(video, max_frames) if max_frames else video)
        num_frames = None
    first = next(frames, None)
    if first is None:
        raise InputError("video: holds no frames")
    first = np.asarray(first)
    _check_frames(first[None], "video")
    frames = one_size(itertools.chain([first], (np.asarray(f) for f in frames)), "video")  # each H W 3
    size_hw = (int(first.shape[0]), int(first.shape[1]))
    if isinstance(masks, Mapping) or (isinstance(masks, (str, os.PathLike)) and Path(masks).is_dir()):
        annotations = videos.read_annotations(masks, size_hw)
        if num_frames is not None and max(annotations) >= num_frames:
            raise InputError(
                f"annotations: a mask of frame {max(annotations)} is given, the video has "
                f"{num_frames} frames (frames count from 0)"
            )
    else:
        annotations = {0: videos.first_mask(_mask_arg(masks), size_hw)}
    return frames, annotations, num_frames, reread


def _open_video(video, masks: MasksLike, folder_fps: float, max_frames: int | None):
    """`vidcolor.tasks.videos.open_video` of a video file or folder with masks of frame 0, of any frames
    (a mapping) or a folder of PNGs named by frame index."""
    from vidcolor.tasks import videos

    if isinstance(masks, Mapping):
        return videos.open_video(video, None, folder_fps, max_frames, annotations=masks)
    if isinstance(masks, (str, os.PathLike)) and Path(masks).is_dir():
        return videos.open_video(video, None, folder_fps, max_frames, annotations=masks)
    return videos.open_video(video, _mask_arg(masks), folder_fps, max_frames)


def _mask_arg(first_mask: MaskLike) -> str | os.PathLike | np.ndarray:
    """A mask path as given, anything else as an array (`tasks.videos.open_video` takes both)."""
    return first_mask if isinstance(first_mask, (str, os.PathLike)) else np.asarray(first_mask)


def suggest_frames(confidence, k: int = 1, annotated=(0,)) -> list[int]:
    """The k frames a user should annotate next, best first, from a tracker's per-frame confidence ``float T``
    (`Model.track(..., return_confidence=True)`, `StepTracker.confidence`), never one of `annotated`
    (`vidcolor.tasks.annotations.suggest_frames`: lowest confidence times the frames it would correct)."""
    return suggest(confidence, k, annotated)


def _read_frames(video: VideoLike, max_frames: int | None, folder_fps: float) -> np.ndarray:
    """A whole video ``np.uint8 T H W 3`` (the first `max_frames`)."""
    from vidcolor.io.video import frame_limit, one_size, read_video_limited

    max_frames = frame_limit(max_frames)
    _check_video_arg(video)
    if isinstance(video, (str, os.PathLike)):
        frames, _ = read_video_limited(video, folder_fps, max_frames)
        return frames
    if isinstance(video, np.ndarray):
        return _check_frames(video[:max_frames] if max_frames else video)
    frames_list = list(
        one_size((np.asarray(f) for f in (itertools.islice(video, max_frames) if max_frames else video)), "video")
    )
    if not frames_list:
        raise InputError("video: holds no frames")
    return _check_frames(np.stack(frames_list))


def _points_on(points: PointsLike, names: list[str], size_hw, t) -> tuple[np.ndarray, np.ndarray]:
    """Points given on frame t as (``float64 J 2`` in the order of frame 0's `names`, ``bool J`` visible): by name
    from a file or a mapping (names left out: not visible; unknown names: one InputError), else ``J 2`` in order."""
    got, xy, source = _read_points(points)
    check_inside(xy, got, size_hw, f"{source} (frame {t})")
    if isinstance(points, (str, os.PathLike, Mapping)):
        unknown = sorted(set(got) - set(names))
        if unknown:
            raise InputError(f"{source} (frame {t}): points {unknown} are not among frame 0's ({', '.join(names)})")
        at = {name: i for i, name in enumerate(got)}
        out = np.full((len(names), 2), np.nan)
        for j, name in enumerate(names):
            if name in at:
                out[j] = xy[at[name]]
        return out, np.isfinite(out).all(-1)
    if len(xy) != len(names):
        raise InputError(f"points of frame {t}: {len(xy)} given, frame 0 has {len(names)}")
    return xy, np.ones(len(xy), bool)


def _read_points(points: PointsLike) -> tuple[list[str], np.ndarray, str]:
    """(names, ``float64 J 2`` (x, y), where they came from) from a file, a mapping or an array-like."""
    if isinstance(points, (str, os.PathLike)):
        names, xy = read_points(points)
        return names, xy, str(points)
    if isinstance(points, Mapping):
        names = [str(k) for k in points]
        values: Any = [points[k] for k in points]
    else:
        values = points
        names = []
    try:
        xy = np.asarray(values, dtype=np.float64)  # J 2 (x, y)
    except (TypeError, ValueError) as err:
        raise InputError(f"points: expected J 2 (x, y) pixels, got {type(points).__name__} ({err})") from None
    if xy.ndim != 2 or xy.shape[1] != 2 or not len(xy):
        raise InputError(f"points: expected J 2 (x, y) pixels with J >= 1, got shape {xy.shape}")
    if not np.isfinite(xy).all():
        raise InputError("points: every (x, y) must be a finite number of pixels")
    return names or [str(j) for j in range(len(xy))], xy, "points"
