"""Identity and optical-flow baselines on synthetic motion; tracker evaluation end to end; pictures."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from PIL import Image

from vidcolor.baselines.flow import FlowSegmentTracker, decode, warp
from vidcolor.baselines.identity import IdentitySegmentTracker
from vidcolor.evaluation.davis import evaluate_tracker
from vidcolor.io.davis import DavisRoot, read_attributes
from vidcolor.io.images import DAVIS_PALETTE, write_label_png
from vidcolor.viz.overlay import overlay, overlay_strip, write_overlay_video
from vidcolor.viz.plots import attribute_scores, curve_over_time, plot_over_time, plot_per_attribute


def texture(rng, h, w, sigma=1.5):
    """Smooth random gray texture `uint8 H W` (flow needs gradients at several scales)."""
    noise = rng.random((h, w)).astype(np.float32)
    tex = cv2.GaussianBlur(noise, (0, 0), sigma)
    return cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def moving_squares(num_frames=8, size=128, side=44, shifts=((2, 1),), textured_background=False, seed=0):
    """Video `uint8 T H W 3` of textured squares moving by `shifts[k]` (dx, dy) px per frame over a static
    background (flat gray, or a texture: then the flow is smoothed across the motion boundary), and the true id
    masks `uint8 T H W` (object k + 1 for square k)."""
    rng = np.random.default_rng(seed)
    background = texture(rng, size, size) if textured_background else np.full((size, size), 60, np.uint8)
    patches = [texture(rng, side, side, 1.0) // 2 + 128 for _ in shifts]  # brighter than the background
    frames = np.zeros((num_frames, size, size, 3), np.uint8)
    masks = np.zeros((num_frames, size, size), np.uint8)
    for t in range(num_frames):
        img = background.copy()
        for k, ((dx, dy), patch) in enumerate(zip(shifts, patches)):
            x0 = 8 + k * 60 + dx * t
            y0 = 8 + k * 60 + dy * t if dy >= 0 else size - 8 - side + dy * t
            img[y0 : y0 + side, x0 : x0 + side] = patch
            masks[t, y0 : y0 + side, x0 : x0 + side] = k + 1
        frames[t] = img[..., None]
    return frames, masks


def iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


def test_identity_repeats_first_mask():
    frames, masks = moving_squares()
    out = IdentitySegmentTracker()(frames, masks[0])
    assert out.shape == masks.shape and out.dtype == np.uint8
    assert all(np.array_equal(o, masks[0]) for o in out)


def test_warp_is_backward_with_flow_from_target_to_source():
    labels = np.zeros((10, 10, 1), np.float32)
    labels[4, 4] = 1
    flow = np.zeros((10, 10, 2), np.float32)
    flow[..., 0] = -2  # target pixel (x, y) reads source (x - 2, y): content moved right by 2
    out = warp(labels, flow)
    assert out[4, 6, 0] == 1 and out[4, 4, 0] == 0


def test_decode_threshold_rule():
    scores = np.array([[[0.6, 0.3], [0.2, 0.45], [0.1, 0.9]]], np.float32)  # 1 3 K=2
    assert decode(scores, 0.5).tolist() == [[1, 0, 2]]
    assert decode(scores, 0.4).tolist() == [[1, 2, 2]]


@pytest.mark.parametrize("method", ["farneback", "dis"])
@pytest.mark.parametrize("recursive", [True, False])
def test_flow_follows_translating_square(method, recursive):
    frames, masks = moving_squares(num_frames=8, shifts=((2, 1),))
    flow_out = FlowSegmentTracker(method=method, recursive=recursive)(frames, masks[0])
    ident_out = IdentitySegmentTracker()(frames, masks[0])
    last = len(frames) - 1
    assert iou(flow_out[last] == 1, masks[last] == 1) > 0.8
    assert iou(ident_out[last] == 1, masks[last] == 1) < 0.6  # the square moved 14 px right, 7 down


def test_flow_beats_identity_over_textured_background():
    """Dense flow blurs across the square's edge when the background is textured too: the warped mask lags a
    little each frame (measured IoU 0.67 after 7 frames, Farneback), still well above identity's 0.52."""
    frames, masks = moving_squares(num_frames=8, textured_background=True)
    flow_iou = iou(FlowSegmentTracker()(frames, masks[0])[-1] == 1, masks[-1] == 1)
    ident_iou = iou(masks[0] == 1, masks[-1] == 1)
    assert flow_iou > 0.6 and flow_iou > ident_iou + 0.1


def test_flow_keeps_two_objects_apart():
    frames, masks = moving_squares(num_frames=6, shifts=((2, 1), (1, -2)))
    out = FlowSegmentTracker(method="farneback")(frames, masks[0])
    for k in (1, 2):
        assert iou(out[-1] == k, masks[-1] == k) > 0.8
        assert iou(masks[0] == k, masks[-1] == k) < 0.6


