"""Tracking vs colorization failures on a DAVIS-layout root (evaluation.failures, `vidcolor eval` task failures).

A synthetic root of four sequences, a 16x16 square moving one 8-px grid cell per frame, each built so that the
tracker and the colorizer succeed or fail in a known way under a stand-in embedder that codes each cell's lightness
(the pointer follows the square when its cells have lightness levels of their own, and is uniform when all cells
look the same):

  good       own levels, colors constant                  -> track ok,   color ok     (d)
  recolor    own levels, the square changes its ab         -> track ok,   color fails  (c)
  flat_same  one lightness, one color everywhere           -> track fails, color ok    (b)
  flat_diff  one lightness, the square has its own ab      -> track fails, color fails (a)

With lengths 5, 3, 3, 4 the table is a=3, b=2, c=2, d=4, odds ratio 3.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from PIL import Image

from vidcolor.data.color import lab_to_rgb, rgb_to_lab
from vidcolor.evaluation.failures import evaluate_failures, first_frame_centroids
from vidcolor.io.images import write_label_png
from vidcolor.metrics.colorization import frame_object_events
from vidcolor.propagate import Propagator

H, W, S = 32, 64, 8  # image, stride: a 4 x 8 grid
L0, STEP = 30.0, 4.0  # lightness levels L0 + STEP * i
GRAY, RED, GREEN = (0.0, 0.0), (40.0, 30.0), (-40.0, 30.0)  # Lab ab
THR = 25.0  # color error threshold: between the good (blurred edges) and bad
LENGTHS = {"good": 5, "recolor": 3, "flat_same": 3, "flat_diff": 4}
EXPECTED = {"good": (False, False), "recolor": (False, True), "flat_same": (True, False), "flat_diff": (True, True)}


class LightnessEmbedder(torch.nn.Module):
    """2D stand-in net: a cell's embedding is a scaled one-hot code of its (quantized) mean lightness."""

    stride = S

    def __init__(self, levels: int = 12, scale: float = 6.0):
        super().__init__()
        self.levels, self.scale = levels, scale
        self.dummy = torch.nn.Parameter(torch.zeros(1))

    def embed_frames(self, gray):  # N 1 H W -> N D h w
        L = F.avg_pool2d(gray, S)[:, 0] * 50.0 + 50.0  # N h w, net input is L / 50 - 1
        idx = ((L - L0) / STEP).round().long().clamp(0, self.levels - 1)
        return F.one_hot(idx, self.levels).permute(0, 3, 1, 2).float() * self.scale


def sequence(kind: str, T: int) -> tuple[np.ndarray, np.ndarray]:
    """(frames uint8 T H W 3, masks uint8 T H W): the square covers cells rows 1-2, cols 1+t .. 2+t."""
    gh, gw = H // S, W // S
    flat = kind.startswith("flat")
    bg_level = np.arange(gh * gw).reshape(gh, gw) % 6  # background levels 0..5 (repeated)
    obj_level = np.arange(4).reshape(2, 2) + 6  # the square's own levels 6..9
    frames, masks = [], []
    for t in range(T):
        level = np.full((gh, gw), 3) if flat else bg_level.copy()
        ab = np.zeros((gh, gw, 2))
        ab[:] = GRAY if kind != "flat_same" else RED
        mask = np.zeros((gh, gw), np.uint8)
        rows, cols = slice(1, 3), slice(1 + t, 3 + t)
        if not flat:
            level[rows, cols] = obj_level
        ab[rows, cols] = GREEN if (kind == "recolor" and t > 0) else RED
        mask[rows, cols] = 1
        lab = np.concatenate([(L0 + STEP * level)[..., None], ab], -1)
        frames.append(lab_to_rgb(np.kron(lab, np.ones((S, S, 1))).astype(np.float32)))
        masks.append(np.kron(mask, np.ones((S, S), np.uint8)))
    return np.stack(frames), np.stack(masks)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """A DAVIS-2017 layout root (lossless PNG frames) with the four sequences and a val listing."""
    base = tmp_path_factory.mktemp("davis")
    for seq, T in LENGTHS.items():
        frames, masks = sequence(seq, T)
        (base / "JPEGImages/480p" / seq).mkdir(parents=True)
        for t in range(T):
            Image.fromarray(frames[t]).save(base / "JPEGImages/480p" / seq / f"{t:05d}.png")
            write_label_png(base / "Annotations/480p" / seq / f"{t:05d}.png", masks[t])
    (base / "ImageSets/2017").mkdir(parents=True)
    (base / "ImageSets/2017/val.txt").write_text("\n".join(LENGTHS) + "\n")
    return base


def centroids() -> np.ndarray:
    """The exact ab of the colors used (as the frames store them) plus two distractor bins."""
    return np.array([GRAY, RED, GREEN, (60.0, -60.0), (-50.0, -40.0)], np.float32)


def propagator() -> Propagator:
    return Propagator(window=3, temperature=0.5)


@pytest.fixture(scope="module")
def report(root, tmp_path_factory):
    out = tmp_path_factory.mktemp("failures")
    return evaluate_failures(
        LightnessEmbedder(), centroids(), propagator(), root, out_dir=out, color_threshold=THR
    ), out


def test_each_sequence_fails_as_built(report):
    rep, _ = report
    for seq, (track_fail, color_fail) in EXPECTED.items():
        ev = [e for e in rep["events"] if e["sequence"] == seq]
        assert [e["frame"] for e in ev] == list(range(1, LENGTHS[seq]))  # frame 0 left out
        for e in ev:
            assert (e["J"] < 0.5) == track_fail, (seq, e)
            assert (e["color_error"] > THR) == color_fail, (seq, e)


