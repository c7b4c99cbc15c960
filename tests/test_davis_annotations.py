"""The simulated user of `vidcolor eval davis.annotations=K`: frame 0 always first, the choices (uniform, worst,
suggest, the frames of an earlier run), scores with and without the annotated frames, K = 1 exactly today's eval,
the baselines with the pointer's frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from synthetic import moving_texture_frames

from vidcolor.baselines.identity import IdentitySegmentTracker
from vidcolor.errors import InputError
from vidcolor.evaluation.davis import User, evaluate_tracker
from vidcolor.io.images import write_label_png, write_rgb

T, PATCH = 13, 12


def make_davis(root: Path, seqs=("alpha", "beta")) -> Path:
    """Sequences of a patch moving 3 px right, 1 down per frame, with the ground truth of every frame."""
    for i, seq in enumerate(seqs):
        frames, xy = moving_texture_frames(T, (3, 1), (64, 64), PATCH, (4, 4), seed=i)
        for t, frame in enumerate(frames):
            write_rgb(root / "JPEGImages" / "480p" / seq / f"{t:05d}.jpg", frame)
            mask = np.zeros((64, 64), np.uint8)
            x, y = int(xy[t, 0]), int(xy[t, 1])
            mask[y : y + PATCH, x : x + PATCH] = 1
            write_label_png(root / "Annotations" / "480p" / seq / f"{t:05d}.png", mask)
    return root


def evaluate(tracker, root, out, user=None, method="m"):
    return evaluate_tracker(tracker, root, None, out, method=method, overlays=False, user=user or User())


def test_uniform_and_worst_rounds_scores_with_and_without_the_annotated_frames(tmp_path):
    root = make_davis(tmp_path / "davis")
    today = evaluate(IdentitySegmentTracker(), root, tmp_path / "k1")
    once = evaluate(IdentitySegmentTracker(), root, tmp_path / "k1u", User(1, "uniform"))
    assert once["J&F-Mean"] == today["J&F-Mean"] and "rounds" not in today and "J&F-Mean-unannotated" not in today
    uniform = evaluate(IdentitySegmentTracker(), root, tmp_path / "uniform", User(3, "uniform"))
    assert uniform["annotated_frames"] == {"alpha": [0, 4, 9], "beta": [0, 4, 9]}
    rounds = uniform["rounds"]
    assert [r["annotations"] for r in rounds] == [1, 2, 3]
    assert rounds[0]["J&F-Mean"] == pytest.approx(today["J&F-Mean"])
    assert rounds[0]["J&F-Mean"] < rounds[1]["J&F-Mean"] < rounds[2]["J&F-Mean"]
    assert rounds[-1]["J&F-Mean"] == pytest.approx(uniform["J&F-Mean"])  # the results written
    assert uniform["J&F-Mean-unannotated"] == pytest.approx(rounds[-1]["J&F-Mean-unannotated"])
    assert uniform["J&F-Mean-unannotated"] < uniform["J&F-Mean"] < 1  # given frames: J = 1
    worst = evaluate(IdentitySegmentTracker(), root, tmp_path / "worst", User(2, "worst"))
    assert worst["annotated_frames"]["alpha"] == [0, 4]  # identity: the first frame the patch has left
    saved = json.loads((tmp_path / "worst" / "annotated_frames.json").read_text())
    assert saved["frames"] == worst["annotated_frames"] and (tmp_path / "worst" / "jf_per_round.png").is_file()
    again = evaluate(
        IdentitySegmentTracker(),
        root,
        tmp_path / "again",
        User.from_file(2, "suggest", tmp_path / "worst" / "annotated_frames.json"),
    )
    assert again["annotated_frames"] == worst["annotated_frames"] and again["J&F-Mean"] == worst["J&F-Mean"]


def test_suggest_needs_a_confidence_and_bad_settings_are_one_line(tmp_path):
    root = make_davis(tmp_path / "davis", seqs=("alpha",))
    with pytest.raises(InputError, match="annotation_frames"):
        evaluate(IdentitySegmentTracker(), root, tmp_path / "s", User(2, "suggest"))
    for make, message in [
        (lambda: User(0), "annotations=0"),
        (lambda: User(2, "best"), "annotation_choice"),
        (lambda: User.from_file(2, "suggest", tmp_path / "none.json"), "none.json"),
    ]:
        with pytest.raises(InputError, match=message):
            make()


def test_the_pointer_suggests_and_the_baselines_take_its_frames(tmp_path):
    from vidcolor.checkpoint import random_embedder
    from vidcolor.propagate import Propagator
    from vidcolor.tasks.segments import PointerSegmentTracker

    root = make_davis(tmp_path / "davis")
    net = random_embedder(0, dim=8, backbone_channels=16, head_channels=8)
    tracker = PointerSegmentTracker(net, Propagator(window=2, temperature=0.05, input_size=(64, 64)))
    today = evaluate(tracker, root, tmp_path / "k1")
    pointer = evaluate(tracker, root, tmp_path / "pointer", User(3, "suggest"))
    assert pointer["rounds"][0]["J&F-Mean"] == pytest.approx(today["J&F-Mean"])
    for frames in pointer["annotated_frames"].values():
        assert frames[0] == 0 and len(set(frames)) == 3 and all(1 <= t <= T - 2 for t in frames[1:])
    frames_file = tmp_path / "pointer" / "annotated_frames.json"
    ident = evaluate(IdentitySegmentTracker(), root, tmp_path / "identity", User.from_file(3, "suggest", frames_file))
    assert ident["annotated_frames"] == pointer["annotated_frames"]


def test_eval_command_with_annotations_and_its_one_line_error(tmp_path):
    import os
    import subprocess
    import sys

    root = make_davis(tmp_path / "davis", seqs=("alpha",))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cmd = [
        str(Path(sys.executable).with_name("vidcolor")),
        "eval",
        "method=identity",
        f"davis.root={root}",
        "progress=false",
        "davis.overlays=false",
        "davis.annotations=2",
    ]
    done = subprocess.run(
        [*cmd, "davis.annotation_choice=uniform", f"hydra.run.dir={tmp_path / 'run'}"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    scores = summary["tasks"]["davis"]
    assert scores["J&F-Mean-unannotated"] < scores["J&F-Mean"] and summary["annotations"]["choice"] == "uniform"
    bad = subprocess.run(
        [*cmd, f"hydra.run.dir={tmp_path / 'bad'}"], capture_output=True, text=True, env=env, timeout=300
    )
    assert bad.returncode == 2 and "annotation_frames" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
