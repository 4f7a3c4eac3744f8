//! Lambda Twist P3P and IPPE: the minimal solver's solutions contain the true pose over many random problems (the
//! miss count over 10^6 problems is the `#[ignore]` test, `cargo test --release --test pnp_p3p_ippe -- --ignored`),
//! its time per call, near-degenerate triples, exactness through the public entry point on the shared simulator's
//! scenes, the planar ambiguity of IPPE, and validation of degenerate input.

use nalgebra::{Matrix3, Vector3};
use resect_core::estimate::{solve_pnp, solve_pnp_all, Method};
use resect_core::pnp::ippe::ippe;
use resect_core::pnp::p3p::{p3p, PoseSet};
use resect_core::pose::{rotation_angle, Pose};
use resect_core::rng::Rng;
use resect_core::sim;
use resect_core::{Error, ErrorKind};

mod common;
use common::{collinear_points, finds_truth, is_finite_pose, rotation_and_centre_error, unrefined};

/// Three points uniform in the box `|x|, |y| <= half_width`, `near <= z <= far` of the camera frame of `pose`:
/// their world coordinates and their unit bearings.
fn triple_in_front(
    rng: &mut Rng,
    pose: &Pose,
    half_width: f64,
    (near, far): (f64, f64),
) -> ([Vector3<f64>; 3], [Vector3<f64>; 3]) {
    let inv = pose.inverse();
    let cam: [Vector3<f64>; 3] = std::array::from_fn(|_| {
        Vector3::new(
            rng.uniform_in(-half_width, half_width),
            rng.uniform_in(-half_width, half_width),
            rng.uniform_in(near, far),
        )
    });
    let world = cam.map(|p| inv.transform(&p));
    let bearings = cam.map(|p| p.normalize());
    (world, bearings)
}

/// A random P3P problem: a random camera, three points uniform in a box in front of it.
fn random_triple(rng: &mut Rng) -> (Pose, [Vector3<f64>; 3], [Vector3<f64>; 3]) {
    let center = Vector3::new(
        rng.uniform_in(-10.0, 10.0),
        rng.uniform_in(-10.0, 10.0),
        rng.uniform_in(-10.0, 10.0),
    );
    let pose = Pose::from_center(rng.rotation(), center);
    let (world, bearings) = triple_in_front(rng, &pose, 2.0, (1.0, 6.0));
    (pose, world, bearings)
}

/// Rotation angle and centre error relative to the distance from the camera to the points' centroid.
fn triple_error(truth: &Pose, pose: &Pose, world: &[Vector3<f64>; 3]) -> f64 {
    let centroid = (world[0] + world[1] + world[2]) / 3.0;
    let depth = (truth.center() - centroid).norm();
    rotation_angle(&truth.rotation, &pose.rotation)
        .max((pose.center() - truth.center()).norm() / depth)
}

fn best_error(truth: &Pose, set: &PoseSet, world: &[Vector3<f64>; 3]) -> f64 {
    set.iter()
        .map(|p| triple_error(truth, p, world))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn p3p_contains_the_true_pose_over_100k_random_problems() {
    const TRIALS: usize = 100_000;
    let mut rng = Rng::new(20180908);
    let (mut misses, mut misses_1e5, mut empty) = (0usize, 0usize, 0usize);
    let mut worst = 0.0f64;
    let mut errors = Vec::with_capacity(TRIALS);
    let mut counts = [0usize; 5];
    for _ in 0..TRIALS {
        let (pose, world, bearings) = random_triple(&mut rng);
        let set = p3p(&world, &bearings);
        counts[set.len()] += 1;
        assert!(set.iter().all(is_finite_pose));
        if set.is_empty() {
            empty += 1;
        }
        let err = best_error(&pose, &set, &world);
        errors.push(err);
        if err > 1e-9 {
            misses += 1;
        }
        if err > 1e-5 {
            misses_1e5 += 1;
        }
        worst = worst.max(err);
    }
    errors.sort_by(f64::total_cmp);
    println!(
        "P3P over {TRIALS} problems: {misses} misses beyond 1e-9 ({misses_1e5} beyond 1e-5, {empty} empty), \
         median error {:.2e}, 99.99th percentile {:.2e}, largest {worst:.2e}; solution counts 0..4: {counts:?}",
        errors[TRIALS / 2],
        errors[TRIALS - TRIALS / 10_000],
    );
    assert!(
        errors[TRIALS / 2] < 1e-13,
        "median error {:e}",
        errors[TRIALS / 2]
    );
    assert!(
        misses * 10_000 <= TRIALS,
        "{misses} of {TRIALS} problems miss the true pose by more than 1e-9"
    );
    assert_eq!(misses_1e5, 0, "problems missed by more than 1e-5");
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
        let (world, bearings) = triple_in_front(&mut rng, &truth, 4.0, (2.0, 12.0));
        if !finds_truth(p3p(&world, &bearings).as_slice(), &truth) {
            misses += 1;
        }
    }
    misses
}

