//! Ansar-Daniilidis and SQPnP through the public entry point: exactness on noise-free scenes over sizes and
//! attitudes, SQPnP's global optimality on its own objective, bad-pose rates under the crane paper's noise, and
//! degenerate input.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use resect_core::camera::CameraModel;
use resect_core::estimate::{solve_pnp, solve_pnp_all, Method, SolveOptions};
use resect_core::metrics::attitude_error_deg;
use resect_core::pnp::sqpnp::object_space_cost;
use resect_core::pose::{matrix_from_rvec, Pose};
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::sim::{self, CentralScene};
use resect_core::ErrorKind;

mod common;
use common::{collinear_points, is_finite_pose, rotation_and_centre_error, unrefined};

fn scene(n: usize, noise_px: f64, planar: bool, attitude: Option<f64>, seed: u64) -> CentralScene {
    sim::wang_zhao_scene(n, noise_px, planar, attitude, seed).unwrap()
}

/// Attitudes of the exactness sweep: random, then 0..80 deg in steps of 10.
const ATTITUDES: [Option<f64>; 10] = [
    None,
    Some(0.0),
    Some(10.0),
    Some(20.0),
    Some(30.0),
    Some(40.0),
    Some(50.0),
    Some(60.0),
    Some(70.0),
    Some(80.0),
];

#[test]
fn noise_free_scenes_are_solved_exactly_without_refinement() {
    for method in [Method::Ansar, Method::Sqpnp] {
        for planar in [false, true] {
            let (mut worst_r, mut worst_c) = (0.0f64, 0.0f64);
            for k in 0..200u64 {
                let n = 4 + (k as usize) % 12;
                let attitude = ATTITUDES[(k as usize / 12) % ATTITUDES.len()];
                let s = scene(n, 0.0, planar, attitude, 50_000 + k + 1000 * planar as u64);
                let sol = solve_pnp(&s.object_points, &s.bearings(), method, &unrefined(), None)
                    .unwrap_or_else(|e| panic!("{method} planar={planar} n={n} k={k}: {e}"));
                let (er, ec) = rotation_and_centre_error(&s.pose_true, &sol.pose);
                assert!(
                    er < 1e-8 && ec < 1e-8,
                    "{method} planar={planar} n={n} attitude={attitude:?} k={k}: rotation {er:e} rad, centre {ec:e}"
                );
                worst_r = worst_r.max(er);
                worst_c = worst_c.max(ec);
            }
            println!(
                "{method} planar={planar}: worst rotation {worst_r:.2e} rad, worst centre {worst_c:.2e}"
            );
        }
    }
}

#[test]
fn large_point_sets_are_subsampled_by_ansar_and_still_exact() {
    for planar in [false, true] {
        for n in [20, 60] {
            let s = scene(n, 0.0, planar, None, 7 + n as u64);
            let sol = solve_pnp(
                &s.object_points,
                &s.bearings(),
                Method::Ansar,
                &unrefined(),
                None,
            )
            .unwrap();
            let (er, ec) = rotation_and_centre_error(&s.pose_true, &sol.pose);
            assert!(
                er < 1e-8 && ec < 1e-8,
                "planar={planar} n={n}: {er:e} {ec:e}"
            );
        }
    }
}

