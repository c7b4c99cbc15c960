"""JHMDB reader: 1-based -> 0-based (x, y) exactly on a synthetic .mat, the real jhmdb-mini sample lands on the
person, splits, and one-line errors for missing / garbled / mismatched files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io
from PIL import Image

from vidcolor.errors import InputError
from vidcolor.io import jhmdb


def _make_root(tmp_path, T=3, png_frames=None, split_lines=None):
    """A one-video JHMDB root: frames 00001.png.., pos_img 2 x 15 x T with x = 10 + j + t, y = 100 + j (1-based)."""
    frames_dir = tmp_path / "Rename_Images" / "run" / "clip_a"
    frames_dir.mkdir(parents=True)
    for t in range(T if png_frames is None else png_frames):
        Image.fromarray(np.full((24, 32, 3), 10 * t, np.uint8)).save(frames_dir / f"{t + 1:05d}.png")
    j, t = np.meshgrid(np.arange(15), np.arange(T), indexing="ij")  # 15 T
    pos = np.stack([10.0 + j + t, 100.0 + j + 0 * t])  # 2 15 T
    mat_dir = tmp_path / "joint_positions" / "run" / "clip_a"
    mat_dir.mkdir(parents=True)
    scipy.io.savemat(mat_dir / "joint_positions.mat", {"pos_img": pos, "scale": np.ones(T)})
    if split_lines is not None:
        (tmp_path / "splits").mkdir()
        (tmp_path / "splits" / "run_test_split1.txt").write_text("\n".join(split_lines) + "\n")
    return tmp_path


def test_synthetic_mat_converted_to_zero_based_xy(tmp_path):
    root = _make_root(tmp_path)
    sample = jhmdb.read_sample(root, "run/clip_a")
    assert sample.frames.shape == (3, 24, 32, 3) and sample.keypoints.shape == (3, 15, 2)
    assert sample.keypoints[2, 4].tolist() == [10 + 4 + 2 - 1, 100 + 4 - 1]  # (x, y), minus 1
    assert sample.frames[2, 0, 0, 0] == 20  # frames in order
    assert sample.visible.all()
    assert jhmdb.resolve(root, "clip_a") == jhmdb.JhmdbVideoRef("run", "clip_a")


def test_splits(tmp_path):
    root = _make_root(tmp_path, split_lines=["clip_a.avi 2", "clip_b.avi 1"])
    assert [r.key for r in jhmdb.list_videos(root, split=1, subset="test")] == ["run/clip_a"]
    assert jhmdb.list_videos(root, split=1, subset="train") == []
    with pytest.raises(InputError, match="split2"):
        jhmdb.list_videos(root, split=2)


def test_errors(tmp_path):
    root = _make_root(tmp_path / "a", png_frames=2)
    with pytest.raises(InputError, match="3 annotated frames but 2 PNGs"):
        jhmdb.read_sample(root, "run/clip_a")
    root = _make_root(tmp_path / "b")
    (root / "joint_positions" / "run" / "clip_a" / "joint_positions.mat").write_bytes(b"garbage" * 20)
    with pytest.raises(InputError, match="joint_positions.mat"):
        jhmdb.read_sample(root, "run/clip_a")
    with pytest.raises(InputError, match="Rename_Images"):
        jhmdb.list_videos(tmp_path / "nowhere")
    root = _make_root(tmp_path / "c")
    mat = root / "joint_positions" / "run" / "clip_a" / "joint_positions.mat"
    scipy.io.savemat(mat, {"pos_img": np.ones((2, 14, 3))})  # 14 joints, not 15
    with pytest.raises(InputError, match="2 x 15 x T"):
        jhmdb.read_sample(root, "run/clip_a")


def test_skeleton_definition():
    assert len(jhmdb.JOINT_NAMES) == 15
    edges = jhmdb.SKELETON_EDGES
    assert all(0 <= a < 15 and 0 <= b < 15 for a, b in edges)
    assert {i for e in edges for i in e} == set(range(15)) and len(edges) == 14  # a tree over all joints


@pytest.mark.shared_data
def test_real_sample_joints_on_the_person(jhmdb_root):
    refs = jhmdb.list_videos(jhmdb_root)
    assert len(refs) == 1
    s = jhmdb.read_sample(jhmdb_root, refs[0])
    assert s.frames.shape == (40, 240, 320, 3) and s.keypoints.shape == (40, 15, 2)  # the PNGs, not the 48-frame avi
    T, H, W = s.frames.shape[:3]
    kp = s.keypoints
    assert (kp[..., 0] >= 0).all() and (kp[..., 0] < W).all() and (kp[..., 1] >= 0).all() and (kp[..., 1] < H).all()
    gray = s.frames.astype(np.float64).mean(-1)  # T H W

    def dark_at(xy):  # median gray of the 3x3 pixels at (x, y), per frame, vs the frame's median
        x, y = np.round(xy).astype(int).T
        return np.array(
            [
                np.median(gray[t, y[t] - 1 : y[t] + 2, x[t] - 1 : x[t] + 2]) < 40 < np.median(gray[t]) - 50
                for t in range(T)
            ]
        )

    # the goalkeeper wears a black shirt on a grass / sky / goal-net scene: the belly joint sits on it in most frames
    # (measured: 33 of 40; in the others the ball or the white shirt number covers it)
    belly = kp[:, jhmdb.JOINT_NAMES.index("belly")]  # T 2 (x, y)
    assert dark_at(belly).mean() >= 0.75
    assert dark_at(belly[:, ::-1].clip(0, H - 2)).mean() <= 0.1  # (y, x) swapped: off the shirt
    for t in range(T):
        # anatomy in image coordinates (y grows downwards): face above neck above belly, ankles lowest
        y_of = {n: kp[t, i, 1] for i, n in enumerate(jhmdb.JOINT_NAMES)}
        assert y_of["face"] < y_of["neck"] < y_of["belly"] < min(y_of["left_ankle"], y_of["right_ankle"])
    # the joints' box is a small, person-sized part of the frame
    w, h = np.ptp(kp[..., 0], axis=1), np.ptp(kp[..., 1], axis=1)
    assert (w < W / 2).all() and (h > 60).all() and (h < H).all()


@pytest.mark.shared_data
def test_evaluate_jhmdb_oracle_and_identity(jhmdb_root, tmp_path):
    import json

    from vidcolor.baselines.identity import IdentityKeypointTracker
    from vidcolor.evaluation.keypoints import evaluate_jhmdb
    from vidcolor.metrics.pck import pck

    s = jhmdb.read_sample(jhmdb_root, jhmdb.list_videos(jhmdb_root)[0])
    oracle = lambda frames, kp0, vis0: s.keypoints + 0.0  # the GT itself: frames aligned?
    out = evaluate_jhmdb(oracle, jhmdb_root)
    assert out["protocol"] == "crw" and all(out[f"pck@{a}"] == 1.0 for a in (0.1, 0.2, 0.3, 0.4, 0.5))
    ident = evaluate_jhmdb(IdentityKeypointTracker(), jhmdb_root, protocol="bbox", out_dir=tmp_path)
    direct = pck(np.broadcast_to(s.keypoints[:1], s.keypoints.shape), s.keypoints, s.visible, "bbox")
    assert ident["pck@0.2"] == pytest.approx(direct["pck@0.2"]) and ident["pck@0.1"] <= ident["pck@0.5"] < 1
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["protocol"] == "bbox" and saved["pck@0.5"] == pytest.approx(ident["pck@0.5"])
    assert len(list((tmp_path / "skeletons").glob("*.png"))) == 1


def test_eval_scores_the_official_split_test_list(tmp_path):
    """`vidcolor eval jhmdb.split=1` scores only split 1's test videos ("<video>.avi 2"), as the papers report."""
    from vidcolor.cli.evaluate import run
    from vidcolor.config import compose

    root = _make_root(tmp_path / "root", split_lines=["clip_a.avi 2", "clip_b.avi 1"])

    def evaluate(*extra):
        cfg = compose(
            "eval",
            overrides=[
                "method=identity",
                "tasks=[jhmdb]",
                f"jhmdb.root={root}",
                f"paths.output_dir={tmp_path / 'out'}",
                "progress=false",
                *extra,
            ],
        )
        run(cfg)
        return json.loads((tmp_path / "out" / "jhmdb" / "metrics.json").read_text())

    assert evaluate("jhmdb.split=1")["videos"] == ["run/clip_a"]
    with pytest.raises(InputError, match="split3"):
        evaluate("jhmdb.split=3")
