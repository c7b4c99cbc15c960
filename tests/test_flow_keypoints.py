import numpy as np

from vidcolor.baselines.flow_keypoints import FlowKeypointTracker


def _moving_texture(num_frames=6, shift=(3, 2), size=(96, 128)):
    rng = np.random.default_rng(0)
    big = (rng.random((size[0] + 64, size[1] + 64)) * 255).astype(np.uint8)
    import cv2

    big = cv2.GaussianBlur(big, (7, 7), 2)
    frames = []
    for t in range(num_frames):
        dx, dy = shift[0] * t, shift[1] * t  # content moves by +shift per frame
        crop = big[32 - dy : 32 - dy + size[0], 32 - dx : 32 - dx + size[1]]
        frames.append(np.repeat(crop[..., None], 3, -1))
    return np.stack(frames)


def test_flow_keypoints_follow_known_shift():
    frames = _moving_texture()
    kp0 = np.array([[40.0, 30.0], [80.0, 60.0], [5.0, 5.0]], np.float32)
    out = FlowKeypointTracker("farneback")(frames, kp0, np.array([True, True, False]))
    expected = kp0[:2] + np.array([3.0, 2.0]) * (len(frames) - 1)
    np.testing.assert_allclose(out[-1, :2], expected, atol=1.0)
    assert np.isnan(out[:, 2]).all()  # invisible in frame 0 -> never predicted
