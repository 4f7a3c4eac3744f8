"""Sequences: track_pnp offline and online, PoseTracker, against the single-frame limit on seeded sequences."""

import numpy as np
import pytest

import resect as rs

CAM = rs.sim.sequence_camera()
MARKER = rs.sim.square_marker(0.1)


def _frames(seq, target=MARKER):
    return [(target[f.visible], f.image_points) if len(f.visible) >= 4 else None for f in seq]


def _errors(seq, poses):
    return np.array([rs.metrics.attitude_error_deg(f.pose_true.R, p.R) if p is not None else 180.0
                     for f, p in zip(seq, poses)])


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_noise_free_sequences_give_the_true_poses(mode):
    seq = rs.sim.target_sequence(MARKER, 60, noise_px=0.0, seed=3)
    # offline estimates the (zero) noise from the residuals; the online tracker's first frames assume 1 px until
    # enough residuals are pooled, so that its causal estimate trades the frame against the prediction: told the
    # noise, both give the true poses
    poses = rs.track_pnp(_frames(seq), CAM, mode=mode, sigma_px=None if mode == "offline" else 1e-6)
    for f, p in zip(seq, poses):
        assert p is not None
        assert np.abs(p.R - f.pose_true.R).max() < 1e-9
        assert np.abs(p.center - f.pose_true.center).max() < 1e-9 * np.linalg.norm(f.pose_true.center)
        assert p.stats["path"] == f"sequence-{mode}"


def test_the_sequence_beats_the_single_frame_limit():
    bad = {"frame": 0, "online": 0, "offline": 0, "limit": 0}
    count = 0
    for seed in (0, 1):
        seq = rs.sim.target_sequence(MARKER, 300, noise_px=1.0, seed=seed)
        frames = _frames(seq)
        for mode in ("frame", "online", "offline"):
            bad[mode] += int((_errors(seq, rs.track_pnp(frames, CAM, mode=mode)) >= 10).sum())
        limit = [rs.refine_pose(f.pose_true, fr[0], fr[1], CAM) if fr is not None else None
                 for f, fr in zip(seq, frames)]
        bad["limit"] += int((_errors(seq, limit) >= 10).sum())
        count += len(seq)
    # LM from the true pose in every frame is the best any single-frame method can do
    assert bad["limit"] > 0.05 * count
    assert bad["frame"] >= bad["limit"]
    assert bad["online"] <= bad["limit"]
    assert bad["offline"] <= 0.5 * bad["limit"]


def test_offline_poses_carry_a_precision_that_covers_their_error():
    seq = rs.sim.target_sequence(MARKER, 300, noise_px=1.0, seed=5)
    poses = rs.track_pnp(_frames(seq), CAM, sigma_px=1.0)
    z = []
    for f, p in zip(seq, poses):
        err = p.center - f.pose_true.center
        z.append(err / p.std_center)
    z = np.concatenate(z)
    # the smoother's marginal standard deviations are neither far too small nor far too large
    assert 0.5 < np.sqrt(np.mean(z ** 2)) < 2.0


def test_missing_frames_and_frames_with_too_few_points_have_no_pose():
    seq = rs.sim.target_sequence(MARKER, 40, noise_px=0.5, seed=2)
    frames = _frames(seq)
    frames[5] = None
    frames[9] = (MARKER[:2], seq[9].image_points[:2])
    for mode in ("offline", "online", "frame"):
        poses = rs.track_pnp(frames, CAM, mode=mode)
        assert poses[5] is None and poses[9] is None
        assert all(p is not None for k, p in enumerate(poses) if k not in (5, 9))


def test_frames_may_see_different_points():
    board = np.array([[x, y, 0.0] for x in (-0.2, 0.0, 0.2) for y in (-0.15, 0.0, 0.15)])
    seq = rs.sim.target_sequence(board, 80, noise_px=0.5, seed=4)
    frames = []
    for k, f in enumerate(seq):
        keep = f.visible[k % 3:] if len(f.visible) > 6 else f.visible
        rows = np.isin(f.visible, keep)
        frames.append((board[f.visible[rows]], f.image_points[rows]))
    poses = rs.track_pnp(frames, CAM)
    assert np.median(_errors(seq, poses)) < 0.5


def test_ransac_per_frame_sets_outliers_aside():
    board = np.array([[x, y, 0.0] for x in (-0.2, -0.1, 0.0, 0.1, 0.2) for y in (-0.15, 0.0, 0.15)])
    seq = rs.sim.target_sequence(board, 40, noise_px=0.5, seed=6)
    frames = []
    for k, f in enumerate(seq):
        px = f.image_points.copy()
        px[0] += 40.0
        frames.append((board[f.visible], px))
    poses = rs.track_pnp(frames, CAM, ransac=True, threshold_px=3.0, sigma_px=0.5)
    assert np.median(_errors(seq, poses)) < 0.5
    assert all(p.fit_ok and p.stats["inliers"] == len(fr[0]) - 1 for p, fr in zip(poses, frames))
    # without RANSAC the outlier stays, and at the known noise every frame's fit says so
    plain = rs.track_pnp(frames, CAM, sigma_px=0.5)
    assert not any(p.fit_ok for p in plain)


def test_the_online_tracker_one_frame_at_a_time_equals_the_online_mode():
    seq = rs.sim.target_sequence(MARKER, 50, noise_px=1.0, seed=7)
    frames = _frames(seq)
    listed = rs.track_pnp(frames, CAM, mode="online")
    tracker = rs.PoseTracker(CAM)
    for k, fr in enumerate(frames):
        p = tracker.update(*fr)
        assert np.allclose(p.R, listed[k].R, atol=1e-12)
    assert tracker.frames == len(frames)
    tracker.skip()  # a frame without observations counts
    assert tracker.frames == len(frames) + 1
    tracker.reset()
    assert tracker.update(*frames[0]).stats["track"] == "started"


