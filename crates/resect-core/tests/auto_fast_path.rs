//! The fast path of `auto`, central and generalized: its answer is the lowest minimum the full multi-start finds,
//! it is taken and exact on noise-free data, and the generalized one reports the precision of its residuals.

use nalgebra::Vector3;
use resect_core::camera::{CameraModel, Rays};
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::pose::{rotation_angle, Pose};
use resect_core::refine::rays::AngularRays;
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::report::Stat;
use resect_core::rng::Rng;
use resect_core::sim::{chen_chang_scene, wang_zhao_scene};

mod common;
use common::stat;

/// The path `auto` took (`fast` or `full`), from a solution's stats.
fn path(stats: &[(&'static str, Stat)]) -> String {
    match stat(stats, "path") {
        Some(Stat::Text(t)) => t,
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
    let sizes = [4usize, 5, 6, 10, 50, 200];
    for (k, (n, coplanar)) in sizes
        .iter()
        .flat_map(|&n| [(n, false), (n, true)])
        .enumerate()
    {
        let s = wang_zhao_scene(n, 0.0, coplanar, None, 41_000 + k as u64).unwrap();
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
        assert_eq!(path(&sol.stats), "fast", "n = {n}, coplanar {coplanar}");
        let rot = rotation_angle(&sol.pose.rotation, &s.pose_true.rotation);
        let centre =
            (sol.pose.center() - s.pose_true.center()).norm() / s.pose_true.center().norm();
        assert!(
            rot < 1e-9 && centre < 1e-9,
            "n = {n}, coplanar {coplanar}: {rot:e} rad, {centre:e}"
        );
    }
}

/// A rig of `cameras` central cameras on a circle of radius 0.3 looking outward (field of view about 60 deg),
/// `n` points 2 to 20 units in front of them, a random pose, direction noise `sigma` (radians per component).
fn rig_scene(cameras: usize, n: usize, sigma: f64, seed: u64) -> (Vec<Vector3<f64>>, Rays, Pose) {
    let mut rng = Rng::new(seed);
    let truth = Pose::new(
        rng.rotation(),
        Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 5.0,
    );
    let inverse = truth.inverse();
    let (mut points, mut origins, mut directions) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let a = std::f64::consts::TAU * (i % cameras) as f64 / cameras as f64;
        let (c, forward) = (
            Vector3::new(a.cos(), a.sin(), 0.0) * 0.3,
            Vector3::new(a.cos(), a.sin(), 0.0),
        );
        let side = Vector3::z().cross(&forward);
        let v = (forward
            + side * rng.uniform_in(-0.55, 0.55)
            + Vector3::z() * rng.uniform_in(-0.4, 0.4))
        .normalize();
        let x = c + v * rng.uniform_in(2.0, 20.0);
        let (u1, u2) = resect_core::geometry::tangent::tangent_basis(&v);
        let noisy = v + (u1 * rng.normal() + u2 * rng.normal()) * sigma;
        points.push(inverse.transform(&x));
        origins.push(c);
        directions.push(noisy);
    }
    (points, Rays::new(origins, directions).unwrap(), truth)
}

/// The generalized `auto`'s best solution and its path.
fn gpnp_auto(points: &[Vector3<f64>], rays: &Rays, options: &GpnpOptions) -> (Pose, String) {
    let sol = solve_gpnp(points, rays, GpnpMethod::Auto, options).unwrap();
    (sol[0].pose, path(&sol[0].stats))
}

#[test]
fn the_generalized_fast_answer_is_the_lowest_minimum_of_the_full_search() {
    // A sigma far below any residual makes the fast path's test fail: the full search alone.
    let full = GpnpOptions {
        noise_sigma: Some(1e-100),
        ..GpnpOptions::default()
    };
    let (mut fast, mut total) = (0, 0);
    let mut check = |points: &[Vector3<f64>], rays: &Rays, label: &str| {
        let (pose, p) = gpnp_auto(points, rays, &GpnpOptions::default());
        total += 1;
        if p != "fast" {
            return;
        }
        fast += 1;
        let (reference, q) = gpnp_auto(points, rays, &full);
        assert_eq!(q, "full");
        let objective = AngularRays::new(points, rays);
        let (cost, best) = (objective.cost(&pose), objective.cost(&reference));
        assert!(
            cost <= best * (1.0 + 1e-6) + 1e-20,
            "{label}: fast cost {cost:e} above the full search's {best:e}"
        );
    };
    for k in 0..120u64 {
        let n = 4 + (k % 17) as usize;
        let (w, s) = (
            [50.0, 140.0][(k % 2) as usize],
            [0.5, 1.0, 2.0][(k % 3) as usize],
        );
        let g = chen_chang_scene(n, w, s, (10.0, 500.0), 60_000 + k).unwrap();
        check(
            &g.object_points,
            &g.rays,
            &format!("chen-chang {k} n={n} W={w} S={s}"),
        );
        let (points, rays, _) = rig_scene(1 + (k % 4) as usize, n + 2, 2e-3, 61_000 + k);
        check(&points, &rays, &format!("rig {k} n={}", n + 2));
    }
    println!("{fast} of {total} scenes took the fast path");
    // Noise within the default sigma in most scenes: most take the fast path.
    assert!(
        fast * 10 >= total * 7,
        "only {fast} of {total} scenes took the fast path"
    );
}

#[test]
fn the_generalized_fast_path_is_exact_on_noise_free_data() {
    for (k, n) in [4usize, 5, 6, 10, 50, 200].into_iter().enumerate() {
        let s = chen_chang_scene(n, 50.0, 0.0, (10.0, 500.0), 62_000 + k as u64).unwrap();
        let (pose, p) = gpnp_auto(&s.object_points, &s.rays, &GpnpOptions::default());
        assert_eq!(p, "fast", "n = {n}");
        let rot = rotation_angle(&pose.rotation, &s.pose_true.rotation);
        let centre = (pose.center() - s.pose_true.center()).norm() / s.pose_true.center().norm();
        assert!(
            rot < 1e-9 && centre < 1e-9,
            "n = {n}: {rot:e} rad, {centre:e}"
        );
        let (points, rays, truth) = rig_scene(3, n.max(6), 0.0, 63_000 + k as u64);
        let (pose, p) = gpnp_auto(&points, &rays, &GpnpOptions::default());
        assert_eq!(p, "fast", "rig, n = {n}");
        assert!(
            rotation_angle(&pose.rotation, &truth.rotation) < 1e-9,
            "rig, n = {n}"
        );
    }
}

#[test]
fn the_generalized_fast_path_reports_the_precision_of_its_residuals() {
    let s = chen_chang_scene(30, 50.0, 0.5, (10.0, 500.0), 64_000).unwrap();
    for sigma in [None, Some(4e-3)] {
        let options = GpnpOptions {
            noise_sigma: sigma,
            ..GpnpOptions::default()
        };
        let sol = &solve_gpnp(&s.object_points, &s.rays, GpnpMethod::Auto, &options).unwrap()[0];
        assert_eq!(path(&sol.stats), "fast");
        let n = s.object_points.len();
        let expected = resect_core::estimate::precision::precision_of_residuals(
            (0..n).map(|i| {
                resect_core::refine::rays::angular_residual(&sol.pose, &s.object_points, &s.rays, i)
            }),
            sigma,
        )
        .unwrap();
        let got = sol.precision.unwrap();
        let (a, b) = (got.covariance(&sol.pose), expected.covariance(&sol.pose));
        assert!(
            (a - b).norm() <= 1e-6 * b.norm(),
            "covariance {a} against {b}"
        );
        assert_eq!(got.source, expected.source);
        assert!((got.sigma - expected.sigma).abs() <= 1e-9 * expected.sigma);
    }
}

#[test]
fn the_fast_path_answers_what_the_full_search_answers() {
    // the crane protocol's small scenes, where second minima live: the fast path's pose is the full search's
    // minimum and its ambiguity verdict is the full search's
    let full = SolveOptions {
        fast_path: false,
        ..SolveOptions::default()
    };
    let mut fast = [0usize; 2];
    for (n, coplanar) in [
        (4, false),
        (5, false),
        (6, false),
        (4, true),
        (5, true),
        (8, true),
    ] {
        for sigma in [0.5, 3.0] {
            for k in 0..150u64 {
                let seed = 7_000_000 * n as u64 + k + if coplanar { 1_000 } else { 0 };
                let s = wang_zhao_scene(n, sigma, coplanar, None, seed).unwrap();
                let bearings = s.bearings();
                let obs = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
                let with = |o: &SolveOptions| SolveOptions {
                    noise_sigma: Some(sigma),
                    ..*o
                };
                let auto = solve_pnp(
                    &s.object_points,
                    &bearings,
                    Method::Auto,
                    &with(&SolveOptions::default()),
                    obs,
                );
                let searched =
                    solve_pnp(&s.object_points, &bearings, Method::Auto, &with(&full), obs);
                let (auto, searched) = (auto.unwrap(), searched.unwrap());
                assert_eq!(path(&searched.stats), "full");
                fast[usize::from(coplanar)] += usize::from(path(&auto.stats) == "fast");
                let angle = rotation_angle(&auto.pose.rotation, &searched.pose.rotation);
                let shift = (auto.pose.translation - searched.pose.translation).norm()
                    / searched.pose.translation.norm();
                // 1e-9 in all but the worst-conditioned scenes, where the rounding of the gradient leaves 1e-8
                assert!(
                    angle < 1e-8 && shift < 1e-8,
                    "n {n} coplanar {coplanar} sigma {sigma} scene {k}: {angle} rad, {shift} from the full search's pose"
                );
                assert_eq!(
                    auto.ambiguous, searched.ambiguous,
                    "n {n} coplanar {coplanar} sigma {sigma} scene {k}"
                );
            }
        }
    }
    // the test judges the fast path only where it is taken: most of the non-coplanar and coplanar scenes
    assert!(
        fast[0] > 450 && fast[1] > 450,
        "fast answers {fast:?} of 900 each"
    );
}
