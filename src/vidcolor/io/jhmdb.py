"""JHMDB reader: frames, the 15 puppet joints, the official splits.

Layout (as distributed):
    <root>/Rename_Images/<class>/<video>/00001.png ...          (the annotated frames; use these, not the .avi)
    <root>/joint_positions/<class>/<video>/joint_positions.mat  (`pos_img`: 2 x 15 x T, MATLAB 1-based (x, y))
    <root>/splits/<class>_test_split<k>.txt                     (optional; lines "<video>.avi <1|2>", 2 = test)

Coordinates returned: `(x, y)` 0-based pixels of the PNG frames (pos_img - 1), float. The .avi next to the
images is not frame-aligned with the annotations (jhmdb-mini: 48 decoded frames vs 40 annotated), so the PNGs are
the frames of record.

Visibility: JHMDB's puppet annotates every joint on every frame (a joint may lie outside the image); all finite
joints are marked visible, which is what CRW / UVC / TimeCycle's JHMDB evaluation counts.
"""

# Function-local imports: Pillow and SciPy only when JHMDB is read.

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vidcolor.errors import InputError
from vidcolor.io.paths import input_path

# pos_img joint order (JHMDB's README / puppet definition).
JOINT_NAMES: tuple[str, ...] = (
    "neck",
    "belly",
    "face",
    "right_shoulder",
    "left_shoulder",
    "right_hip",
    "left_hip",
    "right_elbow",
    "left_elbow",
    "right_knee",
    "left_knee",
    "right_wrist",
    "left_wrist",
    "right_ankle",
    "left_ankle",
)
NUM_JOINTS = len(JOINT_NAMES)

# Skeleton edges (indices into JOINT_NAMES), for drawing only.
SKELETON_EDGES: tuple[tuple[int, int], ...] = (
    (2, 0),  # face - neck
    (0, 1),  # neck - belly
    (0, 3),
    (3, 7),
    (7, 11),  # right arm
    (0, 4),
    (4, 8),
    (8, 12),  # left arm
    (1, 5),
    (5, 9),
    (9, 13),  # right leg
    (1, 6),
    (6, 10),
    (10, 14),  # left leg
)

_FRAME_RE = re.compile(r"^(\d{5})\.png$")


@dataclass(frozen=True)
class JhmdbVideoRef:
    """One video of the dataset: `cls/name` (the .avi name without extension)."""

    cls: str
    name: str

    @property
    def key(self) -> str:
        return f"{self.cls}/{self.name}"


@dataclass
class JhmdbSample:
    """One annotated video. frames: uint8 T H W 3 RGB; keypoints: float64 T J 2 (x, y) 0-based px; visible: bool T J."""

    ref: JhmdbVideoRef
    frames: np.ndarray
    keypoints: np.ndarray
    visible: np.ndarray


def list_videos(root: str | Path, split: int | None = None, subset: str = "test") -> list[JhmdbVideoRef]:
    """Videos that have both frames and joints, sorted; with `split` (1-3), only those of `subset` ("test"/"train").

    The split lists live in `<root>/splits/` (JHMDB's `<class>_test_split<k>.txt`: "<video>.avi 1" = train,
    "<video>.avi 2" = test).
    """
    root = input_path(root)
    images = root / "Rename_Images"
    if not images.is_dir():
        raise InputError(f"{images}: not found; pass the JHMDB root that holds Rename_Images/ and joint_positions/")
    refs = sorted(
        JhmdbVideoRef(d.parent.name, d.name)
        for d in images.glob("*/*")
        if d.is_dir() and (root / "joint_positions" / d.parent.name / d.name / "joint_positions.mat").is_file()
    )
    if split is None:
        return refs
    wanted = _read_split(root, split, subset)
    return [r for r in refs if r.key in wanted]


