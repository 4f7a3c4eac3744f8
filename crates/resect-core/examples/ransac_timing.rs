//! `ransac_pnp` at high outlier rates, on scenes shared with a peer through a file:
//! `cargo run --release --example ransac_timing -- write FILE` writes crane scenes (sigma 1 px, outliers uniform in
//! the 640 x 480 image) for 100, 1,000 and 10,000 matches at 80 % and 90 % outliers;
//! `cargo run --release --example ransac_timing -- time FILE [THRESHOLD_PX]` runs `ransac_pnp` on every scene and
//! prints, per cell, the mean time per call (the thread's CPU time, from `/proc/thread-self/schedstat` on Linux,
//! so that waiting for a shared processor does not count; wall time elsewhere), the median samples drawn, the
//! inlier recall and the median rotation error against the truth.
//!
//! File layout (little-endian): `u64` scene count, then per scene `u64 n`, `f64 outlier ratio`, `f64 fx fy cx cy`,
//! the true pose as `f64` R (row-major) and t, `n` world points (`3 n f64`), `n` pixels (`2 n f64`) and `n`
//! inlier flags (`u8`).

use nalgebra::{Matrix3, Vector2, Vector3};
use resect_core::camera::{CameraModel, Pinhole};
use resect_core::estimate::ransac_pnp;
use resect_core::metrics::rotation_angle_deg;
use resect_core::pose::Pose;
use resect_core::rng::Rng;
use resect_core::robust::RansacOptions;
use resect_core::sim::wang_zhao_scene;
use std::io::{Read, Write};
use std::time::Instant;

const SIZES: [(usize, usize); 3] = [(100, 20), (1000, 6), (10_000, 2)];
const RATIOS: [f64; 2] = [0.8, 0.9];

struct Scene {
    ratio: f64,
    camera: Pinhole,
    truth: Pose,
    points: Vec<Vector3<f64>>,
    pixels: Vec<Vector2<f64>>,
    inlier: Vec<bool>,
}

fn make_scene(n: usize, ratio: f64, seed: u64) -> Scene {
    let s = wang_zhao_scene(n, 1.0, false, None, seed).unwrap();
    let mut rng = Rng::new(seed ^ 0x5eed);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut inlier = vec![true; n];
    let mut pixels = s.pixels.clone();
    for &i in &order[..(ratio * n as f64).round() as usize] {
        inlier[i] = false;
        pixels[i] = Vector2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0));
    }
    Scene {
        ratio,
        camera: s.camera,
        truth: s.pose_true,
        points: s.object_points,
        pixels,
        inlier,
    }
}

fn put(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn write(path: &str) {
    let mut out = Vec::new();
    let mut scenes = Vec::new();
    for (n, count) in SIZES {
        for ratio in RATIOS {
            for k in 0..count {
                scenes.push(make_scene(n, ratio, 7000 + 100 * n as u64 + k as u64));
            }
        }
    }
    out.extend_from_slice(&(scenes.len() as u64).to_le_bytes());
    for s in &scenes {
        out.extend_from_slice(&(s.points.len() as u64).to_le_bytes());
        put(&mut out, s.ratio);
        for v in [s.camera.fx, s.camera.fy, s.camera.cx, s.camera.cy] {
            put(&mut out, v);
        }
        for r in 0..3 {
            for c in 0..3 {
                put(&mut out, s.truth.rotation[(r, c)]);
            }
        }
        for v in s.truth.translation.iter() {
            put(&mut out, *v);
        }
        for p in &s.points {
            p.iter().for_each(|v| put(&mut out, *v));
        }
        for p in &s.pixels {
            p.iter().for_each(|v| put(&mut out, *v));
        }
        out.extend(s.inlier.iter().map(|&b| b as u8));
    }
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(&out))
        .unwrap();
}

struct Reader {
    bytes: Vec<u8>,
    at: usize,
}

impl Reader {
    fn u64(&mut self) -> u64 {
        let v = u64::from_le_bytes(self.bytes[self.at..self.at + 8].try_into().unwrap());
        self.at += 8;
        v
    }
    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
}

fn read(path: &str) -> Vec<Scene> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .unwrap();
    let mut r = Reader { bytes, at: 0 };
    (0..r.u64())
        .map(|_| {
            let n = r.u64() as usize;
            let ratio = r.f64();
            let camera = Pinhole::new(r.f64(), r.f64(), r.f64(), r.f64());
            let rotation = Matrix3::from_fn(|_, _| 0.0);
            let mut rotation = rotation;
            for i in 0..3 {
                for j in 0..3 {
                    rotation[(i, j)] = r.f64();
                }
            }
            let translation = Vector3::new(r.f64(), r.f64(), r.f64());
            let points = (0..n)
                .map(|_| Vector3::new(r.f64(), r.f64(), r.f64()))
                .collect();
            let pixels = (0..n).map(|_| Vector2::new(r.f64(), r.f64())).collect();
            let inlier = (0..n)
                .map(|_| {
                    r.at += 1;
                    r.bytes[r.at - 1] != 0
                })
                .collect();
            Scene {
                ratio,
                camera,
                truth: Pose::new(rotation, translation),
                points,
                pixels,
                inlier,
            }
        })
        .collect()
}

/// The CPU time of this thread (seconds), or the wall time since the first call where it is not available.
fn cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or_else(
            || START.get_or_init(Instant::now).elapsed().as_secs_f64(),
            |ns| ns * 1e-9,
        )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time(path: &str, threshold: f64) {
    let scenes = read(path);
    let options = RansacOptions {
        threshold,
        ..RansacOptions::default()
    };
    let mut cells: Vec<(usize, f64)> = Vec::new();
    for s in &scenes {
        let key = (s.points.len(), s.ratio);
        if !cells.contains(&key) {
            cells.push(key);
        }
    }
    for (n, ratio) in cells {
        let cell: Vec<&Scene> = scenes
            .iter()
            .filter(|s| s.points.len() == n && s.ratio == ratio)
            .collect();
        let (mut seconds, mut samples, mut errors) = (0.0, Vec::new(), Vec::new());
        let (mut found, mut truth) = (0usize, 0usize);
        for s in &cell {
            let bearings: Vec<Vector3<f64>> = s
                .pixels
                .iter()
                .map(|p| s.camera.unproject(p).unwrap())
                .collect();
            let obs = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
            let start = cpu_seconds();
            let r = ransac_pnp(&s.points, &bearings, obs, &options).unwrap();
            seconds += cpu_seconds() - start;
            samples.push(r.stats.iterations as f64);
            errors.push(rotation_angle_deg(&r.pose.rotation, &s.truth.rotation));
            truth += s.inlier.iter().filter(|&&b| b).count();
            found += r
                .inliers
                .iter()
                .zip(&s.inlier)
                .filter(|(&a, &b)| a && b)
                .count();
        }
        println!(
            "n {n} outliers {:.0} %: {:.0} us per call, samples {:.0}, recall {:.4}, rotation error {:.4} deg",
            100.0 * ratio,
            seconds * 1e6 / cell.len() as f64,
            median(samples),
            found as f64 / truth as f64,
            median(errors)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("write") => write(&args[1]),
        Some("time") => time(
            &args[1],
            args.get(2).and_then(|a| a.parse().ok()).unwrap_or(3.5),
        ),
        _ => eprintln!("usage: ransac_timing write FILE | time FILE [THRESHOLD_PX]"),
    }
}