def test_opencv_shaped_arrays_are_taken():
    seq = rs.sim.target_sequence(MARKER, 10, noise_px=0.0, seed=8)
    frames = [(MARKER[f.visible].reshape(-1, 1, 3), f.image_points.reshape(-1, 1, 2).astype(np.float32)) for f in seq]
    poses = rs.track_pnp(frames, CAM)
    assert np.abs(poses[3].R - seq[3].pose_true.R).max() < 1e-4  # float32 pixels


def test_bad_input_names_the_argument():
    seq = rs.sim.target_sequence(MARKER, 10, noise_px=0.5, seed=9)
    frames = _frames(seq)
    with pytest.raises(rs.InputError, match="times"):
        rs.track_pnp(frames, CAM, times=[0, 1, 2, 3, 3, 5, 6, 7, 8, 9])
    with pytest.raises(rs.InputError, match="times"):
        rs.track_pnp(frames, CAM, times=[0, 1])
    bad = list(frames)
    bad[2] = (MARKER, np.full((4, 2), np.nan))
    with pytest.raises(rs.InputError, match=r"frames\[2\]"):
        rs.track_pnp(bad, CAM)
    with pytest.raises(rs.InputError, match=r"frames\[1\]"):
        rs.track_pnp([frames[0], "abc"], CAM)
    with pytest.raises(rs.InputError, match="mode"):
        rs.track_pnp(frames, CAM, mode="smooth")
    with pytest.raises(rs.InputError, match="process_noise"):
        rs.track_pnp(frames, CAM, process_noise=(-1.0, 0.01))
    tracker = rs.PoseTracker(CAM)
    tracker.update(*frames[0], time=1.0)
    with pytest.raises(rs.InputError, match="times"):
        tracker.update(*frames[1], time=0.5)


def test_a_lag_uses_the_frames_after_and_gives_every_frame_its_pose():
    seq = rs.sim.target_sequence(MARKER, 200, noise_px=2.0, seed=11)
    frames = _frames(seq)
    causal = (_errors(seq, rs.track_pnp(frames, CAM, mode="online")) >= 10).sum()
    lagged_poses = rs.track_pnp(frames, CAM, mode="online", lag=8)
    assert all(p is not None for p in lagged_poses)
    assert (_errors(seq, lagged_poses) >= 10).sum() <= causal
    tracker = rs.PoseTracker(CAM, lag=3)
    got = [tracker.update(*fr) for fr in frames[:10]]
    assert got[:3] == [None, None, None]
    assert [p.stats["frame"] for p in got[3:]] == list(range(7))
    assert [k for k, _ in tracker.finish()] == [7, 8, 9]
    with pytest.raises(rs.InputError, match="lag"):
        rs.PoseTracker(CAM, lag=12)


def _device_sequence(noise_rad, seed, frames=80):
    """A two-camera rig 20 cm wide moving about a board of 16 points: per frame the board's points and the rays of
    both cameras to every point (directions perturbed by ``noise_rad``)."""
    board = np.array([[x, y, 0.0] for x in (-0.15, -0.05, 0.05, 0.15) for y in (-0.15, -0.05, 0.05, 0.15)])
    seq = rs.sim.target_sequence(board, frames, noise_px=0.0, distance=(3.0, 8.0), seed=seed)
    rng = np.random.default_rng(seed)
    origins = np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])
    out = []
    for f in seq:
        in_device = board @ f.pose_true.R.T + f.pose_true.t
        o = np.repeat(origins, len(board), axis=0)
        d = np.vstack([in_device - c for c in origins])
        d = d / np.linalg.norm(d, axis=1, keepdims=True) + rng.normal(0.0, noise_rad, d.shape)
        out.append((np.vstack([board, board]), rs.Rays(o, d)))
    return seq, out


def test_a_generalized_device_sequence_is_tracked():
    seq, frames = _device_sequence(0.0, 1, frames=30)
    for mode in ("offline", "online"):
        poses = rs.track_gpnp(frames, mode=mode, sigma_rad=None if mode == "offline" else 1e-9)
        assert all(np.abs(p.R - f.pose_true.R).max() < 1e-8 for f, p in zip(seq, poses))
    seq, frames = _device_sequence(2e-3, 2)
    single = _errors(seq, rs.track_gpnp(frames, mode="frame"))
    smoothed = _errors(seq, rs.track_gpnp(frames))
    tracker = rs.PoseTracker(None)
    online = _errors(seq, [tracker.update(*f) for f in frames])
    assert np.median(smoothed) < 0.7 * np.median(single)
    assert np.median(online) < np.median(single)
    with pytest.raises(rs.InputError, match=r"frames\[0\] rays"):
        rs.track_gpnp([(frames[0][0], "rays")])


def test_trusted_poses_are_rarely_bad():
    counts = {"offline": [0, 0], "online": [0, 0]}
    for seed in (0, 1):
        seq = rs.sim.target_sequence(MARKER, 300, noise_px=2.0, seed=seed)
        frames = _frames(seq)
        for mode in counts:
            poses = rs.track_pnp(frames, CAM, mode=mode)
            trusted = [e for e, p in zip(_errors(seq, poses), poses) if p is not None and p.trusted]
            counts[mode][0] += sum(e >= 10 for e in trusted)
            counts[mode][1] += len(trusted)
    # per frame at 2 px, a quarter of the marker's poses are trusted and 16 % of those are 10 deg or more off
    assert counts["offline"][1] > 0.6 * 600 and counts["offline"][0] <= 0.02 * counts["offline"][1]
    assert counts["online"][1] > 0.3 * 600 and counts["online"][0] <= 0.08 * counts["online"][1]