/// A local minimum of the object-space error from `start` by damped Gauss-Newton on `(rotation vector, t)`:
/// residual `Q_i (R X_i + t)`, Jacobian `Q_i [-[R X_i]_x, I]` for the update `R <- exp(w) R`.
fn object_space_local_minimum(
    start: &Pose,
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
) -> Pose {
    let projectors: Vec<Matrix3<f64>> = bearings
        .iter()
        .map(|b| {
            let b = b.normalize();
            Matrix3::identity() - b * b.transpose()
        })
        .collect();
    let mut pose = *start;
    let mut cost = object_space_cost(&pose, points, bearings);
    let mut damping = 1e-6;
    for _ in 0..200 {
        let mut jtj = Matrix6::zeros();
        let mut jtr = Vector6::zeros();
        for (x, q) in points.iter().zip(&projectors) {
            let p = pose.transform(x);
            let r = q * p;
            let mut j = nalgebra::Matrix3x6::zeros();
            j.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(q * -p.cross_matrix()));
            j.fixed_view_mut::<3, 3>(0, 3).copy_from(q);
            jtj += j.transpose() * j;
            jtr += j.transpose() * r;
        }
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj;
            for d in 0..6 {
                a[(d, d)] *= 1.0 + damping;
            }
            let Some(step) = a.cholesky().map(|c| -c.solve(&jtr)) else {
                damping *= 10.0;
                continue;
            };
            let w = Vector3::new(step[0], step[1], step[2]);
            let dt = Vector3::new(step[3], step[4], step[5]);
            let candidate = Pose::new(
                matrix_from_rvec(&w) * pose.rotation,
                matrix_from_rvec(&w) * pose.translation + dt,
            );
            // With R <- exp(w) R, R X + t -> exp(w) (R X + t) + dt to first order in the camera frame.
            let c = object_space_cost(&candidate, points, bearings);
            if c <= cost {
                let done = cost - c <= 1e-15 * cost;
                pose = candidate;
                cost = c;
                damping = (damping * 0.3).max(1e-12);
                improved = !done;
                break;
            }
            damping *= 10.0;
        }
        if !improved {
            break;
        }
    }
    pose
}

#[test]
fn sqpnp_is_globally_optimal_on_its_objective() {
    let mut first_not_least = 0;
    let mut worst_gap = f64::NEG_INFINITY;
    for k in 0..200u64 {
        let planar = k % 2 == 1;
        let s = scene(6, 3.0, planar, None, 90_000 + k);
        let bearings = s.bearings();
        let lm = refine_reprojection(
            &s.pose_true,
            &s.object_points,
            &s.pixels,
            &s.camera as &dyn CameraModel,
            &LmOptions::default(),
        );
        let reference = object_space_local_minimum(&lm.pose, &s.object_points, &bearings);
        let reference_cost = object_space_cost(&reference, &s.object_points, &bearings);
        assert!(
            reference_cost
                <= object_space_cost(&lm.pose, &s.object_points, &bearings) * (1.0 + 1e-12)
        );
        let sols = solve_pnp_all(
            &s.object_points,
            &bearings,
            Method::Sqpnp,
            &unrefined(),
            None,
        )
        .unwrap_or_else(|e| panic!("k={k}: {e}"));
        let costs: Vec<f64> = sols
            .iter()
            .map(|sol| object_space_cost(&sol.pose, &s.object_points, &bearings))
            .collect();
        let least = costs.iter().copied().fold(f64::INFINITY, f64::min);
        if costs[0] > least {
            first_not_least += 1;
        }
        let gap = (least - reference_cost) / reference_cost;
        worst_gap = worst_gap.max(gap);
        assert!(
            least <= reference_cost * (1.0 + 1e-9),
            "k={k} planar={planar}: SQPnP {least:e} > truth-started minimum {reference_cost:e}"
        );
    }
    println!(
        "sqpnp: worst relative gap to the truth-started minimum {worst_gap:.2e}; least object-space error not \
         first (solve_pnp ranks by angular error) in {first_not_least}/200"
    );
}

