"""J and F against the official DAVIS-2017 scorer: golden numbers on real data, and a literal transcription of the
official per-frame functions on random masks (edges, empty masks, several objects)."""

from __future__ import annotations

import json
import time

import cv2
import numpy as np
import pytest
import torch

from vidcolor.baselines.identity import IdentitySegmentTracker
from vidcolor.evaluation.davis import run_tracker, score_results
from vidcolor.io.davis import DavisRoot
from vidcolor.metrics.davis import (
    DavisJF,
    bound_pixels,
    boundary_f,
    db_statistics,
    disk,
    region_jaccard,
    seg2bmap,
    sequence_jf,
    summarize,
)

OSVOS_SEQS = ["blackswan", "camel", "car-roundabout", "cows", "dog"]


from vidcolor.metrics.davis_reference import official_f_measure, official_iou, official_seg2bmap  # noqa: E402


def random_ids(rng, shape, num_objects):
    """Id maps `uint8 T H W`: per frame and object, a few small ellipses and a ragged blob at random places, so that
    objects sit inside the image (small bounding boxes), touch its edges, overlap, or are absent."""
    t_len, height, width = shape
    ids = np.zeros(shape, np.uint8)
    for t in range(t_len):
        for k in range(1, num_objects + 1):
            layer = np.zeros((height, width), np.uint8)
            for _ in range(rng.integers(0, 3)):
                center = (int(rng.integers(0, width)), int(rng.integers(0, height)))
                axes = (int(rng.integers(1, width // 4)), int(rng.integers(1, height // 4)))
                cv2.ellipse(layer, center, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
            y, x = rng.integers(0, height - 6), rng.integers(0, width - 6)
            layer[y : y + 6, x : x + 6] |= (rng.random((6, 6)) > 0.4).astype(np.uint8)  # ragged, holes
            ids[t][layer > 0] = k
    return ids


# ---- the pieces ----
def test_disk_matches_skimage_definition():
    assert disk(1).tolist() == [[0, 1, 0], [1, 1, 1], [0, 1, 0]]
    assert disk(2).sum() == 13 and disk(2)[0].tolist() == [0, 0, 1, 0, 0]
    assert disk(8.0).shape == (17, 17) and disk(8.0).sum() == 197  # Gauss circle count N(8)
    assert bound_pixels(480, 854) == 8.0 and bound_pixels(480, 910) == 9.0  # ceil(0.008 * diagonal)


def test_seg2bmap_matches_official_and_batches():
    rng = np.random.default_rng(0)
    seg = random_ids(rng, (3, 23, 31), 1) > 0
    seg[0, -1, :] = True  # touch the last row and column
    seg[1, :, -1] = True
    batched = seg2bmap(seg)
    for t in range(3):
        assert np.array_equal(batched[t], official_seg2bmap(seg[t]))


def test_sequence_jf_matches_official_per_frame():
    rng = np.random.default_rng(1)
    gt = random_ids(rng, (7, 41, 67), 3)
    pred = random_ids(rng, (7, 41, 67), 4)  # id 4 is extra (ignored); some objects missed in frames
    gt[0, 1:5, 1:5] = 3  # object 3 surely in frame 0 -> N = 3
    gt[2] = 0  # GT empty in a frame
    pred[3] = 0  # prediction empty in a frame
    pred[4, :, -3:] = 1  # touching the image edge
    gt[4, -2:, :] = 2
    gt[5, 10, 10] = 7  # an id beyond N in GT is ignored
    j, f = sequence_jf(gt, pred)
    assert j.shape == f.shape == (3, 5)
    for k in range(1, 4):
        for t in range(1, 6):
            g, p = gt[t] == k, pred[t] == k
            assert j[k - 1, t - 1] == pytest.approx(official_iou(g, p), abs=1e-12)
            assert f[k - 1, t - 1] == pytest.approx(official_f_measure(p, g), abs=1e-12)
    # the batched full-image forms agree too
    assert np.allclose(region_jaccard(gt[1:-1], pred[1:-1], 3), j)
    assert np.allclose(boundary_f(gt[1:-1] == 2, pred[1:-1] == 2), f[1])


def test_edge_cases():
    gt = np.zeros((3, 30, 30), np.uint8)
    gt[0, 5:10, 5:10] = 1
    gt[1, 5:10, 5:10] = 1  # frame 1: gt present, pred empty -> J 0, F 0
    pred = np.zeros_like(gt)
    j, f = sequence_jf(gt, pred)
    assert j[0, 0] == 0 and f[0, 0] == 0
    gt[1] = 0  # both empty -> J 1, F 1
    j, f = sequence_jf(gt, pred)
    assert j[0, 0] == 1 and f[0, 0] == 1
    assert region_jaccard(gt[1:2], pred[1:2], 1)[0, 0] == 1
    assert boundary_f(gt[1:2] > 0, pred[1:2] > 0)[0] == 1
    pred[1, 20:25, 20:25] = 1  # predicted where GT is empty -> precision 0, recall 1 -> F 0
    j, f = sequence_jf(gt, pred)
    assert j[0, 0] == 0 and f[0, 0] == 0 and boundary_f(gt[1:2] > 0, pred[1:2] > 0)[0] == 0


def test_db_statistics_by_hand():
    values = np.array([1, 0, 0.6, 0, 0, 0, 0.3, 0.9])  # bin edges 0,2,4,5,7: first [0:3], last [5:8]
    mean, recall, decay = db_statistics(values)
    assert mean == pytest.approx(0.35)
    assert recall == pytest.approx(3 / 8)  # 1, 0.6, 0.9 are > 0.5
    assert decay == pytest.approx(1.6 / 3 - 1.2 / 3)


def test_summarize_global_means_over_objects():
    out = summarize({"a_1": (np.full(4, 0.2), np.full(4, 1.0)), "b_1": (np.full(4, 0.6), np.full(4, 0.0))})
    assert out["J-Mean"] == pytest.approx(0.4) and out["F-Mean"] == pytest.approx(0.5)
    assert out["J&F-Mean"] == pytest.approx(0.45) and out["J-Recall"] == pytest.approx(0.5)
    assert out["per_object"]["b_1"] == {"J": pytest.approx(0.6), "F": 0.0}


# ---- torchmetrics ----
def test_davisjf_merge_equals_single():
    rng = np.random.default_rng(2)
    seqs = [(random_ids(rng, (6, 20, 24), 2), random_ids(rng, (6, 20, 24), 2)) for _ in range(3)]
    for gt, _ in seqs:
        gt[0, :3, :3], gt[0, -3:, -3:] = 1, 2
    single = DavisJF()
    for gt, pred in seqs:
        single.update(torch.from_numpy(gt), torch.from_numpy(pred))
    rank0, rank1 = DavisJF(), DavisJF()
    rank0.update(*seqs[0])
    rank1.update(*seqs[1])
    rank1.update(*seqs[2])
    rank0.merge_state(rank1)  # what DDP's cat-reduction does
    a, b = single.compute(), rank0.compute()
    synced = DavisJF()  # after a DDP sync the list state is one concatenated tensor
    synced.object_stats, synced._update_count = torch.cat(single.object_stats), 3
    assert float(synced.compute()["J&F-Mean"]) == pytest.approx(float(a["J&F-Mean"]), abs=1e-12)
    per_object = {}
    for i, (gt, pred) in enumerate(seqs):
        j, f = sequence_jf(gt, pred)
        per_object.update({f"s{i}_{k}": (j[k], f[k]) for k in range(len(j))})
    ref = summarize(per_object)
    for key in ["J&F-Mean", "J-Mean", "J-Recall", "J-Decay", "F-Mean", "F-Recall", "F-Decay"]:
        assert float(a[key]) == pytest.approx(ref[key], abs=1e-12)
        assert float(b[key]) == pytest.approx(ref[key], abs=1e-12)


# ---- the official numbers on real data ----
def _assert_golden(scores, golden):
    for key in ["J&F-Mean", "J-Mean", "J-Recall", "J-Decay", "F-Mean", "F-Recall", "F-Decay"]:
        assert scores[key] == pytest.approx(golden[key], abs=1e-4), key
    assert set(scores["per_object"]) == set(golden["per_object"])
    for name, vals in golden["per_object"].items():
        assert scores["per_object"][name]["J"] == pytest.approx(vals["J"], abs=1e-4), name
        assert scores["per_object"][name]["F"] == pytest.approx(vals["F"], abs=1e-4), name


def test_golden_osvos(davis_root):
    golden = json.loads((davis_root / "golden/osvos_official.json").read_text())
    scores = score_results(davis_root, davis_root / "results/osvos", OSVOS_SEQS)
    _assert_golden(scores, golden)
    assert len(scores["per_frame"]["camel_1"]["J"]) == 88  # 90 frames, first and last excluded


def test_golden_identity_written_and_scored(davis_root, tmp_path):
    """Identity results written as palette PNGs by run_tracker, then scored from disk: all 8 sequences."""
    golden = json.loads((davis_root / "golden/identity_official.json").read_text())
    root = DavisRoot(davis_root)
    start = time.perf_counter()
    run_tracker(IdentitySegmentTracker(), root, None, tmp_path / "identity")
    scores = score_results(root, tmp_path / "identity")
    assert time.perf_counter() - start < 60
    _assert_golden(scores, golden)


def test_cli_score_davis(davis_root, tmp_path, capsys):
    from vidcolor.cli.score_davis import main

    golden = json.loads((davis_root / "golden/osvos_official.json").read_text())["per_object"]["blackswan_1"]
    out = tmp_path / "m.json"
    main([f"root={davis_root}", f"results={davis_root / 'results/osvos'}", "sequences=blackswan", f"out={out}"])
    saved = json.loads(out.read_text())
    assert saved["per_object"]["blackswan_1"]["J"] == pytest.approx(golden["J"], abs=1e-4)
    assert "blackswan_1" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        main([f"root={davis_root}", f"results={tmp_path / 'missing'}"])
    assert exit_info.value.code == 2 and "results folder not found" in capsys.readouterr().err


def test_void_pixels_count_for_neither_j_nor_f():
    """Official db_eval_iou / f_measure: both masks multiplied by (not void) before counting and boundaries."""
    from vidcolor.metrics.davis import sequence_jf

    gt = np.zeros((4, 40, 40), np.uint8)
    gt[:, 10:30, 10:30] = 1
    void = np.zeros(gt.shape, bool)
    void[:, 8:12, :] = True  # a void band across the object's top edge
    pred = gt.copy()
    pred[:, 8:12, :] = 1  # wrong only inside the void band
    j, f = sequence_jf(gt, pred, void=void)
    assert np.allclose(j, 1.0) and np.allclose(f, 1.0)
    j0, f0 = sequence_jf(gt, pred)  # without void the same prediction is wrong
    assert (j0 < 0.9).all() and (f0 < 1.0).all()
    masked = np.where(void, 0, gt), np.where(void, 0, pred)
    assert np.array_equal(sequence_jf(*masked)[0], j)  # = scoring the masked masks


def test_score_davis_reads_gray_id_results(tmp_path):
    """Predictions saved as mode-L PNGs of ids score as the same palette PNGs do (not J = F = 0)."""
    from PIL import Image
    from test_davis_io import make_root

    from vidcolor.evaluation.davis import score_results
    from vidcolor.io.davis import write_results

    root = make_root(tmp_path / "root", num_frames=5)
    gt = root.read_masks("seq")
    shifted = np.roll(gt, 1, axis=2)
    names = root.frame_names("seq")
    write_results(tmp_path / "palette", "seq", names, shifted)
    (tmp_path / "gray" / "seq").mkdir(parents=True)
    for name, m in zip(names, shifted):
        Image.fromarray(m.astype(np.uint8), mode="L").save(tmp_path / "gray" / "seq" / f"{name}.png")
    a, b = score_results(root, tmp_path / "palette"), score_results(root, tmp_path / "gray")
    assert a["J&F-Mean"] == b["J&F-Mean"] and 0.3 < a["J&F-Mean"] < 1


def test_score_davis_reads_what_track_writes(tmp_path, capsys):
    """`vidcolor track video=<DAVIS root>` writes `<out>/<seq>/masks/<frame>.png` (beside overlay.mp4, strip.png);
    score-davis scores it as it scores the DAVIS layout `<results>/<seq>/<frame>.png`, told per sequence; a
    sequence folder with neither is one line."""
    import shutil

    from test_davis_io import make_root

    from vidcolor.cli.score_davis import main
    from vidcolor.tasks.videos import find_jobs, track_folder

    make_root(tmp_path / "root", seq="a", num_frames=5)
    make_root(tmp_path / "root", seq="b", num_frames=4)
    (tmp_path / "root/ImageSets/2017/val.txt").write_text("a\nb\n")
    root = DavisRoot(tmp_path / "root")
    tracker = IdentitySegmentTracker()
    report = track_folder(tracker, find_jobs(root.root), tmp_path / "tracked")
    assert sorted(report.done) == ["a", "b"] and (tmp_path / "tracked/a/masks/00001.png").is_file()
    run_tracker(tracker, root, None, tmp_path / "flat")
    assert (tmp_path / "flat/a/00001.png").is_file()
    flat, tracked = score_results(root, tmp_path / "flat"), score_results(root, tmp_path / "tracked")
    assert 0 < flat["J&F-Mean"] < 1 and tracked["J&F-Mean"] == flat["J&F-Mean"]
    assert tracked["per_frame"] == flat["per_frame"] and tracked["sequences"] == ["a", "b"]
    shutil.copytree(tmp_path / "flat/a", tmp_path / "mixed/a")  # one sequence in each layout
    shutil.copytree(tmp_path / "tracked/b", tmp_path / "mixed/b")
    assert score_results(root, tmp_path / "mixed")["per_frame"] == flat["per_frame"]
    assert main([f"root={root.root}", f"results={tmp_path / 'tracked'}"])["J&F-Mean"] == flat["J&F-Mean"]
    assert "a_1" in capsys.readouterr().out
    shutil.rmtree(tmp_path / "tracked/b/masks")
    with pytest.raises(SystemExit) as exit_info:
        main([f"root={root.root}", f"results={tmp_path / 'tracked'}"])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2 and len(err.splitlines()) == 1
    assert f"{tmp_path / 'tracked' / 'b'}: neither 00001.png nor masks/" in err and "<seq>/masks/<frame>.png" in err