# ---- evaluation end to end on a tiny DAVIS root, and the pictures ----
def tiny_root(tmp_path, frames, masks, seq="squares"):
    (tmp_path / "JPEGImages/480p" / seq).mkdir(parents=True)
    for t, (frame, mask) in enumerate(zip(frames, masks)):
        Image.fromarray(frame).save(tmp_path / "JPEGImages/480p" / seq / f"{t:05d}.png")  # lossless frames
        write_label_png(tmp_path / "Annotations/480p" / seq / f"{t:05d}.png", mask)
    (tmp_path / "db_info_davis2016.yml").write_text(
        f"attributes: [FM, SV]\nsets: [test]\nsequences:\n- attributes: [FM]\n  name: {seq}\n  num_frames: 8\n"
    )
    return DavisRoot(tmp_path)


def test_evaluate_tracker_writes_metrics_results_pictures(tmp_path):
    frames, masks = moving_squares(num_frames=8)
    root = tiny_root(tmp_path / "davis", frames, masks)
    out = tmp_path / "out"
    flow = evaluate_tracker(FlowSegmentTracker(), root, None, out, method="flow")
    ident = evaluate_tracker(IdentitySegmentTracker(), root, None, tmp_path / "out_id", method="identity")
    assert flow["J-Mean"] > 0.8 > ident["J-Mean"]
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["J-Mean"] == pytest.approx(flow["J-Mean"]) and len(saved["per_frame"]["squares_1"]["J"]) == 6
    assert sorted(p.name for p in (out / "results/squares").iterdir())[0] == "00000.png"
    for name in ("j_over_time.png", "j_per_attribute.png", "overlays/squares.png"):
        assert Image.open(out / name).size[0] > 50, name
    assert not list(out.glob("**/.*tmp-*"))  # atomic writes left nothing behind
    # several methods on one figure
    plot_over_time({"flow": flow, "identity": ident}, tmp_path / "both.png", normalized=True)
    plot_per_attribute(
        {"flow": flow, "identity": ident},
        read_attributes(root.root / "db_info_davis2016.yml"),
        tmp_path / "attr.png",
        baseline="identity",
    )
    assert (tmp_path / "both.png").stat().st_size > 1000 and (tmp_path / "attr.png").stat().st_size > 1000


def test_curves_and_attributes(tmp_path):
    results = {
        "per_frame": {"a_1": {"J": [1.0, 0.5, 0.0]}, "b_1": {"J": [0.0, 0.5]}, "c_1": {"J": [1.0, 1.0, 1.0, 1.0]}},
        "per_object": {"a_1": {"J": 0.5}, "b_1": {"J": 0.25}, "b_2": {"J": 0.75}, "c_1": {"J": 1.0}},
    }
    x, y = curve_over_time(results)
    assert x.tolist() == [1, 2, 3] and y == pytest.approx([2 / 3, 2 / 3, 0.5])  # up to the median length 3
    _, yn = curve_over_time(results, normalized=True, num_points=3)
    assert yn == pytest.approx([2 / 3, 1.75 / 3, 0.5])  # b resampled to 0, 0.25, 0.5
    info = tmp_path / "db.yml"
    info.write_text(
        "attributes: [FM, OCC, SV]\nsequences:\n- {name: a, attributes: [FM, OCC]}\n"
        "- {name: b, attributes: [FM]}\n- {name: z, attributes: [SV]}\n"
    )
    assert attribute_scores(results, read_attributes(info)) == {"FM": pytest.approx(0.5), "OCC": pytest.approx(0.5)}


def test_overlay_colors_objects_and_draws_contours(tmp_path):
    frame = np.full((20, 20, 3), 100, np.uint8)
    mask = np.zeros((20, 20), np.uint8)
    mask[5:15, 5:15] = 2
    out = overlay(frame, mask, alpha=0.5, contour_px=1)
    assert out[0, 0].tolist() == [100, 100, 100]  # background untouched
    assert out[10, 10].tolist() == ((frame[0, 0] + DAVIS_PALETTE[2]) // 2).tolist()  # 50 % blend, inside
    assert out[5, 10].tolist() == DAVIS_PALETTE[2].tolist()  # the contour in the object's color
    frames = np.repeat(frame[None], 4, 0)
    assert overlay_strip(frames, np.repeat(mask[None], 4, 0)).shape == (20, 3 * 20 + 2 * 4, 3)
    write_overlay_video(tmp_path / "v.mp4", frames, np.repeat(mask[None], 4, 0), fps=5)
    assert (tmp_path / "v.mp4").stat().st_size > 0
