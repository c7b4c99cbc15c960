"""data/flow_teacher.py: flow-taught matches (a known shift gives that shift; occluded, boundary and out-of-frame
cells carry no match) and their place in the clip dataset."""

from __future__ import annotations

import pickle

import cv2
import numpy as np
import pytest

from vidcolor.data import clips as C
from vidcolor.data import index as I
from vidcolor.data.flow_teacher import FlowTeacher, cell_matches, fb_consistent, input_to_uint8
from vidcolor.errors import InputError

S, N = 8, 16  # stride, cells per side: 128 x 128 frames


def _constant(dx: float, dy: float, size: int = S * N) -> np.ndarray:
    return np.broadcast_to(np.float32([dx, dy]), (size, size, 2)).copy()  # H W 2


def _shifted_cells(dx_cells: int, dy_cells: int) -> np.ndarray:
    """The expected matches of a pure shift: target cell (y, x) -> reference cell (y + dy, x + dx), -1 outside."""
    ys, xs = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    my, mx = ys + dy_cells, xs + dx_cells
    inside = (my >= 0) & (my < N) & (mx >= 0) & (mx < N)
    return np.where(inside, my * N + mx, -1).reshape(-1)


def test_a_known_shift_gives_that_shift_and_no_match_outside_the_frame():
    got = cell_matches(_constant(16, -8), _constant(-16, 8), S)  # target x ~ reference x + (16, -8) px
    np.testing.assert_array_equal(got, _shifted_cells(2, -1))
    assert (got == -1).sum() == N * 2 + N * 1 - 2  # two columns and one row leave the frame
    # a sub-cell shift lands in the cell that holds the moved centre: +3 px stays, +5 px moves one cell; a cell
    # part of which leaves the frame has no match (the last column at +3 px)
    stay = _shifted_cells(0, 0).reshape(N, N)
    stay[:, -1] = -1
    np.testing.assert_array_equal(cell_matches(_constant(3, 0), _constant(-3, 0), S), stay.reshape(-1))
    np.testing.assert_array_equal(cell_matches(_constant(5, 0), _constant(-5, 0), S), _shifted_cells(1, 0))


def _moving_square(d: int):
    """A 32 px square at x 32..64 in the reference, moved by +d px in x in the target, over a static background:
    exact flows both ways (target -> reference, reference -> target)."""
    size = S * N
    tb, bt = np.zeros((size, size, 2), np.float32), np.zeros((size, size, 2), np.float32)
    tb[32:64, 32 + d : 64 + d, 0] = -d  # the square's pixels in the target come from d px to the left
    bt[32:64, 32:64, 0] = d
    return tb, bt


def test_occluded_cells_carry_no_match():
    tb, bt = _moving_square(16)
    got = cell_matches(tb, bt, S).reshape(N, N)
    # disoccluded background (under the square in the reference, visible in the target): x 32..48, rows 32..64
    assert np.all(got[4:8, 4:6] == -1)
    ok = fb_consistent(tb, bt)
    assert not ok[32:64, 32:48].any() and ok[32:64, 48:80].all() and ok[:32].all()
    # the square itself and the static background keep their true matches
    expected = _shifted_cells(0, 0).reshape(N, N)
    np.testing.assert_array_equal(got[4:8, 6:10], expected[4:8, 4:8])
    np.testing.assert_array_equal(got[:4], expected[:4])


def test_a_cell_split_by_a_motion_boundary_has_no_match():
    tb, bt = _moving_square(6)  # the square's edges now cut cells: x 38..70 in the target
    got = cell_matches(tb, bt, S).reshape(N, N)
    assert np.all(got[4:8, 4] == -1)  # its left edge column: 6 of 8 px disoccluded
    assert np.all(got[4:8, 8] == -1)  # its right edge column: 6 px of square (-6 px), 2 of background (0)
    assert np.all(got[4:8, 5:8] >= 0)  # the cells wholly inside the square keep a match


def _texture(size: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.zeros((size, size), np.float32)
    for cells in (4, 8, 16, 32):  # octaves of smooth noise: structure at every scale, as in a photo
        noise = rng.normal(0, 1, (cells, cells)).astype(np.float32)
        img += cv2.resize(noise, (size, size), interpolation=cv2.INTER_CUBIC) * (32 / cells) ** 0.5
    img = (img - img.min()) / (img.max() - img.min()) * 255
    return img.astype(np.uint8)  # H W


@pytest.mark.parametrize("method, coverage, exact", [("dis", 0.8, 0.98), ("farneback", 0.3, 0.9)])
def test_opencv_flow_on_a_shifted_frame_recovers_the_shift(method, coverage, exact):
    big = _texture(S * N + 64)
    ref = big[32 : 32 + S * N, 32 : 32 + S * N]
    tgt = big[32 - 8 : 32 - 8 + S * N, 32 + 16 : 32 + 16 + S * N]  # target(x, y) = ref(x + 16, y - 8)
    got = FlowTeacher(method, S)(np.ascontiguousarray(tgt), np.ascontiguousarray(ref))
    expected = _shifted_cells(2, -1)
    kept = got >= 0
    inner = expected >= 0
    assert kept.sum() >= coverage * inner.sum()  # many cells that have a match get one (Farneback: 15.1 px of 16)
    assert (got[kept] == expected[kept]).mean() >= exact  # and it is the true one


def test_the_teacher_pickles_for_spawned_workers_and_refuses_unknown_methods():
    teacher = FlowTeacher("dis", S)
    img = _texture(S * N)
    before = teacher(img, img)  # makes its OpenCV object
    again = pickle.loads(pickle.dumps(teacher))
    np.testing.assert_array_equal(again(img, img), before)
    np.testing.assert_array_equal(before, _shifted_cells(0, 0))
    with pytest.raises(InputError, match="data.flow_teacher"):
        FlowTeacher("lucas-kanade")


def test_input_to_uint8_inverts_the_gray_input():
    levels = np.arange(256)
    L = (levels / 2.55).astype(np.float32)  # Lab lightness of each uint8 gray level
    np.testing.assert_array_equal(input_to_uint8(L / 50 - 1), levels)


@pytest.mark.shared_data
def test_real_clips_get_flow_taught_matches_and_photo_clips_keep_theirs(kinetics_root):
    infos = [I.probe(p) for p in I.find_videos(kinetics_root / "train")[:3]]
    ds = C.ClipDataset(infos, num_clips=4, size=128, stride=8, augment=True, flow_teacher="dis")
    kept = 0
    for key in range(4):
        item = ds[key]
        match = item["match"]
        assert match.shape == (256,)
        kept += int((match >= 0).sum())
        again = ds[key]["match"]
        assert bool((again == match).all())  # deterministic for a key
        g = item["gray"][:, 0].numpy()
        expected = FlowTeacher("dis", 8)(input_to_uint8(g[-1]), input_to_uint8(g[-2]))
        np.testing.assert_array_equal(match.numpy(), expected)  # the teacher on the net's own input
    assert kept > 0.2 * 4 * 256  # real motion at 6 fps: many cells are matched
    mixed = C.ClipDataset(infos, num_clips=6, size=64, stride=8, photo_prob=1.0, flow_teacher="dis")
    assert all(bool((mixed[key]["match"] >= 0).any()) for key in range(3))
    photo = C.ClipDataset(infos, num_clips=6, size=64, stride=8, photo_prob=1.0)
    for key in range(3):  # a moved-photo clip keeps its exact match, not the teacher's
        assert bool((mixed[key]["match"] == photo[key]["match"]).all())