#[test]
fn p3p_finds_the_truth_on_random_problems() {
    let p = p3p_misses(20_000, 1);
    println!("misses: p3p {p} of 20000");
    assert_eq!(p, 0, "p3p missed the truth in {p} of 20000 problems");
}

#[test]
#[ignore = "10^6 random problems; run with --ignored"]
fn p3p_miss_rate_over_a_million_problems() {
    let p = p3p_misses(1_000_000, 3);
    println!("misses: p3p {p} of 1000000");
    assert!(p <= 10, "p3p missed the truth in {p} of 10^6 problems");
}

#[test]
fn p3p_median_time_per_call() {
    let mut rng = Rng::new(99);
    let problems: Vec<_> = (0..1000).map(|_| random_triple(&mut rng)).collect();
    let mut batch_times = Vec::new();
    let mut found = 0usize;
    for _ in 0..50 {
        let start = std::time::Instant::now();
        for (_, w, b) in &problems {
            found +=
                std::hint::black_box(p3p(std::hint::black_box(w), std::hint::black_box(b))).len();
        }
        batch_times.push(start.elapsed().as_secs_f64() / problems.len() as f64);
    }
    batch_times.sort_by(f64::total_cmp);
    println!(
        "P3P median time per call: {:.0} ns ({} solutions per call on average)",
        batch_times[batch_times.len() / 2] * 1e9,
        found as f64 / (50.0 * problems.len() as f64)
    );
    assert!(found > 0);
}

/// A genuine solution: a rotation that puts each point on its bearing to `tol` (sine of the angle).
fn is_genuine_solution(
    p: &Pose,
    world: &[Vector3<f64>; 3],
    bearings: &[Vector3<f64>; 3],
    tol: f64,
) -> bool {
    let orthonormal = (p.rotation.transpose() * p.rotation - Matrix3::identity()).norm() < 1e-12
        && (p.rotation.determinant() - 1.0).abs() < 1e-12;
    orthonormal
        && world.iter().zip(bearings).all(|(x, b)| {
            let c = p.transform(x);
            c.dot(b) > 0.0 && c.normalize().cross(&b.normalize()).norm() < tol
        })
}

#[test]
fn p3p_degenerate_triples_give_nothing_or_genuine_poses() {
    let mut rng = Rng::new(5);
    let mut returned = 0usize;
    for trial in 0..2000 {
        let pose = Pose::from_center(rng.rotation(), Vector3::new(0.0, 0.0, 0.0));
        let inv = pose.inverse();
        let a = Vector3::new(
            rng.uniform_in(-1.0, 1.0),
            rng.uniform_in(-1.0, 1.0),
            rng.uniform_in(3.0, 5.0),
        );
        let d = rng.unit_vector();
        let offset = 10f64.powf(-rng.uniform_in(3.0, 16.0)) * rng.unit_vector();
        let cam = [a, a + d, a + 0.37 * d + offset];
        let cam = if trial % 3 == 0 {
            [a, a + d, a + 0.37 * d]
        } else {
            cam
        };
        let world = cam.map(|p| inv.transform(&p));
        let bearings = cam.map(|p| p.normalize());
        let set = p3p(&world, &bearings);
        returned += set.len();
        for p in &set {
            assert!(is_finite_pose(p));
            assert!(
                // A triangle of relative thickness e determines the pose to about 1e-16 / e.
                is_genuine_solution(p, &world, &bearings, 1e-6 + 1e-12 / offset.norm()),
                "trial {trial}: offset {:e}, orthonormality {:e}, alignment {:?}",
                offset.norm(),
                (p.rotation.transpose() * p.rotation - Matrix3::identity()).norm(),
                world
                    .iter()
                    .zip(&bearings)
                    .map(|(x, b)| p.transform(x).normalize().cross(b).norm())
                    .collect::<Vec<_>>()
            );
        }
        if trial % 3 == 0 {
            assert!(
                set.is_empty(),
                "exactly collinear points gave {} poses",
                set.len()
            );
        }
    }
    println!("near-collinear triples: {returned} poses returned, all genuine");
    // Coincident bearings, coincident points, zero and non-finite bearings.
    let w = [
        Vector3::new(0.0, 0.0, 5.0),
        Vector3::new(1.0, 0.0, 5.0),
        Vector3::new(0.0, 1.0, 5.0),
    ];
    let b = w.map(|p| p.normalize());
    assert!(p3p(&w, &[b[0], b[0], b[2]]).is_empty());
    assert!(p3p(&[w[0], w[0], w[2]], &b).is_empty());
    assert!(p3p(&w, &[b[0], Vector3::zeros(), b[2]]).is_empty());
    assert!(p3p(&w, &[b[0], Vector3::new(f64::NAN, 0.0, 1.0), b[2]]).is_empty());
    assert!(p3p(&[w[0], w[1], Vector3::new(f64::INFINITY, 0.0, 0.0)], &b).is_empty());
    assert!(!p3p(&w, &b).is_empty());
}

