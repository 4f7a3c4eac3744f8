//! DLT and EPnP through the public entry point: exactness on noise-free scenes at every size and scale, accuracy
//! under the crane paper's noise protocol against Levenberg-Marquardt started from the truth, input validation,
//! EPnP's need of bearings in front, and the DLT's planar route for nearly coplanar points.

use nalgebra::{Vector2, Vector3};
use resect_core::camera::CameraModel;
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::pose::{rotation_angle, Pose};
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::rng::Rng;
use resect_core::sim;
use resect_core::{Error, ErrorKind};

mod common;
use common::{rotation_and_centre_error, unrefined, wang_zhao_camera};

struct Scene {
    pose: Pose,
    points: Vec<Vector3<f64>>,
    pixels: Vec<Vector2<f64>>,
    bearings: Vec<Vector3<f64>>,
}

/// The crane paper's protocol from the shared simulator (`sim::wang_zhao_scene`, random attitude), with the world
/// scaled by `scale` and shifted by `offset` (the pixels do not change under such a similarity).
fn scene(
    rng: &mut Rng,
    n: usize,
    planar: bool,
    noise_px: f64,
    scale: f64,
    offset: Vector3<f64>,
) -> Scene {
    let s = sim::wang_zhao_scene(n, noise_px, planar, None, rng.next_u64()).unwrap();
    let points = s.object_points.iter().map(|x| x * scale + offset).collect();
    let pose = Pose::from_center(s.pose_true.rotation, s.pose_true.center() * scale + offset);
    Scene {
        pose,
        points,
        bearings: s.bearings(),
        pixels: s.pixels,
    }
}

/// Worst rotation and relative centre errors of `method` without refinement over noise-free scenes.
fn worst_exact_errors(
    method: Method,
    planar: bool,
    sizes: std::ops::RangeInclusive<usize>,
    scale: f64,
    offset: Vector3<f64>,
) -> (f64, f64) {
    let mut rng = Rng::new(1000 + planar as u64);
    let (mut worst_r, mut worst_c) = (0.0f64, 0.0f64);
    for n in sizes {
        for _ in 0..4 {
            let s = scene(&mut rng, n, planar, 0.0, scale, offset);
            let sol = solve_pnp(&s.points, &s.bearings, method, &unrefined(), None)
                .unwrap_or_else(|e| panic!("{method} planar={planar} n={n}: {e}"));
            assert_eq!(sol.iterations, 0);
            let (er, ec) = rotation_and_centre_error(&s.pose, &sol.pose);
            worst_r = worst_r.max(er);
            worst_c = worst_c.max(ec);
        }
    }
    (worst_r, worst_c)
}

#[test]
fn noise_free_scenes_are_solved_exactly_without_refinement() {
    let cases = [
        (Method::Dlt, false, 6..=50),
        (Method::Dlt, true, 4..=50),
        (Method::Epnp, false, 4..=50),
        (Method::Epnp, true, 4..=50),
    ];
    for (method, planar, sizes) in cases {
        for (scale, offset) in [
            (1.0, Vector3::zeros()),
            (1e4, Vector3::new(1e5, -2e5, 1e5)),
            (1e-3, Vector3::new(1e-3, 2e-3, 0.0)),
        ] {
            let (er, ec) = worst_exact_errors(method, planar, sizes.clone(), scale, offset);
            println!("{method} planar={planar} scale={scale:e}: worst rotation {er:.2e} rad, worst centre {ec:.2e}");
            assert!(
                er < 1e-9 && ec < 1e-9,
                "{method} planar={planar} scale={scale}: rotation {er:e}, centre {ec:e}"
            );
        }
    }
}

