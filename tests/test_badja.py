"""BADJA reader: (row, col) at 1920x1080 -> (x, y) at 480p, DAVIS frame mapping, joints inside the DAVIS masks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vidcolor.errors import InputError
from vidcolor.io import badja


def test_synthetic_annotations(tmp_path):
    entries = [
        {
            "image_path": f"DAVIS/JPEGImages/Full-Resolution/seq/{n:05d}.jpg",
            "segmentation_path": "x",
            "joints": [[540.0, 960.0], [0.0, 0.0], [108.0, 1917.0]],
            "visibility": [True, False, True],
        }
        for n in (12, 7)  # out of order on purpose
    ]
    (tmp_path / "joint_annotations").mkdir()
    path = tmp_path / "joint_annotations" / "seq.json"
    path.write_text(json.dumps(entries))
    numbers, kp, vis = badja.read_annotations(path)
    assert numbers.tolist() == [7, 12]
    # (row, col) = (540, 960) at 1080p -> (x, y) = (426.67, 240) at 480p
    np.testing.assert_allclose(kp[0, 0], [960 * 480 / 1080, 240.0])
    np.testing.assert_allclose(kp[0, 2], [1917 * 480 / 1080, 48.0])
    assert vis[:, 1].sum() == 0 and vis[:, 0].all()
    assert badja.list_sequences(tmp_path) == ["seq"]
    with pytest.raises(InputError, match="JPEGImages/480p"):
        badja.read_sequence(tmp_path, tmp_path / "no-davis", "seq")
    path.write_text('[{"image_path": "a/00001.jpg"}]')
    with pytest.raises(InputError, match="seq.json"):
        badja.read_annotations(path)


@pytest.mark.shared_data
@pytest.mark.parametrize("seq", ["dog", "horsejump-high"])  # the two shortest of the four
def test_real_joints_inside_davis_masks(badja_root, davis_root, seq):
    s = badja.read_sequence(badja_root, davis_root, seq)
    assert s.frames.shape[1:] == (480, 854, 3) and s.annotated[0] == 0
    assert len(s.frames) == s.frame_numbers[-1] - s.frame_numbers[0] + 1 == s.annotated[-1] + 1
    assert s.visible.any(0).sum() >= 17  # ~20 of the 37 slots used

    def inside(keypoints):
        hits = []
        for a in range(len(s.annotated)):
            x, y = np.round(keypoints[a][s.visible[a]]).astype(int).T
            ok = (x >= 0) & (x < 854) & (y >= 0) & (y < 480)
            hits.append(s.masks[a][y.clip(0, 479), x.clip(0, 853)] & ok)
        return np.concatenate(hits).mean()

    # measured: dog 99%, horsejump-high 91% of visible joints on the mask (legs near the mask edge miss)
    assert inside(s.keypoints) >= 0.85
    assert inside(s.keypoints[..., ::-1]) <= 0.3  # (row, col) misread: off it
    dense_kp, dense_vis = s.dense_keypoints()
    assert np.isnan(dense_kp[1]).all() == (1 not in s.annotated) and dense_vis[s.annotated].any()
    np.testing.assert_array_equal(s.mask_area, s.masks.sum(axis=(1, 2)))


@pytest.mark.shared_data
def test_evaluate_badja_oracle_and_identity(badja_root, davis_root, tmp_path):
    from vidcolor.baselines.identity import IdentityKeypointTracker
    from vidcolor.evaluation.keypoints import evaluate_badja

    s = badja.read_sequence(badja_root, davis_root, "dog")
    oracle = lambda frames, kp0, vis0: s.dense_keypoints()[0]  # GT on annotated frames
    out = evaluate_badja(oracle, badja_root, davis_root, ["dog"])
    assert out["protocol"] == "badja" and out["pck@0.2"] == 1.0
    ident = evaluate_badja(IdentityKeypointTracker(), badja_root, davis_root, ["dog"], out_dir=tmp_path)
    assert 0 < ident["pck@0.2"] < ident["pck@0.5"] < 1
    assert (tmp_path / "metrics.json").is_file() and (tmp_path / "skeletons" / "dog.png").is_file()