/// Worst errors of `method` without refinement on noise-free simulator scenes: 200 random attitudes and, for each
/// attitude angle 0, 10, ..., 80 deg, two scenes per size; sizes cycle through 4..=15.
fn worst_sim_errors(method: Method, coplanar: bool) -> (f64, f64) {
    let mut seed = 7000 + 100 * coplanar as u64;
    let mut cases: Vec<(usize, Option<f64>)> = (0..200).map(|k| (4 + k % 12, None)).collect();
    for a in (0..=80).step_by(10) {
        for n in 4..=15 {
            cases.push((n, Some(a as f64)));
            cases.push((n, Some(a as f64)));
        }
    }
    let (mut worst_r, mut worst_c) = (0.0f64, 0.0f64);
    for (n, attitude) in cases {
        seed += 1;
        let s = sim::wang_zhao_scene(n, 0.0, coplanar, attitude, seed).unwrap();
        let sol = solve_pnp(&s.object_points, &s.bearings(), method, &unrefined(), None)
            .unwrap_or_else(|e| panic!("{method} coplanar={coplanar} n={n} {attitude:?}: {e}"));
        assert_eq!(sol.iterations, 0);
        let (er, ec) = rotation_and_centre_error(&s.pose_true, &sol.pose);
        // IPPE seen fronto-parallel along the ray to the centroid: the closed form's square root leaves about
        // 2e-8 after its polish (see pnp::ippe); everywhere else 1e-8 holds with a wide margin.
        let tol = if method == Method::Ippe && attitude == Some(0.0) {
            1e-7
        } else {
            1e-8
        };
        assert!(
            er < tol && ec < tol,
            "{method} coplanar={coplanar} n={n} attitude={attitude:?} seed={seed}: rotation {er:e}, centre {ec:e}"
        );
        worst_r = worst_r.max(er);
        worst_c = worst_c.max(ec);
    }
    (worst_r, worst_c)
}

#[test]
fn noise_free_scenes_are_solved_exactly_through_solve_pnp() {
    for (method, coplanar) in [
        (Method::P3p, false),
        (Method::P3p, true),
        (Method::Ippe, true),
    ] {
        let (er, ec) = worst_sim_errors(method, coplanar);
        println!(
            "{method} coplanar={coplanar}: worst rotation {er:.2e} rad, worst centre {ec:.2e}"
        );
    }
}

#[test]
fn p3p_with_three_points_returns_every_solution() {
    let mut rng = Rng::new(31);
    let mut multi = 0;
    for _ in 0..200 {
        let (pose, world, bearings) = random_triple(&mut rng);
        let direct = p3p(&world, &bearings);
        let all = solve_pnp_all(&world, &bearings, Method::P3p, &unrefined(), None).unwrap();
        assert_eq!(all.len(), direct.len());
        assert!(all
            .iter()
            .any(|s| triple_error(&pose, &s.pose, &world) < 1e-9));
        assert!(all.iter().all(|s| s.rms < 1e-7));
        multi += (all.len() > 1) as usize;
    }
    assert!(multi > 0, "no triple with several solutions");
}

#[test]
fn ippe_returns_both_poses_the_true_one_first() {
    for (attitude, seed) in [(4.0, 1u64), (8.0, 2), (70.0, 3), (80.0, 4)] {
        let s = sim::wang_zhao_scene(10, 0.0, true, Some(attitude), seed).unwrap();
        let bearings = s.bearings();
        let raw = ippe(&s.object_points, &bearings);
        assert_eq!(raw.len(), 2, "attitude {attitude}");
        let all = solve_pnp_all(
            &s.object_points,
            &bearings,
            Method::Ippe,
            &unrefined(),
            None,
        )
        .unwrap();
        assert_eq!(
            all.len(),
            2,
            "attitude {attitude}: both poses of the ambiguity"
        );
        let (er, ec) = rotation_and_centre_error(&s.pose_true, &all[0].pose);
        assert!(er < 1e-9 && ec < 1e-9, "attitude {attitude}: {er:e} {ec:e}");
        assert!(all[0].cost < all[1].cost);
        let flip = rotation_angle(&all[0].pose.rotation, &all[1].pose.rotation);
        println!(
            "IPPE attitude {attitude} deg: second pose {:.2} deg away, rms {:.2e} vs {:.2e}",
            flip.to_degrees(),
            all[0].rms,
            all[1].rms
        );
        assert!(flip > 1e-3);
    }
}

