//! NP3P (Chen & Chang 2004, Section 3) on random noise-free simulator triples: the true pose among the solutions,
//! at most eight of them, and the miss count (over 10^6 triples in the `#[ignore]` test, `cargo test --release
//! --test gpnp_np3p -- --ignored`). Its special cases are tested in `gpnp_special_cases.rs`.

use nalgebra::Vector3;
use resect_core::gpnp::np3p::{np3p, np3p_reporting};
use resect_core::gpnp::special_cases::Geometry3;
use resect_core::pose::Pose;
use resect_core::sim::{chen_chang_scene, GeneralizedScene};

mod common;
use common::{best_rotation_or_translation_error, finds_truth};

type V3 = Vector3<f64>;

/// The first three points of a scene with their rays' origins and directions.
fn first_triple(s: &GeneralizedScene) -> ([V3; 3], [V3; 3], [V3; 3]) {
    let pts = [s.object_points[0], s.object_points[1], s.object_points[2]];
    let o = [s.rays.origins[0], s.rays.origins[1], s.rays.origins[2]];
    let d = [
        s.rays.directions[0],
        s.rays.directions[1],
        s.rays.directions[2],
    ];
    (pts, o, d)
}

/// The condition number of the side equations in the ray parameters at the true solution (normalized frame),
/// the sensitivity of the solution to rounding in the data.
fn condition(truth: &Pose, p: &[V3; 3], c: &[V3; 3], v: &[V3; 3]) -> f64 {
    let q: Vec<V3> = p.iter().map(|x| truth.transform(x)).collect();
    let scale = (p[0] - p[1])
        .norm()
        .max((p[0] - p[2]).norm())
        .max((p[1] - p[2]).norm());
    let mut j = nalgebra::Matrix3::zeros();
    for (k, &(a, b)) in [(0usize, 1usize), (0, 2), (1, 2)].iter().enumerate() {
        let d = (q[a] - q[b]) / scale;
        j[(k, a)] = 2.0 * d.dot(&v[a]);
        j[(k, b)] = -2.0 * d.dot(&v[b]);
    }
    let _ = c;
    let sv = j.singular_values();
    sv.max() / sv.min()
}

#[test]
fn np3p_recovers_the_true_pose_of_random_triples() {
    let (mut solved, mut singular, mut most, mut worst) = (0, 0, 0usize, 0.0f64);
    let mut histogram = [0usize; 9];
    let mut failures = Vec::new();
    for seed in 0..2000u64 {
        let w = 20.0 + 120.0 * (seed % 7) as f64 / 6.0;
        let s = chen_chang_scene(3, w, 0.0, (10.0, 500.0), seed).unwrap();
        let (pts, o, d) = first_triple(&s);
        let (poses, geometry) = np3p_reporting(&pts, (&o, &d));
        if matches!(
            geometry,
            Geometry3::CollinearPoints | Geometry3::Orthographic
        ) {
            singular += 1;
            continue;
        }
        most = most.max(poses.len());
        histogram[poses.len().min(8)] += 1;
        let e = best_rotation_or_translation_error(&s.pose_true, &poses);
        if e <= 1e-8 {
            solved += 1;
            worst = worst.max(e);
        } else {
            failures.push((seed, e, poses.len(), condition(&s.pose_true, &pts, &o, &d)));
        }
    }
    println!(
        "np3p: {solved} of {} non-singular triples solved to 1e-8 (worst {worst:.2e}), {singular} singular, \
         at most {most} real solutions; solutions histogram {histogram:?}",
        2000 - singular
    );
    assert!(
        failures.is_empty(),
        "failures (seed, error, count): {failures:?}"
    );
    assert!(most <= 8);
}

/// NP3P misses over `count` scenes of Chen & Chang's protocol, noise-free.
fn np3p_misses(count: u64, seed: u64) -> u64 {
    let mut misses = 0;
    for k in 0..count {
        let s = chen_chang_scene(3, 50.0, 0.0, (10.0, 500.0), seed + k).unwrap();
        let (pts, o, d) = first_triple(&s);
        if !finds_truth(&np3p(&pts, (&o, &d)), &s.pose_true) {
            misses += 1;
        }
    }
    misses
}

#[test]
fn np3p_finds_the_truth_on_random_problems() {
    let g = np3p_misses(5_000, 2);
    println!("misses: np3p {g} of 5000");
    assert_eq!(g, 0, "np3p missed the truth in {g} of 5000 problems");
}

#[test]
#[ignore = "10^6 simulator triples; run with --ignored"]
fn np3p_miss_rate_over_a_million_problems() {
    let g = np3p_misses(1_000_000, 4);
    println!("misses: np3p {g} of 1000000");
    assert!(g <= 10, "np3p missed the truth in {g} of 10^6 problems");
}
