"""The paper's baselines through the API: `vidcolor.load("identity" | "flow")` are Models, with the trackers of
`vidcolor.tasks.trackers` (what `track`, `track-points` and `eval` run for method=identity|flow)."""

from __future__ import annotations

import numpy as np
import pytest

import vidcolor
from vidcolor.baselines.flow import FlowSegmentTracker
from vidcolor.baselines.flow_keypoints import FlowKeypointTracker
from vidcolor.baselines.identity import IdentitySegmentTracker


def clip():
    frames = np.random.default_rng(0).integers(0, 255, (5, 32, 40, 3), dtype=np.uint8)
    mask = np.zeros((32, 40), np.uint8)
    mask[8:16, 8:20] = 1
    return frames, mask


def test_identity_and_flow_are_models_with_the_baselines_masks_and_points():
    frames, mask = clip()
    identity = vidcolor.load("identity")
    assert identity.method == "identity" and identity.embedder is None and repr(identity) == "Model(identity baseline)"
    assert np.array_equal(identity.track(frames, mask), IdentitySegmentTracker()(frames, mask))
    flow = vidcolor.load("flow", flow={"method": "dis"})
    assert np.array_equal(flow.track(frames, mask), FlowSegmentTracker(method="dis")(frames, mask))
    tracks = flow.track_points(frames, [[10.0, 12.0]])
    xy = FlowKeypointTracker(method="dis")(frames, np.array([[10.0, 12.0]]), np.ones(1, bool))
    assert np.array_equal(tracks.xy, np.asarray(xy, np.float32)) and tracks.visible.all()


def test_a_config_with_a_baseline_method_gives_the_baseline_model():
    from vidcolor.api import Model
    from vidcolor.config import compose

    model = Model.from_config(compose("track", ["video=v", "method=flow", "flow.method=dis"]), [])
    assert model.method == "flow" and model.flow["method"] == "dis" and model.propagator is None
    assert isinstance(model.segment_tracker(), FlowSegmentTracker)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: vidcolor.load("identity", propagator="paper"), "no network to set"),
        (lambda: vidcolor.load("flow", flow={"nope": 1}), "flow fields"),
        (lambda: vidcolor.load(flow={"method": "dis"}), "flow= sets the flow baseline"),
        (lambda: vidcolor.load("identity").colorize(clip()[0]), "needs an embedding network"),
        (lambda: vidcolor.load("identity").tracker(), "needs an embedding network"),
        (lambda: vidcolor.load("identity").track(*clip(), propagator="crw"), "propagates no embeddings"),
        (
            lambda: vidcolor.load("identity").track_points(clip()[0], [[1.0, 1.0]], annotations={2: [[1.0, 1.0]]}),
            "need the pointer",
        ),
    ],
)
def test_what_a_baseline_cannot_do_is_one_line(call, message):
    with pytest.raises(vidcolor.InputError, match=message) as err:
        call()
    assert "\n" not in str(err.value)