#[test]
fn degenerate_input_gives_clean_errors() {
    let line: Vec<Vector3<f64>> = collinear_points();
    let pose = Pose::from_center(Matrix3::identity(), Vector3::new(0.5, 0.5, -10.0));
    let b: Vec<_> = line.iter().map(|x| pose.transform(x).normalize()).collect();
    for method in [Method::P3p, Method::Ippe] {
        let err = solve_pnp(&line, &b, method, &unrefined(), None).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Degenerate, "{method}: {err}");
        let err = solve_pnp(&line[..3], &b[..3], method, &unrefined(), None).unwrap_err();
        assert!(
            matches!(err.kind(), ErrorKind::Degenerate | ErrorKind::Input),
            "{method}: {err}"
        );
        let err = solve_pnp(&line[..2], &b[..2], method, &unrefined(), None).unwrap_err();
        assert!(matches!(err, Error::TooFewPoints { .. }), "{method}: {err}");
    }
    // IPPE on non-coplanar points.
    let s = sim::wang_zhao_scene(8, 0.0, false, None, 3).unwrap();
    let err = solve_pnp(
        &s.object_points,
        &s.bearings(),
        Method::Ippe,
        &unrefined(),
        None,
    )
    .unwrap_err();
    assert!(
        err.kind() == ErrorKind::Degenerate && {
            let m = err.to_string();
            m.contains("coplanar")
        },
        "{err}"
    );
    // Three coplanar points are too few for IPPE.
    let s = sim::wang_zhao_scene(6, 0.0, true, None, 4).unwrap();
    let err = solve_pnp(
        &s.object_points[..3],
        &s.bearings()[..3],
        Method::Ippe,
        &unrefined(),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(err, Error::TooFewPoints { required: 4, .. }),
        "{err}"
    );
    // Zero and non-finite bearings.
    let mut bad = s.bearings();
    bad[1] = Vector3::zeros();
    for method in [Method::P3p, Method::Ippe] {
        let err = solve_pnp(&s.object_points, &bad, method, &unrefined(), None).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Input);
    }
    bad[1] = Vector3::new(f64::NAN, 0.0, 1.0);
    let err = solve_pnp(&s.object_points, &bad, Method::P3p, &unrefined(), None).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
}

#[test]
fn points_behind_the_camera_are_handled() {
    // Bearings are directions: a scene entirely behind the image plane is still solved exactly by both methods.
    let mut rng = Rng::new(17);
    for coplanar in [true, false] {
        let pose = Pose::from_center(rng.rotation(), Vector3::new(0.3, -0.2, 0.1));
        let inv = pose.inverse();
        let cam: Vec<Vector3<f64>> = (0..8)
            .map(|_| {
                let z = if coplanar {
                    0.0
                } else {
                    rng.uniform_in(-0.5, 0.5)
                };
                Vector3::new(
                    rng.uniform_in(-1.0, 1.0),
                    rng.uniform_in(-1.0, 1.0),
                    z - 5.0,
                )
            })
            .collect();
        let world: Vec<_> = cam.iter().map(|p| inv.transform(p)).collect();
        let bearings: Vec<_> = cam.iter().map(|p| p.normalize()).collect();
        let methods: &[Method] = if coplanar {
            &[Method::P3p, Method::Ippe]
        } else {
            &[Method::P3p]
        };
        for &method in methods {
            let sol = solve_pnp(&world, &bearings, method, &unrefined(), None).unwrap();
            assert!(
                rotation_angle(&sol.pose.rotation, &pose.rotation) < 1e-9,
                "{method}"
            );
        }
        // Bearings that no pose satisfies (a point seen in the opposite direction): a finite pose or an error,
        // never a panic or NaN.
        let mut flipped = bearings.clone();
        flipped[2] = -flipped[2];
        for &method in methods {
            match solve_pnp(&world, &flipped, method, &unrefined(), None) {
                Ok(sol) => assert!(is_finite_pose(&sol.pose) && sol.cost.is_finite()),
                Err(e) => assert_eq!(e.kind(), ErrorKind::NoSolution, "{e}"),
            }
            match solve_pnp(&world[..3], &flipped[..3], Method::P3p, &unrefined(), None) {
                Ok(sol) => assert!(is_finite_pose(&sol.pose)),
                Err(e) => assert_eq!(e.kind(), ErrorKind::NoSolution, "{e}"),
            }
        }
    }
}
