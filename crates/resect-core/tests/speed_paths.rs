//! The fast paths: `auto`'s fast answer is the lowest minimum the full multi-start finds and exact on noise-free
//! data; P3P and NP3P find the ground truth on random noise-free problems (the miss count over 10^6 problems is
//! the `#[ignore]` test, `cargo test --release --test speed_paths -- --ignored`).

use nalgebra::Vector3;
use resect_core::camera::CameraModel;
use resect_core::gpnp::np3p::np3p;
use resect_core::pnp::p3p::p3p;
use resect_core::pnp::{solve_pnp, Method, SolveOptions, Stat};
use resect_core::pose::{rotation_angle, Pose};
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::rng::Rng;
use resect_core::sim::{chen_chang_scene, wang_zhao_scene};

fn path(stats: &[(&'static str, Stat)]) -> String {
    match stats.iter().find(|(k, _)| *k == "path") {
        Some((_, Stat::Text(t))) => t.clone(),
        other => panic!("no path in the stats: {other:?}"),
    }
}

#[test]
fn the_fast_answer_is_the_lowest_minimum_of_the_full_search() {
    let options = SolveOptions::default();
    let mut fast = 0;
    for k in 0..200u64 {
        let n = 4 + (k % 17) as usize;
        let s = wang_zhao_scene(n, 1.0, false, None, 40_000 + k).unwrap();
        let bearings = s.bearings();
        let cam = s.camera;
        let obs = Some((&cam as &dyn CameraModel, s.pixels.as_slice()));
        let sol = solve_pnp(&s.object_points, &bearings, Method::Auto, &options, obs).unwrap();
        if path(&sol.stats) != "fast" {
            continue;
        }
        fast += 1;
        let in_front = |p: &Pose| s.object_points.iter().all(|x| p.transform(x).z > 0.0);
        let full_best = Method::Auto
            .solve(&s.object_points, &bearings)
            .iter()
            .map(|start| {
                refine_reprojection(
                    start,
                    &s.object_points,
                    &s.pixels,
                    &cam,
                    &LmOptions::default(),
                )
            })
            .filter(|r| in_front(&r.pose))
            .map(|r| r.cost)
            .fold(f64::INFINITY, f64::min);
        assert!(
            sol.cost <= full_best * (1.0 + 1e-6) + 1e-12,
            "scene {k} (n = {n}): fast cost {} above the full search's {full_best}",
            sol.cost
        );
    }
    // sigma 1 px and the default noise level of 1 px: most scenes take the fast path
    assert!(fast >= 150, "only {fast} of 200 scenes took the fast path");
}

#[test]
fn the_fast_path_is_exact_on_noise_free_data() {
    for (k, n) in [4usize, 5, 6, 10, 50, 200].into_iter().enumerate() {
        let s = wang_zhao_scene(n, 0.0, false, None, 41_000 + k as u64).unwrap();
        let cam = s.camera;
        let obs = Some((&cam as &dyn CameraModel, s.pixels.as_slice()));
        let sol = solve_pnp(
            &s.object_points,
            &s.bearings(),
            Method::Auto,
            &SolveOptions::default(),
            obs,
        )
        .unwrap();
        assert_eq!(path(&sol.stats), "fast", "n = {n}");
        let rot = rotation_angle(&sol.pose.rotation, &s.pose_true.rotation);
        let centre =
            (sol.pose.center() - s.pose_true.center()).norm() / s.pose_true.center().norm();
        assert!(
            rot < 1e-9 && centre < 1e-9,
            "n = {n}: {rot:e} rad, {centre:e}"
        );
    }
}

/// Whether one of `poses` is the truth to 1e-6 (rotation angle, and centre relative to its distance).
fn found(poses: &[Pose], truth: &Pose) -> bool {
    let scale = truth.center().norm().max(1.0);
    poses.iter().any(|p| {
        rotation_angle(&p.rotation, &truth.rotation) < 1e-6
            && (p.center() - truth.center()).norm() < 1e-6 * scale
    })
}

/// P3P misses over `count` random problems: a random rotation, points uniform in a box 2 to 12 units in front of
/// the camera.
fn p3p_misses(count: u64, seed: u64) -> u64 {
    let mut rng = Rng::new(seed);
    let mut misses = 0;
    for _ in 0..count {
        let truth = Pose::new(
            rng.rotation(),
            Vector3::new(rng.normal(), rng.normal(), rng.normal()),
        );
        let inverse = truth.inverse();
        let camera_points: [Vector3<f64>; 3] = std::array::from_fn(|_| {
            Vector3::new(
                rng.uniform_in(-4.0, 4.0),
                rng.uniform_in(-4.0, 4.0),
                rng.uniform_in(2.0, 12.0),
            )
        });
        let world = camera_points.map(|c| inverse.transform(&c));
        let bearings = camera_points.map(|c| c.normalize());
        if !found(p3p(&world, &bearings).as_slice(), &truth) {
            misses += 1;
        }
    }
    misses
}

/// NP3P misses over `count` scenes of Chen & Chang's protocol, noise-free.
fn np3p_misses(count: u64, seed: u64) -> u64 {
    let mut misses = 0;
    for k in 0..count {
        let s = chen_chang_scene(3, 50.0, 0.0, (10.0, 500.0), seed + k).unwrap();
        let pts = [s.object_points[0], s.object_points[1], s.object_points[2]];
        let o = [s.rays.origins[0], s.rays.origins[1], s.rays.origins[2]];
        let d = [
            s.rays.directions[0],
            s.rays.directions[1],
            s.rays.directions[2],
        ];
        if !found(&np3p(&pts, (&o, &d)), &s.pose_true) {
            misses += 1;
        }
    }
    misses
}

#[test]
fn p3p_and_np3p_find_the_truth_on_random_problems() {
    let p = p3p_misses(20_000, 1);
    let g = np3p_misses(5_000, 2);
    println!("misses: p3p {p} of 20000, np3p {g} of 5000");
    assert_eq!(p, 0, "p3p missed the truth in {p} of 20000 problems");
    assert_eq!(g, 0, "np3p missed the truth in {g} of 5000 problems");
}

#[test]
#[ignore = "10^6 problems each, about a minute in release; run with --ignored"]
fn p3p_and_np3p_miss_rates_over_a_million_problems() {
    let p = p3p_misses(1_000_000, 3);
    let g = np3p_misses(1_000_000, 4);
    println!("misses: p3p {p} of 1000000, np3p {g} of 1000000");
    assert!(p <= 10, "p3p missed the truth in {p} of 10^6 problems");
    assert!(g <= 10, "np3p missed the truth in {g} of 10^6 problems");
}
