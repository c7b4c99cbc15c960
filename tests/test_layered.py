"""Layered synthetic motion clips (vidcolor.data.layered): exact matches from known motions, occlusion, determinism,
colour consistency and the photo folder loader. Photos are random smooth textures made here."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from vidcolor.data import layered as Ly
from vidcolor.errors import InputError

SIZE, STRIDE = 64, 8
N = SIZE // STRIDE


def texture(h: int, w: int, seed: int, sigma: float = 0.0) -> np.ndarray:
    """A random RGB texture ``uint8 h w 3``, smoothed by a Gaussian of `sigma` px and stretched to 0..255."""
    x = np.random.default_rng(seed).uniform(0, 255, (h, w, 3)).astype(np.float32)
    if sigma > 0:
        x = cv2.GaussianBlur(x, (0, 0), sigma)
        x = (x - x.min()) / (x.max() - x.min()) * 255
    return x.astype(np.uint8)


def static_background(seed: int = 0) -> Ly.Layer:
    """A texture exactly covering the frame, not moving."""
    return Ly.Layer(texture(SIZE, SIZE, seed), Ly.Motion((0.0, 0.0), (0.0, 0.0)))


def square_layer(side: int, top_left_xy, velocity_xy, seed: int = 1) -> Ly.Layer:
    """A side x side square layer translating at `velocity_xy` px per frame, at `top_left_xy` in frame 0."""
    mask = np.ones((side, side), bool)
    return Ly.Layer(
        texture(side, side, seed),
        Ly.Motion((0.0, 0.0), tuple(map(float, top_left_xy)), tuple(map(float, velocity_xy))),
        mask,
    )


def cell(row: int, col: int) -> int:
    return row * N + col


def test_layer_translating_by_whole_cells_over_a_static_background_is_matched_exactly():
    # 24 px square moving (+1, +2) cells per frame: frame 2 at cells rows 4-6 x cols 3-5, frame 3 rows 6-8 x cols 4-6
    scene = Ly.Scene.plain(SIZE, 4, [static_background(), square_layer(24, (8, 0), (8, 16))])
    match = Ly.cell_match(scene, STRIDE).reshape(N, N)
    for i in range(N):
        for j in range(N):
            if 6 <= i <= 8 and 4 <= j <= 6:  # on the layer in the target: one cell left and two up in the reference
                expected = cell(i - 2, j - 1)
            elif 4 <= i <= 6 and 3 <= j <= 5:  # background hidden by the layer in the reference
                expected = -1
            else:  # background, static
                expected = cell(i, j)
            assert match[i, j] == expected, (i, j)


def test_background_translating_by_whole_cells_is_matched_exactly_and_leaves_the_frame():
    # content moves 1 cell left and 2 cells down per frame: target (i, j) was at (i - 2, j + 1) in the reference
    bg = Ly.Layer(texture(128, 128, 0), Ly.Motion((0.0, 0.0), (-16.0, -40.0), (-8.0, 16.0)))
    match = Ly.cell_match(Ly.Scene.plain(SIZE, 4, [bg]), STRIDE).reshape(N, N)
    for i in range(N):
        for j in range(N):
            expected = cell(i - 2, j + 1) if i >= 2 and j + 1 < N else -1
            assert match[i, j] == expected, (i, j)


def test_random_scene_with_a_still_camera_and_no_layers_matches_every_cell_to_itself():
    rng = np.random.default_rng(5)
    scene = Ly.random_scene(
        texture(300, 400, 1),
        texture(200, 200, 2),
        4,
        SIZE,
        rng,
        num_layers=(0, 0),
        bg_shift=0.0,
        bg_zoom=0.0,
        bg_spin=0.0,
    )
    np.testing.assert_array_equal(Ly.cell_match(scene, STRIDE), np.arange(N * N))


def test_occluded_out_of_frame_and_boundary_cells_are_minus_one():
    # a 16 px layer entering from the left edge at y 16..32 (rows 2, 3): x 8..24 in frame 2, 20..36 in frame 3
    scene = Ly.Scene.plain(SIZE, 4, [static_background(), square_layer(16, (-16, 16), (12, 0))])
    match = Ly.cell_match(scene, STRIDE).reshape(N, N)
    for i in (2, 3):
        assert match[i, 0] == cell(i, 0)  # background, free in both frames
        assert match[i, 1] == -1  # background (centre x 12) hidden by the layer in the reference
        assert match[i, 2] == -1  # centre x 20 on the layer's left edge: probes at x 18 and 22 differ
        assert match[i, 3] == cell(i, 2)  # on the layer: x 28 - 12 = 16 in the reference
        assert match[i, 4] == -1  # centre x 36 on the layer's right edge
        np.testing.assert_array_equal(match[i, 5:], cell(i, 5) + np.arange(N - 5))
    for i in (0, 1, 4, 5, 6, 7):  # nothing else is hidden
        np.testing.assert_array_equal(match[i], np.arange(N) + i * N)
    # a 24 px layer at y 16..40 (rows 2-4) coming in from the left: x -10..14 in frame 2, 10..34 in frame 3
    scene = Ly.Scene.plain(SIZE, 4, [static_background(), square_layer(24, (-50, 16), (20, 0))])
    match = Ly.cell_match(scene, STRIDE).reshape(N, N)
    moved, _ = Ly.track_points(scene, [[12.0, 28.0]], 3, 2)
    np.testing.assert_allclose(moved, [[-8.0, 28.0]])
    for i in (2, 3, 4):
        assert match[i, 0] == -1  # background at x 4, under the layer in the reference
        assert match[i, 1] == -1  # on the layer at x 12: at x -8 in the reference, outside the frame
        assert match[i, 2] == -1  # on the layer at x 20: at x 0, but its probe at x 18 goes to x -2
        assert match[i, 3] == cell(i, 1)  # x 28 -> 8
        assert match[i, 4] == cell(i, 4)  # background at x 36, free in both frames


def test_margin_zero_uses_the_cell_centre_alone():
    # the first scene above: with the centre alone, col 2 (x 20, the layer's left edge, owned by the layer) goes to
    # x 8, on the layer in the reference; col 4 (x 36, just right of the layer) is free background in both frames
    scene = Ly.Scene.plain(SIZE, 4, [static_background(), square_layer(16, (-16, 16), (12, 0))])
    strict = Ly.cell_match(scene, STRIDE).reshape(N, N)
    loose = Ly.cell_match(scene, STRIDE, margin=0).reshape(N, N)
    for i in (2, 3):
        assert strict[i, 2] == -1 and loose[i, 2] == cell(i, 1)
        assert strict[i, 4] == -1 and loose[i, 4] == cell(i, 4)
    assert np.all((strict == loose) | (strict == -1))


def test_same_seed_same_clip_other_seed_other_clip():
    bg, fg = texture(240, 320, 1, 2.0), texture(300, 200, 2, 2.0)
    a = Ly.layered_clip(bg, fg, 4, 128, 8, np.random.default_rng(7))
    b = Ly.layered_clip(bg, fg, 4, 128, 8, np.random.default_rng(7))
    c = Ly.layered_clip(bg, fg, 4, 128, 8, np.random.default_rng(8))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[1], c[1])


@pytest.mark.parametrize("seed", range(6))
def test_shapes_dtypes_and_valid_indices(seed):
    bg, fg = texture(180 + 40 * seed, 260, seed, 2.0), texture(120, 150 + 30 * seed, seed + 10, 2.0)
    frames, match = Ly.layered_clip(bg, fg, 4, 128, 8, np.random.default_rng(seed))
    assert frames.shape == (4, 128, 128, 3) and frames.dtype == np.uint8
    assert match.shape == (16 * 16,) and match.dtype == np.int64
    assert np.all((match == -1) | ((match >= 0) & (match < 16 * 16)))
    assert np.mean(match >= 0) > 0.3  # most of a clip moves trackably


def test_background_stays_inside_its_photo_even_with_large_camera_motion():
    small = texture(90, 120, 3, 2.0)
    for seed in range(10):
        scene = Ly.random_scene(
            small,
            small,
            4,
            128,
            np.random.default_rng(seed),
            num_layers=(0, 0),
            bg_shift=0.15,
            bg_zoom=0.1,
            bg_spin=0.1,
        )
        pixels = Ly.cell_centers(128, 1)  # every pixel centre
        for t in range(4):
            assert np.all(Ly.top_layer(scene, t, pixels) == 0), (seed, t)


def bilinear(frame: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """``float32 N 3``: `frame` at continuous points (x, y) (pixel centres at +0.5)."""
    maps = (points_xy - 0.5).astype(np.float32)  # N 2
    return cv2.remap(
        frame.astype(np.float32), maps[:, None, 0], maps[:, None, 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )[:, 0]


def test_rendered_pixels_are_the_top_layers_texture_at_the_motions_points():
    # strong affine motions (zoom 1.7 / 0.8, rotations) and unsmoothed textures: a half-pixel slip shows
    bg = Ly.Layer(texture(80, 90, 0), Ly.Motion((40.0, 45.0), (32.0, 30.0), (1.5, -2.0), 0.3, 0.05, 1.7, 1.02))
    mask = Ly.ellipse_mask(50, np.random.default_rng(0))
    fg = Ly.Layer(texture(50, 50, 1), Ly.Motion((25.0, 25.0), (30.0, 36.0), (3.0, 1.0), -0.4, 0.1, 0.8, 0.97), mask)
    scene = Ly.Scene.plain(SIZE, 3, [bg, fg])
    pixels = Ly.cell_centers(SIZE, 1)  # every pixel centre, row-major
    near = np.array([[0, 0], [-1.5, -1.5], [1.5, -1.5], [-1.5, 1.5], [1.5, 1.5]])
    for t in range(3):
        frame = Ly.render_frame(scene, t).reshape(-1, 3).astype(np.float32)  # (S S) 3
        owners = np.stack([Ly.top_layer(scene, t, pixels + d) for d in near])  # 5 (S S)
        for i, layer in enumerate(scene.layers):
            sel = np.all(owners == i, axis=0)  # away from the layer's edges
            assert sel.sum() > 200
            q = Ly.apply_affine(layer.motion.to_layer(t), pixels[sel])  # texture points
            expected = bilinear(layer.texture, q)
            assert np.abs(frame[sel] - expected).max() <= 1.0, (t, i)


@pytest.mark.parametrize("shape", Ly.SHAPES)
def test_hard_ownership_is_where_the_soft_edge_is_at_least_half(shape):
    # a white layer over black: the rendered value is 255 x alpha; hard ownership (the mask pixel containing the
    # point) and alpha >= 0.5 differ only at staircase corners of the mask (a half-pixel slip doubles the count)
    bg = Ly.Layer(np.zeros((SIZE, SIZE, 3), np.uint8), Ly.Motion((0.0, 0.0), (0.0, 0.0)))
    mask = shape(40, np.random.default_rng(1))
    fg = Ly.Layer(
        np.full((40, 40, 3), 255, np.uint8), Ly.Motion((20.0, 20.0), (32.0, 32.0), (0.7, 0.3), 0.3, 0.1, 1.3), mask
    )
    scene = Ly.Scene.plain(SIZE, 2, [bg, fg])
    for t in range(2):
        value = Ly.render_frame(scene, t)[..., 0].reshape(-1)  # (S S)
        hard = Ly.top_layer(scene, t, Ly.cell_centers(SIZE, 1)) == 1  # (S S)
        edge = (value > 0) & (value < 255)
        assert np.all(hard[value == 255]) and not np.any(hard[value == 0])
        assert np.sum(hard != (value >= 128)) <= 0.15 * edge.sum()


def matched_colors(scene: Ly.Scene, frames: np.ndarray, stride: int):
    """Target colours at the matched cells' centres, reference colours at their exact positions there, and the
    reference colours at a position one cell off (a wrong match)."""
    match = Ly.cell_match(scene, stride)
    centers = Ly.cell_centers(scene.size, stride)[match >= 0]  # M 2
    moved, visible = Ly.track_points(scene, centers, scene.num_frames - 1, scene.num_frames - 2)
    assert visible.all()
    # the match is the reference cell containing the exact position
    n = scene.size // stride
    cells = np.floor(moved / stride).astype(int)
    np.testing.assert_array_equal(match[match >= 0], cells[:, 1] * n + cells[:, 0])
    target = bilinear(frames[-1], centers)
    reference = bilinear(frames[-2], moved)
    wrong = bilinear(frames[-2], moved + (stride, 0))
    return target, reference, wrong


def colour_scene(seed: int, **kwargs) -> Ly.Scene:
    bg, fg = texture(256, 320, seed, 4.0), texture(300, 300, seed + 100, 4.0)
    return Ly.random_scene(
        bg,
        fg,
        4,
        128,
        np.random.default_rng(seed),
        num_layers=(2, 3),
        bg_crop=(0.6, 0.6),
        fg_crop=(0.5, 0.5),
        blur_prob=0.0,
        **kwargs,
    )


@pytest.mark.parametrize("seed", range(4))
def test_matched_colors_agree_without_lighting_change(seed):
    scene = colour_scene(seed, lighting=0.0)
    target, reference, wrong = matched_colors(scene, Ly.render_scene(scene), 8)
    diff = np.abs(target - reference).max(axis=1)  # M
    assert diff.max() <= 4.0  # bilinear resampling of a smooth texture, twice, and uint8 rounding
    assert np.median(np.abs(target - wrong).max(axis=1)) > 20  # one cell off is far larger: the test can fail


@pytest.mark.parametrize("seed", range(3))
def test_matched_colors_agree_up_to_the_lighting_change(seed):
    scene = colour_scene(seed, lighting=0.1)
    frames = Ly.render_scene(scene)
    target, reference, _ = matched_colors(scene, frames, 8)
    # the same surface colour c: |c (g_t - g_r) + b_t - b_r| <= 255 |g_t - g_r| + |b_t - b_r|, per channel
    bound = 255 * np.abs(scene.gain[-1] - scene.gain[-2]) + np.abs(scene.bias[-1] - scene.bias[-2])  # 3
    assert (np.abs(target - reference) - bound).max() <= 4.0
    # and undoing each frame's gain and bias gives the surface colour back
    c_target = (target - scene.bias[-1]) / scene.gain[-1]  # M 3
    c_reference = (reference - scene.bias[-2]) / scene.gain[-2]  # M 3
    assert np.abs(c_target - c_reference).max() <= 5.0
    plain = Ly.render_scene(Ly.Scene.plain(scene.size, scene.num_frames, scene.layers))
    assert np.abs(plain.astype(int) - frames).max() > 3  # the lighting did change the frames


def test_lighting_and_blur_off_render_the_layers_only():
    scene = colour_scene(0, lighting=0.0)
    assert np.all(scene.gain == 1) and np.all(scene.bias == 0) and np.all(scene.blur == 0)


def test_shapes_are_nonempty_and_inside_their_square():
    rng = np.random.default_rng(0)
    for shape in Ly.SHAPES:
        for _ in range(5):
            mask = shape(40, rng)
            assert mask.shape == (40, 40) and mask.dtype == bool
            assert 0.05 < mask.mean() < 0.9
            assert not mask[0].any() and not mask[-1].any()  # room for the anti-aliased edge


def test_load_photos_skips_unreadable_with_one_warning_and_errors_on_missing_or_empty(tmp_path):
    with pytest.raises(InputError, match="no such photo folder"):
        Ly.load_photos(tmp_path / "nope")
    (tmp_path / "notes.txt").write_text("not a photo")
    with pytest.raises(InputError, match="no readable photo"):
        Ly.load_photos(tmp_path)
    rgb = texture(20, 30, 0)
    cv2.imwrite(str(tmp_path / "b.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    (tmp_path / "a.jpg").write_bytes(b"garbage, not a jpeg")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        photos = Ly.load_photos(tmp_path)
    assert [p.name for p in photos.paths] == ["b.png"] and photos.num_skipped == 1
    assert [w.category for w in caught] == [Ly.SkippedPhotoWarning] and "a.jpg" in str(caught[0].message)
    np.testing.assert_array_equal(Ly.read_photo(photos.paths[0]), rgb)  # RGB, not BGR
    with pytest.raises(InputError, match="cannot decode"):
        Ly.read_photo(tmp_path / "a.jpg")


def test_size_must_be_a_multiple_of_the_stride():
    with pytest.raises(InputError, match="multiple"):
        Ly.layered_clip(texture(64, 64, 0), texture(64, 64, 1), 4, 100, 8, np.random.default_rng(0))


# ---------------------------------------------------------------------------------------- in the clip dataset


def test_dataset_layered_clips_carry_their_exact_match(tmp_path):
    from synthetic import make_kinetics_root

    from vidcolor.data import clips as C
    from vidcolor.data import index as I

    infos = [I.probe(p) for p in make_kinetics_root(tmp_path / "root", num_videos=2, size=96)]
    ds = C.ClipDataset(infos, num_clips=4, size=64, stride=8, layered_prob=1.0)
    for key in range(4):
        item = ds[key]
        match = item["match"]
        assert match.shape == (64,) and bool((match >= 0).any())
        assert bool((ds[key]["match"] == match).all()) and bool((ds[key]["gray"] == item["gray"]).all())
        # the gray input of a matched target cell is that of its match in the last reference (lighting aside)
        g_t = item["gray"][3, 0].reshape(8, 8, 8, 8).mean((1, 3)).reshape(-1)
        g_r = item["gray"][2, 0].reshape(8, 8, 8, 8).mean((1, 3)).reshape(-1)
        ok = match >= 0
        assert (g_t[ok] - g_r[match[ok]]).abs().mean() < 0.2
    off = C.ClipDataset(infos, num_clips=2, size=64, stride=8)
    assert "match" not in off[0]  # off: the paper's batch has no match key


def test_dataset_layered_clips_take_foregrounds_from_a_photo_folder(tmp_path):
    from synthetic import make_kinetics_root

    from vidcolor.data import clips as C
    from vidcolor.data import index as I

    infos = [I.probe(p) for p in make_kinetics_root(tmp_path / "root", num_videos=1, size=96)]
    photos = tmp_path / "photos"
    photos.mkdir()
    cv2.imwrite(str(photos / "a.png"), texture(80, 120, 1, sigma=2))
    with_photos = C.ClipDataset(infos, num_clips=2, size=64, stride=8, layered_prob=1.0, layered_photos=str(photos))
    plain = C.ClipDataset(infos, num_clips=2, size=64, stride=8, layered_prob=1.0)
    assert with_photos.photos == [photos / "a.png"]
    assert not bool((with_photos[0]["gray"] == plain[0]["gray"]).all())  # other foregrounds
    with pytest.raises(InputError, match="no such photo folder"):
        C.ClipDataset(infos, num_clips=2, layered_prob=0.5, layered_photos=str(tmp_path / "missing"))
    with pytest.raises(InputError, match="layered_prob"):
        C.ClipDataset(infos, num_clips=2, layered_prob=1.5)