def test_table_odds_ratio_and_files(report):
    rep, out = report
    assert (rep["a"], rep["b"], rep["c"], rep["d"]) == (3, 2, 2, 4)
    assert rep["table"] == {
        "track_fail": {"color_fail": 3, "color_ok": 2},
        "track_ok": {"color_fail": 2, "color_ok": 4},
    }
    assert rep["odds_ratio"] == pytest.approx(3.0) and not rep["corrected"]
    assert rep["ci_low"] < 3.0 < rep["ci_high"]
    assert rep["color_threshold_rule"] == "fixed" and rep["color_threshold"] == THR and rep["j_threshold"] == 0.5
    assert "J < 0.5" in rep["rule"] and rep["num_events"] == 11
    saved = json.loads((out / "failures.json").read_text())
    assert saved["odds_ratio"] == pytest.approx(3.0) and saved["table"] == rep["table"]
    png = out / "failures.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not list(out.glob(".*tmp*"))


def test_median_rule_and_max_frames_match_a_hand_count(root):
    """Default threshold = the median of the errors; the table equals a count made by hand from the events."""
    rep = evaluate_failures(
        LightnessEmbedder(), centroids(), propagator(), root, sequences=["good", "flat_diff"], max_frames=3
    )
    assert [e["frame"] for e in rep["events"]] == [1, 2, 1, 2]  # 3 frames each, frame 0 left out
    j = np.array([e["J"] for e in rep["events"]])
    err = np.array([e["color_error"] for e in rep["events"]])
    thr = float(np.median(err))
    assert rep["color_threshold_rule"] == "median" and rep["color_threshold"] == pytest.approx(thr)
    tf, cf = j < 0.5, err > thr
    assert (rep["a"], rep["b"], rep["c"], rep["d"]) == (
        (tf & cf).sum(),
        (tf & ~cf).sum(),
        (~tf & cf).sum(),
        (~tf & ~cf).sum(),
    )
    assert rep["corrected"]  # b = c = 0: +0.5 applied


def test_events_are_frame_object_events_of_the_outputs(root):
    """The J / error of an event are those of frame_object_events on the tracker's and colorizer's outputs."""
    from vidcolor.metrics.colorization import ab_error_map
    from vidcolor.tasks.colors import Colorizer
    from vidcolor.tasks.segments import PointerSegmentTracker

    frames, gt = sequence("recolor", LENGTHS["recolor"])
    emb, prop = LightnessEmbedder(), propagator()
    pred = PointerSegmentTracker(emb, prop)(frames, gt[0])
    colorized = Colorizer(emb, prop, centroids())(frames, {0: frames[0]})
    j, err = frame_object_events(pred, gt, ab_error_map(colorized, frames))
    rep = evaluate_failures(emb, centroids(), prop, root, sequences=["recolor"], color_threshold=THR)
    np.testing.assert_allclose([e["J"] for e in rep["events"]], j)
    np.testing.assert_allclose([e["color_error"] for e in rep["events"]], err, rtol=1e-5)
    # red carried, green true: the error is |green - red| (80) but at the square's edges, blurred towards gray
    assert (err > 2 * THR).all() and (err < np.linalg.norm(np.subtract(GREEN, RED)) + 1).all()


def test_random_checkpoint_bins_from_first_frames(root):
    cents = first_frame_centroids(root, ["good", "flat_diff"], k=2, seed=0)
    assert cents.shape == (2, 2)
    first = rgb_to_lab(sequence("good", 1)[0])[0, ..., 1:]
    # the two colors of the first frames are gray and red: one bin at each
    dist = np.linalg.norm(cents[:, None] - np.array([GRAY, RED])[None], axis=-1)
    assert dist.min(0).max() < 2.0 and np.abs(first).max() > 20


def test_eval_cli_task_failures(root, tmp_path):
    """`vidcolor eval tasks=[failures] ckpt=random` writes failures/failures.json and the odds ratio headline."""
    from vidcolor.cli.evaluate import run
    from vidcolor.config import compose

    cfg = compose(
        "eval",
        overrides=[
            f"davis.root={root}",
            "ckpt=random",
            "tasks=[failures]",
            "device=cpu",
            "progress=false",
            f"paths.output_dir={tmp_path}",
            "failures.num_colors=3",
            "failures.max_frames=2",
            "davis.sequences=[good,flat_diff]",
            "+net.dim=8",
            "+net.backbone_channels=16",
            "+net.head_channels=16",
        ],
    )
    summary = run(cfg)
    saved = json.loads((tmp_path / "failures" / "failures.json").read_text())
    assert summary["tasks"]["failures"] == {"odds_ratio": saved["odds_ratio"]}
    assert saved["num_events"] == 2 and saved["max_frames"] == 2
    assert json.loads((tmp_path / "summary.json").read_text())["tasks"]["failures"]["odds_ratio"] == saved["odds_ratio"]


def test_eval_cli_failures_needs_pointer(root, tmp_path):
    from vidcolor.cli.evaluate import run
    from vidcolor.config import compose
    from vidcolor.errors import InputError

    cfg = compose(
        "eval", overrides=[f"davis.root={root}", "method=identity", "tasks=[failures]", f"paths.output_dir={tmp_path}"]
    )
    with pytest.raises(InputError, match="method=pointer"):
        run(cfg)
