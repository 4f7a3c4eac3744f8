//! Bad frames (attitude error >= 10 deg) of a square marker sequence: auto per frame, LM from the truth per frame
//! (the single-frame limit), the online tracker and the offline smoother.
//!
//! `cargo run --release --example track_sequence -- [frames] [sigma] [smooth|jerky]`

use resect_core::camera::{Camera, CameraModel};
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::pose::rotation_angle;
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::sequence::{track_offline, track_online, FrameInput, Observed, SequenceOptions};
use resect_core::sim::sequence::{
    sequence_camera, square_marker, target_sequence, Motion, SequenceSpec,
};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(600);
    let sigma: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let motion = match args.get(3).map(String::as_str) {
        Some("jerky") => Motion::Jerky,
        _ => Motion::Smooth,
    };
    let target = square_marker(0.1);
    let pinhole = sequence_camera();
    let camera =
        Camera::pinhole(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, 0.0).expect("camera");
    let (mut bad, mut counted) = ([0usize; 4], 0usize);
    let mut times = [0.0f64; 3];
    for seed in 0..4u64 {
        let spec = SequenceSpec {
            frames,
            motion,
            noise_px: sigma,
            distance: (6.0, 15.0),
            max_tilt_deg: 70.0,
            seed,
        };
        let seq = target_sequence(&target, &spec);
        let points: Vec<Vec<_>> = seq
            .iter()
            .map(|f| f.visible.iter().map(|&i| target[i]).collect())
            .collect();
        let bearings: Vec<Vec<_>> = seq
            .iter()
            .map(|f| {
                f.pixels
                    .iter()
                    .map(|p| camera.unproject(p).unwrap())
                    .collect()
            })
            .collect();
        let inputs: Vec<Option<FrameInput>> = (0..seq.len())
            .map(|k| {
                (points[k].len() >= 4).then(|| FrameInput {
                    object_points: &points[k],
                    observed: Observed::Central {
                        bearings: &bearings[k],
                        camera: Some((&camera, &seq[k].pixels[..])),
                    },
                    time: k as f64,
                })
            })
            .collect();
        let options = SequenceOptions::default();
        let t0 = Instant::now();
        let per_frame: Vec<_> = (0..seq.len())
            .map(|k| {
                inputs[k].as_ref().and_then(|_| {
                    let px: &[nalgebra::Vector2<f64>] = &seq[k].pixels;
                    solve_pnp(
                        &points[k],
                        &bearings[k],
                        Method::Auto,
                        &SolveOptions::default(),
                        Some((&camera as &dyn CameraModel, px)),
                    )
                    .ok()
                })
            })
            .collect();
        times[0] += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let online = track_online(&inputs, &options, 0).expect("online");
        times[1] += t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        let offline = track_offline(&inputs, &options).expect("offline");
        times[2] += t2.elapsed().as_secs_f64();
        for k in 0..seq.len() {
            let Some(f) = &inputs[k] else { continue };
            counted += 1;
            let truth = seq[k].pose_true;
            let err = |r: &nalgebra::Matrix3<f64>| rotation_angle(r, &truth.rotation).to_degrees();
            let limit = refine_reprojection(
                &truth,
                f.object_points,
                &seq[k].pixels,
                &camera,
                &LmOptions::default(),
            );
            let errors = [
                per_frame[k]
                    .as_ref()
                    .map_or(180.0, |s| err(&s.pose.rotation)),
                err(&limit.pose.rotation),
                online[k].as_ref().map_or(180.0, |s| err(&s.pose.rotation)),
                offline.frames[k]
                    .as_ref()
                    .map_or(180.0, |s| err(&s.pose.rotation)),
            ];
            for (b, e) in bad.iter_mut().zip(errors) {
                *b += usize::from(e >= 10.0);
            }
        }
        if seed == 0 {
            println!(
                "sigma used {:.3}, process noise {:?}",
                offline.sigma, offline.process_noise
            );
        }
    }
    let pct = |b: usize| 100.0 * b as f64 / counted as f64;
    println!(
        "sigma {sigma} {motion:?}, {counted} frames: auto per frame {:.1} %, LM from truth {:.1} %, online {:.1} %, offline {:.1} %",
        pct(bad[0]), pct(bad[1]), pct(bad[2]), pct(bad[3])
    );
    let per = |t: f64| 1e6 * t / counted as f64;
    println!(
        "us per frame: per frame {:.1}, online {:.1}, offline {:.1}",
        per(times[0]),
        per(times[1]),
        per(times[2])
    );
}
