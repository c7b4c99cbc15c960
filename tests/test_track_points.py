"""`vidcolor track-points`: first-frame (x, y) points through a video -> CSV / JSON tracks and an overlay."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic import make_moving_texture_video

from vidcolor.errors import InputError
from vidcolor.io.points import read_points

VIDCOLOR = str(Path(sys.executable).with_name("vidcolor"))
SHIFT, PATCH, START = (2, 1), 16, (8, 8)  # the patch moves 2 px right, 1 px down per frame


@pytest.fixture
def clip(tmp_path):
    video, _ = make_moving_texture_video(
        tmp_path / "clip.mp4", num_frames=8, shift_xy=SHIFT, patch=PATCH, start_xy=START
    )
    return video


def _run(tmp_path, video, points, *extra):
    from vidcolor.cli.track_points import run
    from vidcolor.config import compose

    cfg = compose(
        "track_points",
        overrides=[f"video={video}", f"points={points}", f"out={tmp_path / 'out'}", "device=cpu", *extra],
        return_hydra_config=True,
    )  # as a command line
    return run(cfg)


def _truth(t: int, x0: float, y0: float) -> np.ndarray:
    return np.array([x0 + SHIFT[0] * t, y0 + SHIFT[1] * t])


def test_points_follow_the_moving_patch(tmp_path, clip):
    pts = tmp_path / "pts.json"
    pts.write_text(json.dumps([{"name": "centre", "x": 16, "y": 16}, {"name": "corner", "x": 11, "y": 11}]))
    xy = _run(tmp_path, clip, pts, "method=flow")
    truth = np.stack([[_truth(t, 16, 16), _truth(t, 11, 11)] for t in range(8)])
    assert np.abs(xy - truth).max() < 1.5  # the flow baseline follows it to a pixel
    out = tmp_path / "out"
    with open(out / "points.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 16 and rows[-1]["name"] == "corner" and rows[0]["frame"] == "0"
    assert abs(float(rows[-1]["x"]) - truth[-1, 1, 0]) < 1.5
    data = json.loads((out / "points.json").read_text())
    assert data["names"] == ["centre", "corner"] and len(data["frames"]) == 8
    assert (out / "overlay.mp4").is_file() and (out / "strip.png").is_file()


def test_shipped_model_points_are_tracks_on_the_frame(tmp_path, clip):
    """The pointer path with no ckpt (the shipped model, its preset): frame 0 is the given point exactly, every
    later frame a position on the frame with a score in [0, 1]. (How well the small shipped net follows this
    64x64 toy is a property of the model, reported in the README, not asserted here.)"""
    pts = tmp_path / "pts.csv"
    pts.write_text("name,x,y\ncentre,16,16\nedge,40.5,9\n")
    xy = _run(tmp_path, clip, pts, "adapt=none")  # its tracker (adaptation: test_adapt.py)
    assert xy.shape == (8, 2, 2) and np.array_equal(xy[0], [[16, 16], [40.5, 9]])
    data = json.loads((tmp_path / "out" / "points.json").read_text())
    scores = np.array([f["score"] for f in data["frames"]])  # T J
    visible = np.array([f["visible"] for f in data["frames"]])
    assert ((scores >= 0) & (scores <= 1)).all()
    assert np.array_equal(visible[1:], scores[1:] >= 1e-3)  # a point whose label mass is gone is written as lost
    assert np.isnan(xy[~visible]).all() and (xy[visible] >= 0).all() and (xy[visible] <= 63).all()


def test_points_files(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps({"nose": [3, 4], "tail": [5.5, 6]}))
    names, xy = read_points(tmp_path / "a.json")
    assert names == ["nose", "tail"] and xy.tolist() == [[3, 4], [5.5, 6]]
    (tmp_path / "b.csv").write_text("x,y\n1,2\n3,4\n")
    names, xy = read_points(tmp_path / "b.csv")
    assert names == ["0", "1"] and xy.tolist() == [[1, 2], [3, 4]]
    for name, text, match in (
        ("e.csv", "", "empty"),
        ("w.csv", "a,b\n1,2\n", "no x and y"),
        ("n.csv", "x,y\n1,abc\n", "not a number"),
        ("h.json", '[{"x": 1}]', "no x and y"),
        ("r.json", '[{"name": "a", "x": 1, "y": 1}, {"name": "a", "x": 2, "y": 2}]', "repeat"),
        ("z.txt", "1 2", "format"),
    ):
        (tmp_path / name).write_text(text)
        with pytest.raises(InputError, match=match):
            read_points(tmp_path / name)


@pytest.mark.parametrize("case", ["outside", "empty", "columns"])
def test_bad_points_are_one_line_exit_2(tmp_path, clip, case):
    path = tmp_path / "pts.csv"
    path.write_text({"outside": "name,x,y\na,70,3\n", "empty": "", "columns": "u,v\n1,2\n"}[case])
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    res = subprocess.run(
        [
            VIDCOLOR,
            "track-points",
            f"video={clip}",
            f"points={path}",
            "method=identity",
            f"out={tmp_path / 'out'}",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert lines[0].startswith("vidcolor track-points: error: ") and str(path) in lines[0]
    assert not (tmp_path / "out" / "points.csv").exists()