/// Bad-pose rates of the unrefined solvers at n = 4, sigma = 3 px, for the record. The bounds only catch a broken
/// solver: Ansar-Daniilidis is known to be noise sensitive with few points (its relinearized system squares the
/// noise), SQPnP is globally optimal on the object-space error.
#[test]
fn noisy_four_point_bad_pose_rates() {
    let mut failures = Vec::new();
    for (method, bounds) in [(Method::Ansar, [0.45, 0.75]), (Method::Sqpnp, [0.08, 0.2])] {
        for (planar, bound) in [(false, bounds[0]), (true, bounds[1])] {
            let (mut bad, mut failed, mut bad_refined) = (0, 0, 0);
            let trials = 300;
            for k in 0..trials as u64 {
                let s = scene(4, 3.0, planar, None, 70_000 + k);
                let bearings = s.bearings();
                match solve_pnp(&s.object_points, &bearings, method, &unrefined(), None) {
                    Ok(sol) => {
                        if attitude_error_deg(&s.pose_true.rotation, &sol.pose.rotation) >= 10.0 {
                            bad += 1;
                        }
                    }
                    Err(_) => failed += 1,
                }
                let refined = solve_pnp(
                    &s.object_points,
                    &bearings,
                    method,
                    &SolveOptions::default(),
                    Some((&s.camera as &dyn CameraModel, &s.pixels)),
                );
                if refined.is_ok_and(|sol| {
                    attitude_error_deg(&s.pose_true.rotation, &sol.pose.rotation) >= 10.0
                }) {
                    bad_refined += 1;
                }
            }
            let rate = bad as f64 / trials as f64;
            println!(
                "{method} planar={planar} n=4 sigma=3px: bad poses (e_att >= 10 deg) {:.1}% unrefined, {:.1}% \
                 refined (LM on pixels); no pose {failed}/{trials}",
                100.0 * rate,
                100.0 * bad_refined as f64 / trials as f64
            );
            if failed > 0 || rate >= bound {
                failures.push(format!(
                    "{method} planar={planar}: {bad}/{trials} bad, {failed} without a pose (bound {bound})"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn degenerate_input_gives_clean_errors() {
    for method in [Method::Ansar, Method::Sqpnp] {
        // Collinear points.
        let line: Vec<Vector3<f64>> = collinear_points();
        let bearings: Vec<Vector3<f64>> = line
            .iter()
            .map(|x| (x + Vector3::new(0.0, 0.0, 5.0)).normalize())
            .collect();
        let err = solve_pnp(&line, &bearings, method, &unrefined(), None).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Degenerate, "{method}: {err}");

        // Too few points.
        let s = scene(6, 0.0, false, None, 5);
        let b = s.bearings();
        let few = method.min_points(true) - 1;
        let err = solve_pnp(
            &s.object_points[..few],
            &b[..few],
            method,
            &unrefined(),
            None,
        )
        .unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Input, "{method}: {err}");

        for planar in [false, true] {
            let s = scene(8, 0.0, planar, None, 11);
            // Points behind the camera: a pinhole images them on the opposite bearings.
            let behind: Vec<Vector3<f64>> = s.bearings().iter().map(|b| -b).collect();
            // Every point on one ray.
            let one_ray = vec![Vector3::new(0.1, -0.2, 1.0); 8];
            for (what, bs) in [("behind", behind), ("one ray", one_ray)] {
                for refine in [false, true] {
                    let opts = SolveOptions {
                        refine,
                        ..SolveOptions::default()
                    };
                    match solve_pnp_all(&s.object_points, &bs, method, &opts, None) {
                        Ok(sols) => {
                            for sol in sols {
                                assert!(
                                    is_finite_pose(&sol.pose) && sol.cost.is_finite(),
                                    "{method} {what} planar={planar}: non-finite pose"
                                );
                            }
                        }
                        Err(e) => assert!(
                            matches!(e.kind(), ErrorKind::NoSolution | ErrorKind::Degenerate),
                            "{method} {what} planar={planar}: {e}"
                        ),
                    }
                }
            }
        }
    }
}

#[test]
fn sqpnp_handles_three_points() {
    // Three points: up to four exact poses (P3P); every one of them is among SQPnP's minima, the true one too.
    let mut found = 0;
    for k in 0..50u64 {
        let s = scene(3, 0.0, false, None, 30_000 + k);
        let sols = solve_pnp_all(
            &s.object_points,
            &s.bearings(),
            Method::Sqpnp,
            &unrefined(),
            None,
        )
        .unwrap();
        if sols.iter().any(|sol| {
            let (er, ec) = rotation_and_centre_error(&s.pose_true, &sol.pose);
            er < 1e-8 && ec < 1e-8
        }) {
            found += 1;
        }
        let p = [s.object_points[0], s.object_points[1], s.object_points[2]];
        let b = s.bearings();
        let unit = [b[0].normalize(), b[1].normalize(), b[2].normalize()];
        for exact in resect_core::pnp::p3p::p3p(&p, &unit).iter() {
            assert!(
                sols.iter()
                    .any(|sol| rotation_and_centre_error(exact, &sol.pose).0 < 1e-7),
                "scene {k}: a P3P pose is missing"
            );
        }
    }
    println!("sqpnp n=3: true pose among the minima in {found}/50 scenes");
    assert_eq!(
        found, 50,
        "true pose found in {found}/50 three-point scenes"
    );
}