#[test]
fn refinement_keeps_exact_solutions_exact() {
    let mut rng = Rng::new(7);
    let cam = wang_zhao_camera();
    for method in [Method::Dlt, Method::Epnp] {
        for planar in [false, true] {
            let s = scene(&mut rng, 8, planar, 0.0, 1.0, Vector3::zeros());
            let opts = SolveOptions::default();
            for sol in [
                solve_pnp(
                    &s.points,
                    &s.bearings,
                    method,
                    &opts,
                    Some((&cam as &dyn CameraModel, &s.pixels)),
                )
                .unwrap(),
                solve_pnp(&s.points, &s.bearings, method, &opts, None).unwrap(),
            ] {
                let (er, ec) = rotation_and_centre_error(&s.pose, &sol.pose);
                assert!(
                    er < 1e-10 && ec < 1e-10,
                    "{method} planar={planar}: {er:e} {ec:e}"
                );
                assert!(sol.converged && sol.rms < 1e-6 && sol.residuals.len() == 8);
                assert!(!sol.candidates.is_empty() && !sol.ambiguous && sol.method == method);
            }
        }
    }
}

/// Rotation errors (rad) of DLT+LM and EPnP+LM against LM from the true pose over `trials` noisy scenes.
struct NoisyStats {
    /// Mean rotation error of DLT+LM, EPnP+LM and LM from the truth.
    mean: [f64; 3],
    /// Scenes where the method's refined pose is another local minimum than LM from the truth finds.
    other_minimum: [usize; 2],
    /// Mean rotation errors over the scenes where DLT+LM reached the same minimum: DLT+LM, LM from truth.
    dlt_same_minimum: [f64; 2],
}

fn noisy_stats(n: usize, planar: bool, trials: usize) -> NoisyStats {
    let mut rng = Rng::new(2024 + n as u64 + 100 * planar as u64);
    let cam = wang_zhao_camera();
    let mut sums = [0.0; 3];
    let mut other_minimum = [0; 2];
    let (mut same, mut same_count) = ([0.0; 2], 0usize);
    let mut iterations = [0usize; 2];
    for _ in 0..trials {
        let s = scene(&mut rng, n, planar, 1.0, 1.0, Vector3::zeros());
        let obs = Some((&cam as &dyn CameraModel, s.pixels.as_slice()));
        let from_truth =
            refine_reprojection(&s.pose, &s.points, &s.pixels, &cam, &LmOptions::default());
        let truth_err = rotation_angle(&s.pose.rotation, &from_truth.pose.rotation);
        sums[2] += truth_err;
        for (k, method) in [Method::Dlt, Method::Epnp].into_iter().enumerate() {
            let sol = solve_pnp(
                &s.points,
                &s.bearings,
                method,
                &SolveOptions::default(),
                obs,
            )
            .unwrap();
            let err = rotation_angle(&s.pose.rotation, &sol.pose.rotation);
            sums[k] += err;
            assert!(
                sol.converged,
                "{method} n={n}: refinement did not converge in {} steps",
                sol.iterations
            );
            assert!(sol.iterations >= 1 && sol.iterations < 100);
            iterations[k] += sol.iterations;
            let same_minimum = rotation_angle(&from_truth.pose.rotation, &sol.pose.rotation) < 1e-6;
            if !same_minimum {
                other_minimum[k] += 1;
            }
            if k == 0 && same_minimum {
                same[0] += err;
                same[1] += truth_err;
                same_count += 1;
            }
        }
    }
    println!(
        "n={n} planar={planar}: mean LM steps after DLT {:.1}, after EPnP {:.1}",
        iterations[0] as f64 / trials as f64,
        iterations[1] as f64 / trials as f64
    );
    NoisyStats {
        mean: sums.map(|s| s / trials as f64),
        other_minimum,
        dlt_same_minimum: same.map(|s| s / same_count.max(1) as f64),
    }
}

