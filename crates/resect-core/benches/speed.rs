//! Native timings of the fast paths (`cargo bench -p resect-core`): P3P, NP3P, `auto` at n = 4 / 10 / 50 / 200,
//! the generalized `auto` at n = 50, the Levenberg-Marquardt refinement at n = 10 / 100 / 1000 from a start 1
//! degree off, and RANSAC on 1000 matches with 50 % outliers. Scenes: the crane paper's protocol (`sim::wang_zhao_scene`, sigma 1 px) and Chen &
//! Chang's (`sim::chen_chang_scene`).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector2, Vector3};
use resect_core::camera::CameraModel;
use resect_core::estimate::ransac_pnp;
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::gpnp::np3p::np3p;
use resect_core::pnp::p3p::p3p;
use resect_core::pose::{matrix_from_rvec, Pose};
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::rng::Rng;
use resect_core::robust::RansacOptions;
use resect_core::sim::{chen_chang_scene, wang_zhao_scene};
use std::hint::black_box;

fn bench_minimal(c: &mut Criterion) {
    let s = wang_zhao_scene(3, 0.0, false, None, 1).unwrap();
    let pts = [s.object_points[0], s.object_points[1], s.object_points[2]];
    let b: Vec<Vector3<f64>> = pts.iter().map(|x| s.pose_true.transform(x)).collect();
    let bearings = [b[0], b[1], b[2]];
    c.bench_function("p3p", |bench| {
        bench.iter(|| black_box(p3p(black_box(&pts), black_box(&bearings))))
    });
    let g = chen_chang_scene(3, 50.0, 0.0, (10.0, 500.0), 2).unwrap();
    let gp = [g.object_points[0], g.object_points[1], g.object_points[2]];
    let o = [g.rays.origins[0], g.rays.origins[1], g.rays.origins[2]];
    let d = [
        g.rays.directions[0],
        g.rays.directions[1],
        g.rays.directions[2],
    ];
    c.bench_function("np3p", |bench| {
        bench.iter(|| black_box(np3p(black_box(&gp), (&o, &d))))
    });
}

fn bench_auto(c: &mut Criterion) {
    for n in [4, 10, 50, 200] {
        let s = wang_zhao_scene(n, 1.0, false, None, 10 + n as u64).unwrap();
        let bearings = s.bearings();
        let cam = s.camera;
        let obs = Some((&cam as &dyn CameraModel, s.pixels.as_slice()));
        let options = SolveOptions::default();
        c.bench_function(&format!("auto n={n}"), |bench| {
            bench.iter(|| {
                black_box(
                    solve_pnp(&s.object_points, &bearings, Method::Auto, &options, obs).unwrap(),
                )
            })
        });
    }
}

/// The generalized `auto` on Chen & Chang's protocol (W = 50 deg, S = 0.5 deg), as `speed.py`'s `bench_gpnp`.
fn bench_gpnp(c: &mut Criterion) {
    let s = chen_chang_scene(50, 50.0, 0.5, (10.0, 500.0), 900).unwrap();
    let options = GpnpOptions::default();
    c.bench_function("gpnp auto n=50", |bench| {
        bench.iter(|| {
            black_box(solve_gpnp(&s.object_points, &s.rays, GpnpMethod::Auto, &options).unwrap())
        })
    });
}

fn bench_refine(c: &mut Criterion) {
    for n in [10, 100, 1000] {
        let s = wang_zhao_scene(n, 1.0, false, None, 20 + n as u64).unwrap();
        let off = matrix_from_rvec(&(Vector3::new(1.0, -1.0, 0.5).normalize() * 1f64.to_radians()));
        let start = Pose::new(off * s.pose_true.rotation, s.pose_true.translation);
        let options = LmOptions::default();
        c.bench_function(&format!("lm n={n} from 1 deg off"), |bench| {
            bench.iter(|| {
                black_box(refine_reprojection(
                    &start,
                    &s.object_points,
                    &s.pixels,
                    &s.camera,
                    &options,
                ))
            })
        });
    }
}

fn bench_ransac(c: &mut Criterion) {
    let s = wang_zhao_scene(1000, 1.0, false, None, 30).unwrap();
    let mut rng = Rng::new(31);
    let pixels: Vec<Vector2<f64>> = s
        .pixels
        .iter()
        .map(|p| {
            if rng.uniform() < 0.5 {
                Vector2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0))
            } else {
                *p
            }
        })
        .collect();
    let bearings: Vec<Vector3<f64>> = pixels
        .iter()
        .map(|p| s.camera.unproject(p).unwrap())
        .collect();
    let options = RansacOptions {
        threshold: 3.5,
        ..RansacOptions::default()
    };
    let obs = Some((&s.camera as &dyn CameraModel, pixels.as_slice()));
    c.bench_function("ransac 1000 matches 50% outliers", |bench| {
        bench.iter(|| black_box(ransac_pnp(&s.object_points, &bearings, obs, &options).unwrap()))
    });
}

criterion_group!(
    benches,
    bench_minimal,
    bench_auto,
    bench_gpnp,
    bench_refine,
    bench_ransac
);
criterion_main!(benches);
