"""DAVIS reader/writer: layouts, mask modes, sizes, errors; the real davis-mini root."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vidcolor.errors import InputError
from vidcolor.io.davis import DavisRoot, read_results, write_results
from vidcolor.io.images import DAVIS_PALETTE, read_label_png, write_label_png


def make_root(tmp_path, seq="seq", masks=None, size_hw=(24, 37), num_frames=4, gray=False, listing=True):
    """A DAVIS-2017 layout root with random frames; masks `uint8 T H W` ids (default: one moving square)."""
    h, w = size_hw
    rng = np.random.default_rng(0)
    if masks is None:
        masks = np.zeros((num_frames, h, w), np.uint8)
        for t in range(num_frames):
            masks[t, 5:15, 5 + t : 15 + t] = 1
    (tmp_path / "JPEGImages/480p" / seq).mkdir(parents=True, exist_ok=True)
    (tmp_path / "Annotations/480p" / seq).mkdir(parents=True, exist_ok=True)
    for t, mask in enumerate(masks):
        Image.fromarray(rng.integers(0, 255, (h, w, 3), dtype=np.uint8)).save(
            tmp_path / "JPEGImages/480p" / seq / f"{t:05d}.jpg"
        )
        path = tmp_path / "Annotations/480p" / seq / f"{t:05d}.png"
        if gray:
            Image.fromarray((mask > 0).astype(np.uint8) * 255).save(path)  # DAVIS-2016: mode L, 0/255
        else:
            write_label_png(path, mask)
    if listing:
        (tmp_path / "ImageSets/2017").mkdir(parents=True, exist_ok=True)
        (tmp_path / "ImageSets/2017/val.txt").write_text(f"{seq}\n")
    return DavisRoot(tmp_path)


def test_palette_is_davis_voc_colormap():
    assert DAVIS_PALETTE[:4].tolist() == [[0, 0, 0], [128, 0, 0], [0, 128, 0], [128, 128, 0]]
    assert DAVIS_PALETTE[255].tolist() == [224, 224, 192]  # the VOC "void" color


def test_multi_object_palette_masks_read_by_index(tmp_path):
    masks = np.zeros((3, 20, 30), np.uint8)
    masks[:, 2:6, 2:6] = 1
    masks[:, 10:14, 10:20] = 2
    masks[:, 15:18, 22:28] = 5
    masks[:, 0, :] = 255  # void reads as background, as the official scorer does
    root = make_root(tmp_path, masks=masks, size_hw=(20, 30))
    got = root.read_masks("seq")
    want = np.where(masks == 255, 0, masks)
    assert got.dtype == np.uint8 and np.array_equal(got, want)
    assert Image.open(root.masks_dir("seq") / "00000.png").mode == "P"


def test_davis2016_gray_masks_are_object_one(tmp_path):
    root = make_root(tmp_path, gray=True)
    masks = root.read_masks("seq")
    assert set(np.unique(masks)) == {0, 1}
    assert masks[2, 10, 10] == 1 and masks[2, 0, 0] == 0


def test_frames_any_size_and_listing(tmp_path):
    root = make_root(tmp_path, size_hw=(19, 61))  # odd, wide
    assert root.sequences() == ["seq"]
    frames = root.read_frames("seq")
    assert frames.shape == (4, 19, 61, 3) and frames.dtype == np.uint8
    assert root.frame_names("seq") == ["00000", "00001", "00002", "00003"]
    assert root.read_first_mask("seq").shape == (19, 61)


def test_sequences_without_listing_are_folders(tmp_path):
    root = make_root(tmp_path, listing=False)
    assert root.sequences() == ["seq"]


def test_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="not a DAVIS root"):
        DavisRoot(tmp_path / "nothing")
    root = make_root(tmp_path)
    with pytest.raises(InputError, match="not found"):
        root.read_frames("missing-seq")
    (root.masks_dir("seq") / "00002.png").unlink()
    with pytest.raises(InputError, match="00002.png"):
        root.read_masks("seq")


def test_mask_size_mismatch_and_empty_first_mask(tmp_path):
    root = make_root(tmp_path)
    write_label_png(root.masks_dir("seq") / "00001.png", np.zeros((10, 10), np.uint8))
    with pytest.raises(InputError, match="00001.png: mask is 10x10 but frames are 37x24"):
        root.read_masks("seq")
    write_label_png(root.masks_dir("seq") / "00000.png", np.zeros((24, 37), np.uint8))
    with pytest.raises(InputError, match="no object"):
        root.read_first_mask("seq")


def test_write_read_results_round_trip_atomic(tmp_path):
    masks = np.random.default_rng(1).integers(0, 4, (3, 9, 13)).astype(np.uint8)
    names = ["00000", "00001", "00002"]
    write_results(tmp_path / "res", "s", names, masks)
    files = sorted(p.name for p in (tmp_path / "res/s").iterdir())
    assert files == [f"{n}.png" for n in names]  # no temporary files left behind
    with Image.open(tmp_path / "res/s/00001.png") as im:
        assert im.mode == "P"
        assert np.array_equal(np.array(im.getpalette()[:12]).reshape(4, 3), DAVIS_PALETTE[:4])
    assert np.array_equal(read_results(tmp_path / "res", "s", names, (9, 13)), masks)
    with pytest.raises(InputError, match="prediction is 13x9 but frames are 20x10"):
        read_results(tmp_path / "res", "s", names, (10, 20))
    with pytest.raises(InputError, match="00009.png"):
        read_results(tmp_path / "res", "s", ["00009"], (9, 13))


def test_rgb_mask_rejected(tmp_path):
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(tmp_path / "m.png")
    with pytest.raises(InputError, match="mode 'RGB'"):
        read_label_png(tmp_path / "m.png")


def test_real_davis_mini(davis_root):
    root = DavisRoot(davis_root)
    seqs = root.sequences()
    assert len(seqs) == 8 and "blackswan" in seqs
    frames = root.read_frames("blackswan")
    masks = root.read_masks("blackswan")
    assert frames.shape == (50, 480, 854, 3) and masks.shape == (50, 480, 854)
    assert set(np.unique(masks)) == {0, 1}


def test_gray_id_pngs_read_raw_as_the_official_scorer(tmp_path):
    """Mode-L PNGs holding ids 0/1/2 (and 255 void) are ids, not 'below 128 = background'; 0/255 stays binary."""
    ids = np.zeros((20, 30), np.uint8)
    ids[2:6, 2:6], ids[10:14, 10:20], ids[0, :] = 1, 2, 255
    Image.fromarray(ids, mode="L").save(tmp_path / "ids.png")
    assert Image.open(tmp_path / "ids.png").mode == "L"
    assert np.array_equal(read_label_png(tmp_path / "ids.png"), ids)  # raw; 255 kept for callers (void)
    Image.fromarray(np.where(ids > 0, 255, 0).astype(np.uint8), mode="L").save(tmp_path / "binary.png")
    assert np.array_equal(read_label_png(tmp_path / "binary.png"), (ids > 0).astype(np.uint8))
    Image.fromarray(ids.astype(np.uint16) * 300).save(tmp_path / "wide.png")  # 16-bit gray
    with pytest.raises(InputError, match="wide.png.*0..255"):
        read_label_png(tmp_path / "wide.png")


def test_void_is_read_apart_from_the_ids(tmp_path):
    masks = np.zeros((3, 20, 30), np.uint8)
    masks[:, 5:10, 5:10] = 1
    masks[:, 4, :] = 255
    ids, void = make_root(tmp_path, masks=masks, size_hw=(20, 30)).read_annotations("seq")
    assert np.array_equal(void, masks == 255) and np.array_equal(ids, np.where(masks == 255, 0, masks))