fn check_noisy(planar: bool) {
    let label = if planar { "coplanar" } else { "non-coplanar" };
    let trials = 500;
    for n in [6, 10, 20, 50] {
        let st = noisy_stats(n, planar, trials);
        let [dlt, epnp, truth] = st.mean;
        println!(
            "{label} n={n}: mean rotation error DLT+LM {:.5} deg, EPnP+LM {:.5} deg, LM from truth {:.5} deg; \
             ratios {:.4} {:.4}; scenes in another minimum: DLT {}, EPnP {} of {trials}",
            dlt.to_degrees(),
            epnp.to_degrees(),
            truth.to_degrees(),
            dlt / truth,
            epnp / truth,
            st.other_minimum[0],
            st.other_minimum[1],
        );
        assert!(
            (epnp / truth - 1.0).abs() <= 0.02,
            "{label} EPnP+LM n={n}: {epnp} vs {truth}"
        );
        if n > 6 {
            assert!(
                (dlt / truth - 1.0).abs() <= 0.02,
                "{label} DLT+LM n={n}: {dlt} vs {truth}"
            );
        } else {
            // Six points are the DLT's minimum: a near-critical scene can start LM in another basin. Allow at
            // most 1 % of such scenes, and require the 2 % agreement on all the others.
            let [d, t] = st.dlt_same_minimum;
            println!(
                "{label} n={n}: DLT+LM on the scenes in the same minimum: {:.5} vs {:.5} deg",
                d.to_degrees(),
                t.to_degrees()
            );
            assert!(
                st.other_minimum[0] * 100 <= trials,
                "{label} DLT+LM n={n}: {} scenes",
                st.other_minimum[0]
            );
            assert!(
                (d / t - 1.0).abs() <= 0.02,
                "{label} DLT+LM n={n}: {d} vs {t}"
            );
        }
    }
}

#[test]
fn noisy_scenes_refined_match_lm_from_the_truth() {
    check_noisy(false);
}

#[test]
fn noisy_coplanar_scenes_refined_match_lm_from_the_truth() {
    check_noisy(true);
}

fn good_scene() -> Scene {
    scene(&mut Rng::new(5), 8, false, 0.0, 1.0, Vector3::zeros())
}

#[test]
fn mismatched_counts_are_rejected_with_both_lengths() {
    let s = good_scene();
    let err = solve_pnp(
        &s.points,
        &s.bearings[..7],
        Method::Dlt,
        &SolveOptions::default(),
        None,
    )
    .unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(
        err.to_string().contains("8 points") && err.to_string().contains("has 7"),
        "{err}"
    );
    let cam = wang_zhao_camera();
    let err = solve_pnp(
        &s.points,
        &s.bearings,
        Method::Epnp,
        &SolveOptions::default(),
        Some((&cam, &s.pixels[..5])),
    )
    .unwrap_err();
    assert!(
        err.kind() == ErrorKind::Input && {
            let m = err.to_string();
            m.contains("pixels has 5")
        },
        "{err}"
    );
}

#[test]
fn non_finite_values_are_rejected_with_their_index() {
    let s = good_scene();
    let mut pts = s.points.clone();
    pts[3].y = f64::NAN;
    let err = solve_pnp(
        &pts,
        &s.bearings,
        Method::Epnp,
        &SolveOptions::default(),
        None,
    )
    .unwrap_err();
    assert!(
        err.kind() == ErrorKind::Input && {
            let m = err.to_string();
            m.contains("object_points[3]")
        },
        "{err}"
    );
    let mut bs = s.bearings.clone();
    bs[5] = Vector3::zeros();
    let err = solve_pnp(&s.points, &bs, Method::Dlt, &SolveOptions::default(), None).unwrap_err();
    assert!(
        err.kind() == ErrorKind::Input && {
            let m = err.to_string();
            m.contains("bearings[5]")
        },
        "{err}"
    );
}

#[test]
fn too_few_points_name_the_method_and_counts() {
    let s = good_scene();
    let err = solve_pnp(
        &s.points[..3],
        &s.bearings[..3],
        Method::Epnp,
        &SolveOptions::default(),
        None,
    )
    .unwrap_err();
    assert_eq!(
        err,
        Error::TooFewPoints {
            method: "epnp",
            required: 4,
            actual: 3
        }
    );
    // Five non-coplanar points are enough for EPnP but not for the DLT.
    let err = solve_pnp(
        &s.points[..5],
        &s.bearings[..5],
        Method::Dlt,
        &SolveOptions::default(),
        None,
    )
    .unwrap_err();
    assert_eq!(
        err,
        Error::TooFewPoints {
            method: "dlt",
            required: 6,
            actual: 5
        }
    );
    assert!(
        err.to_string()
            .contains("dlt needs at least 6 points, got 5"),
        "{err}"
    );
    assert!(solve_pnp(
        &s.points[..5],
        &s.bearings[..5],
        Method::Epnp,
        &SolveOptions::default(),
        None
    )
    .is_ok());
}