def _read_split(root: Path, split: int, subset: str) -> set[str]:
    if subset not in ("train", "test"):
        raise InputError(f"subset {subset!r}: use 'train' or 'test'")
    files = sorted((root / "splits").glob(f"*_test_split{split}.txt"))
    if not files:
        raise InputError(f"{root / 'splits'}: no *_test_split{split}.txt files; put JHMDB's split lists there")
    want = "2" if subset == "test" else "1"
    keys: set[str] = set()
    for f in files:
        cls = f.name[: -len(f"_test_split{split}.txt")]
        for n, line in enumerate(f.read_text().splitlines(), 1):
            if not line.strip():
                continue
            parts = line.split()
            if len(parts) != 2 or parts[1] not in ("1", "2"):
                raise InputError(f"{f}:{n}: expected '<video>.avi <1|2>', got {line!r}")
            if parts[1] == want:
                keys.add(f"{cls}/{Path(parts[0]).stem}")
    return keys


def resolve(root: str | Path, video: str | JhmdbVideoRef) -> JhmdbVideoRef:
    """Accept a ref, "<class>/<video>" or a bare video name (looked up among the classes)."""
    if isinstance(video, JhmdbVideoRef):
        return video
    if "/" in video:
        cls, name = video.split("/", 1)
        return JhmdbVideoRef(cls, name)
    hits = [r for r in list_videos(root) if r.name == video]
    if len(hits) != 1:
        raise InputError(f"{root}: video {video!r} found {len(hits)} times; name it as '<class>/<video>'")
    return hits[0]


def read_joints(mat_path: str | Path) -> np.ndarray:
    """`pos_img` of a joint_positions.mat as float64 T J 2, (x, y) 0-based px (MATLAB's 1-based minus 1)."""
    mat_path = Path(mat_path)
    if not mat_path.is_file():
        raise InputError(f"{mat_path}: joint file not found")
    import scipy.io

    try:
        mat = scipy.io.loadmat(str(mat_path))
    except Exception as err:  # scipy raises several types for garbled files
        raise InputError(f"{mat_path}: not a readable .mat file ({type(err).__name__}); re-extract JHMDB") from None
    pos = mat.get("pos_img")
    if pos is None or pos.ndim != 3 or pos.shape[0] != 2 or pos.shape[1] != NUM_JOINTS:
        shape = None if pos is None else pos.shape
        raise InputError(f"{mat_path}: expected 'pos_img' of shape 2 x {NUM_JOINTS} x T, got {shape}")
    return np.transpose(pos.astype(np.float64), (2, 1, 0)) - 1.0  # 2 J T -> T J 2, 1-based -> 0-based


def frame_paths(frames_dir: Path) -> list[Path]:
    """The numbered PNGs 00001.png .. 0000T.png of one video (checked to be contiguous)."""
    if not frames_dir.is_dir():
        raise InputError(f"{frames_dir}: frame folder not found")
    paths = sorted(p for p in frames_dir.iterdir() if _FRAME_RE.match(p.name))
    numbers = [int(_FRAME_RE.match(p.name).group(1)) for p in paths]
    if not paths or numbers != list(range(1, len(paths) + 1)):
        raise InputError(f"{frames_dir}: expected frames 00001.png .. numbered without gaps")
    return paths


def read_sample(root: str | Path, video: str | JhmdbVideoRef) -> JhmdbSample:
    """Frames and joints of one video; raises InputError on missing/garbled files or frame-count mismatch."""
    from PIL import Image

    root = Path(root)
    ref = resolve(root, video)
    mat_path = root / "joint_positions" / ref.cls / ref.name / "joint_positions.mat"
    keypoints = read_joints(mat_path)  # T J 2
    paths = frame_paths(root / "Rename_Images" / ref.cls / ref.name)
    if len(paths) != len(keypoints):
        raise InputError(
            f"{mat_path}: {len(keypoints)} annotated frames but {len(paths)} PNGs in "
            f"{paths[0].parent}; the folder and the joints must come from the same JHMDB release"
        )
    frames = []
    for p in paths:
        try:
            with Image.open(p) as im:
                frames.append(np.asarray(im.convert("RGB")))
        except Exception as err:
            raise InputError(f"{p}: unreadable image ({type(err).__name__})") from None
    if len({f.shape for f in frames}) != 1:
        raise InputError(f"{paths[0].parent}: frames differ in size")
    visible = np.isfinite(keypoints).all(-1)  # T J
    return JhmdbSample(ref, np.stack(frames), keypoints, visible)
