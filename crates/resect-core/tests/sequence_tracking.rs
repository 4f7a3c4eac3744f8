//! Sequences: exact poses on noise-free sequences, the accuracy against the single-frame limit on noisy ones, and
//! the typed errors of bad times.

use nalgebra::{Vector2, Vector3};
use resect_core::camera::{Camera, CameraModel, Pinhole};
use resect_core::pose::rotation_angle;
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::sequence::{track_offline, track_online, FrameInput, Observed, SequenceOptions};
use resect_core::sim::sequence::{
    sequence_camera, square_marker, target_sequence, Motion, SequenceFrame, SequenceSpec,
};
use resect_core::Error;

struct Sequence {
    pinhole: Pinhole,
    camera: Camera,
    frames: Vec<SequenceFrame>,
    points: Vec<Vec<Vector3<f64>>>,
    bearings: Vec<Vec<Vector3<f64>>>,
}

fn sequence(frames: usize, noise_px: f64, seed: u64) -> Sequence {
    let target = square_marker(0.1);
    let spec = SequenceSpec {
        frames,
        motion: Motion::Smooth,
        noise_px,
        distance: (6.0, 15.0),
        max_tilt_deg: 70.0,
        seed,
    };
    let frames = target_sequence(&target, &spec);
    let pinhole = sequence_camera();
    let camera = Camera::pinhole(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, 0.0).unwrap();
    let points = frames
        .iter()
        .map(|f| f.visible.iter().map(|&i| target[i]).collect())
        .collect();
    let bearings = frames
        .iter()
        .map(|f| {
            f.pixels
                .iter()
                .map(|p| pinhole.unproject(p).unwrap())
                .collect()
        })
        .collect();
    Sequence {
        pinhole,
        camera,
        frames,
        points,
        bearings,
    }
}

impl Sequence {
    fn inputs(&self) -> Vec<Option<FrameInput<'_>>> {
        (0..self.frames.len())
            .map(|k| {
                (self.points[k].len() == 4).then(|| FrameInput {
                    object_points: &self.points[k],
                    observed: Observed::Central {
                        bearings: &self.bearings[k],
                        camera: Some((&self.camera, &self.frames[k].pixels[..])),
                    },
                    time: k as f64,
                })
            })
            .collect()
    }

    fn attitude_errors_deg<'a>(
        &self,
        poses: impl Iterator<Item = Option<&'a resect_core::Pose>>,
    ) -> Vec<f64> {
        poses
            .zip(&self.frames)
            .map(|(p, f)| {
                p.map_or(180.0, |p| {
                    rotation_angle(&p.rotation, &f.pose_true.rotation).to_degrees()
                })
            })
            .collect()
    }
}

fn bad(errors: &[f64]) -> usize {
    errors.iter().filter(|&&e| e >= 10.0).count()
}

#[test]
fn noise_free_sequences_give_the_true_poses_offline_and_online() {
    let seq = sequence(60, 0.0, 3);
    let inputs = seq.inputs();
    let offline = track_offline(&inputs, &SequenceOptions::default()).unwrap();
    // told the noise, the online tracker trades nothing against the prediction either
    let mut told = SequenceOptions::default();
    told.solve.noise_sigma = Some(1e-6);
    let online = track_online(&inputs, &told, 0).unwrap();
    for (k, f) in seq.frames.iter().enumerate() {
        for s in [&offline.frames[k], &online[k]] {
            let s = s.as_ref().expect("a pose");
            assert!(
                (s.pose.rotation - f.pose_true.rotation).norm() < 1e-9,
                "frame {k}"
            );
            let c = f.pose_true.center();
            assert!((s.pose.center() - c).norm() < 1e-9 * c.norm(), "frame {k}");
        }
    }
}

#[test]
fn the_sequence_beats_the_single_frame_limit() {
    let (mut limit, mut online_bad, mut offline_bad) = (0, 0, 0);
    for seed in 0..2 {
        let seq = sequence(300, 1.0, seed);
        let inputs = seq.inputs();
        let options = SequenceOptions::default();
        let offline = track_offline(&inputs, &options).unwrap();
        let online = track_online(&inputs, &options, 0).unwrap();
        let from_truth: Vec<Option<resect_core::Pose>> = inputs
            .iter()
            .zip(&seq.frames)
            .map(|(i, f)| {
                i.as_ref().map(|i| {
                    let pixels: &[Vector2<f64>] = &f.pixels;
                    refine_reprojection(
                        &f.pose_true,
                        i.object_points,
                        pixels,
                        &seq.pinhole,
                        &LmOptions::default(),
                    )
                    .pose
                })
            })
            .collect();
        limit += bad(&seq.attitude_errors_deg(from_truth.iter().map(Option::as_ref)));
        online_bad +=
            bad(&seq.attitude_errors_deg(online.iter().map(|s| s.as_ref().map(|s| &s.pose))));
        offline_bad +=
            bad(&seq
                .attitude_errors_deg(offline.frames.iter().map(|s| s.as_ref().map(|s| &s.pose))));
    }
    assert!(limit > 30, "the scenes are hard enough: {limit}");
    assert!(online_bad <= limit, "online {online_bad}, limit {limit}");
    assert!(
        2 * offline_bad <= limit,
        "offline {offline_bad}, limit {limit}"
    );
}

#[test]
fn missing_frames_have_no_pose_and_bad_times_name_the_frame() {
    let seq = sequence(20, 0.5, 5);
    let mut inputs = seq.inputs();
    inputs[4] = None;
    let found = track_offline(&inputs, &SequenceOptions::default()).unwrap();
    assert!(found.frames[4].is_none() && found.frames[5].is_some());
    assert!(found.skipped.iter().any(|(k, _)| *k == 4));
    if let Some(f) = inputs[7].as_mut() {
        f.time = 3.0;
    }
    for error in [
        track_offline(&inputs, &SequenceOptions::default()).unwrap_err(),
        track_online(&inputs, &SequenceOptions::default(), 0).unwrap_err(),
    ] {
        assert_eq!(error.index, 7);
        assert!(
            matches!(
                error.error,
                Error::OutOfRange {
                    parameter: "times",
                    ..
                }
            ),
            "{:?}",
            error.error
        );
    }
}