#[test]
fn collinear_points_and_too_few_distinct_ones_are_rejected() {
    let pose = Pose::from_center(nalgebra::Matrix3::identity(), Vector3::new(0.0, 0.0, -10.0));
    let line: Vec<_> = (0..6)
        .map(|i| Vector3::new(i as f64, 0.5 * i as f64, 0.0))
        .collect();
    let bs: Vec<_> = line.iter().map(|x| pose.transform(x).normalize()).collect();
    for method in Method::ALL {
        let err = solve_pnp(&line, &bs, *method, &SolveOptions::default(), None).unwrap_err();
        assert!(
            err.kind() == ErrorKind::Degenerate && {
                let m = err.to_string();
                m.starts_with("object points are collinear")
            },
            "{err}"
        );
    }
    // a repeated point is data, but six rows at five positions are too few for the DLT
    let s = good_scene();
    let mut pts = s.points[..6].to_vec();
    pts[5] = pts[1];
    let err = solve_pnp(
        &pts,
        &s.bearings[..6],
        Method::Dlt,
        &SolveOptions::default(),
        None,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            Error::TooFewDistinctPoints {
                required: 6,
                distinct: 5,
                total: 6,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn epnp_needs_bearings_in_front_but_dlt_does_not() {
    let s = good_scene();
    let mut bs = s.bearings.clone();
    for b in bs.iter_mut().take(5) {
        b.z = -b.z.abs();
    }
    let err = solve_pnp(&s.points, &bs, Method::Epnp, &SolveOptions::default(), None).unwrap_err();
    assert!(
        err.kind() == ErrorKind::Input && {
            let m = err.to_string();
            m.contains("bearings 0, 1, 2, 3, 4")
        },
        "{err}"
    );
    // A bearing with z <= 0 is still a valid observation for the DLT (it does not divide by z): a point
    // 100 degrees off axis in a wide scene.
    let pose = Pose::identity();
    let mut pts: Vec<_> = (0..8)
        .map(|i| {
            Vector3::new(
                (i % 3) as f64 - 1.0,
                (i % 2) as f64 - 0.5,
                5.0 + (i % 4) as f64,
            )
        })
        .collect();
    pts.push(Vector3::new(5.0, 0.3, -1.0));
    let bs: Vec<_> = pts.iter().map(|x| pose.transform(x).normalize()).collect();
    let sol = solve_pnp(&pts, &bs, Method::Dlt, &unrefined(), None).unwrap();
    let (er, ec) = (
        rotation_angle(&sol.pose.rotation, &pose.rotation),
        sol.pose.translation.norm(),
    );
    assert!(er < 1e-9 && ec < 1e-8, "{er:e} {ec:e}");
}

#[test]
fn nearly_coplanar_points_are_exact_with_six_points_and_flagged_below() {
    // A relative thickness of 1e-4 is below the coplanarity threshold (1e-3): the homography is only approximate
    // here, the 3x4 projection of six points or more is exact (and kept), and the refinement is exact either way.
    let mut rng = Rng::new(77);
    let mut s = scene(&mut rng, 12, true, 0.0, 1.0, Vector3::zeros());
    for (k, x) in s.points.iter_mut().enumerate() {
        x.z = 4e-4 * if k % 2 == 0 { 1.0 } else { -1.0 };
    }
    assert!(resect_core::geometry::shape::is_coplanar(&s.points));
    s.bearings = s
        .points
        .iter()
        .map(|x| s.pose.transform(x).normalize())
        .collect();
    let raw = solve_pnp(&s.points, &s.bearings, Method::Dlt, &unrefined(), None).unwrap();
    let (er, ec) = rotation_and_centre_error(&s.pose, &raw.pose);
    assert!(
        er < 1e-8 && ec < 1e-8,
        "raw DLT on 12 nearly coplanar points: {er:e} {ec:e}"
    );

    let refined = solve_pnp(
        &s.points,
        &s.bearings,
        Method::Dlt,
        &SolveOptions::default(),
        None,
    )
    .unwrap();
    let (er, ec) = rotation_and_centre_error(&s.pose, &refined.pose);
    assert!(
        er < 1e-10 && ec < 1e-10 && refined.converged,
        "refined: {er:e} {ec:e}"
    );
}
