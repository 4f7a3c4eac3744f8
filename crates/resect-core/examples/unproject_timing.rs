//! Timing of `Camera::unproject_all` (`cargo run --release --example unproject_timing -- N REPS`, defaults 1000,
//! 2000): the median nanoseconds per pixel over REPS calls on N pixels spread uniformly over the image, for one
//! camera of each distortion model, the same through the per-point solver of the model, and the time to make the
//! camera (which computes the invertible disc of its distortion). The machine may be shared: compare two builds by
//! running them in turns, several times each.

use nalgebra::Vector2;
use resect_core::camera::{checked_unproject, Camera};
use resect_core::rng::Rng;
use std::hint::black_box;
use std::time::Instant;

fn cameras() -> Vec<(&'static str, Camera)> {
    let colmap = |model: &str, params: &[f64]| Camera::colmap(model, params, 1280, 960).unwrap();
    let opencv = |dist: &[f64]| {
        Camera::opencv(1000.0, 1000.0, 639.5, 479.5, dist)
            .unwrap()
            .with_image_size(1280, 960)
            .unwrap()
    };
    vec![
        (
            "SIMPLE_RADIAL",
            colmap("SIMPLE_RADIAL", &[1000.0, 640.0, 480.0, -0.1]),
        ),
        (
            "RADIAL",
            colmap("RADIAL", &[1000.0, 640.0, 480.0, -0.12, 0.03]),
        ),
        (
            "OPENCV",
            colmap(
                "OPENCV",
                &[1000.0, 1002.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4],
            ),
        ),
        ("opencv-5", opencv(&[-0.25, 0.08, 1e-3, -5e-4, 0.01])),
        (
            "opencv-8",
            opencv(&[0.9, -0.1, 4e-4, -3e-4, 0.002, 1.2, 0.05, 0.001]),
        ),
        (
            "OPENCV_FISHEYE",
            colmap(
                "OPENCV_FISHEYE",
                &[420.0, 421.0, 640.0, 480.0, 0.05, -0.01, 0.002, -0.0005],
            ),
        ),
        (
            "crane",
            Camera::photogrammetric(resect_core::camera::Photogrammetric::crane_paper()).unwrap(),
        ),
    ]
}

fn median_ns_per_pixel(n: usize, reps: usize, mut call: impl FnMut()) -> f64 {
    call();
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            call();
            t0.elapsed().as_secs_f64() * 1e9 / n as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let arg = |i: usize, default: usize| {
        std::env::args()
            .nth(i)
            .map(|a| a.parse().expect("a whole number"))
            .unwrap_or(default)
    };
    let (n, reps) = (arg(1, 1000), arg(2, 2000));
    for (name, cam) in cameras() {
        let size = cam.image_size().expect("a size");
        let mut rng = Rng::new(3);
        let pixels: Vec<Vector2<f64>> = (0..n)
            .map(|_| {
                Vector2::new(
                    rng.uniform_in(-0.5, f64::from(size.width) - 0.5),
                    rng.uniform_in(-0.5, f64::from(size.height) - 0.5),
                )
            })
            .collect();
        let batched = median_ns_per_pixel(n, reps, || {
            black_box(cam.unproject_all(black_box(&pixels))).expect("bearings");
        });
        let per_point = median_ns_per_pixel(n, reps.div_ceil(20), || {
            for p in &pixels {
                black_box(checked_unproject(cam.model(), black_box(p))).expect("a bearing");
            }
        });
        let made = median_ns_per_pixel(1, reps, || {
            black_box(Camera::new(*cam.model(), cam.image_size())).expect("a camera");
        });
        println!(
            "{name:>16}: {batched:7.1} ns per pixel batched, {per_point:7.1} per point; made in {:.2} us",
            made * 1e-3
        );
    }
}
