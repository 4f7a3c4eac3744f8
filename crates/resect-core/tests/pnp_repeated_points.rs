//! Repeated object points are data: one point seen at two keypoints, or two points at one position, as every
//! structure-from-motion model has them. Every method accepts them, solves exactly on noise-free rows, gives the
//! least-squares pose over every row on noisy ones, and judges its counts and degeneracy on the distinct
//! positions.

use nalgebra::{Vector2, Vector3};
use resect_core::estimate::{solve_pnp, solve_pnp_all, Method, SolveOptions};
use resect_core::refine::{refine_reprojection, LmOptions};
use resect_core::rng::Rng;
use resect_core::sim::{self, CentralScene};
use resect_core::{Error, ErrorKind};

mod common;
use common::rotation_and_centre_error;

/// `scene` with rows appended that repeat rows of it: `copies` of each of the first `repeated` rows, each copy's
/// pixel moved by `shift` px (0: the same observation twice; else a second keypoint of the same point).
fn with_repeats(
    scene: &CentralScene,
    repeated: usize,
    copies: usize,
    shift: f64,
    rng: &mut Rng,
) -> CentralScene {
    let mut s = scene.clone();
    for i in 0..repeated {
        for _ in 0..copies {
            s.object_points.push(scene.object_points[i]);
            let jitter = Vector2::new(rng.normal(), rng.normal()) * shift;
            s.pixels.push(scene.pixels[i] + jitter);
            s.pixels_true.push(scene.pixels_true[i]);
        }
    }
    s
}

fn bearings_of(scene: &CentralScene) -> Vec<Vector3<f64>> {
    scene.bearings()
}

#[test]
fn every_method_is_exact_on_noise_free_rows_with_repeats() {
    let mut rng = Rng::new(41);
    let mut solved = 0;
    for planar in [false, true] {
        for seed in 0..6u64 {
            let base = sim::wang_zhao_scene(8, 0.0, planar, None, seed).unwrap();
            // every point twice, and the first three four times
            let s = with_repeats(
                &with_repeats(&base, 8, 1, 0.0, &mut rng),
                3,
                2,
                0.0,
                &mut rng,
            );
            let bearings = bearings_of(&s);
            for &method in Method::ALL {
                if !method.supports(planar) || method.min_points(planar) > 8 {
                    continue;
                }
                // where the method is exact on the rows without repeats, it is exact with them
                let exact_without = solve_pnp(
                    &base.object_points,
                    &base.bearings(),
                    method,
                    &SolveOptions::default(),
                    Some((&base.camera, &base.pixels[..])),
                )
                .map(|f| rotation_and_centre_error(&base.pose_true, &f.pose))
                .is_ok_and(|(rot, centre)| rot < 1e-7 && centre < 1e-7);
                if !exact_without {
                    continue;
                }
                let camera = Some((
                    &s.camera as &dyn resect_core::camera::CameraModel,
                    &s.pixels[..],
                ));
                let found = solve_pnp(
                    &s.object_points,
                    &bearings,
                    method,
                    &SolveOptions::default(),
                    camera,
                )
                .unwrap_or_else(|e| panic!("{method:?} planar {planar} seed {seed}: {e}"));
                let (rot, centre) = rotation_and_centre_error(&s.pose_true, &found.pose);
                assert!(
                    rot < 1e-7 && centre < 1e-7,
                    "{method:?} planar {planar} seed {seed}: {rot} rad, {centre}"
                );
                solved += 1;
            }
        }
    }
    assert!(
        solved > 60,
        "only {solved} method-scene pairs were exact without repeats"
    );
}

#[test]
fn every_row_counts_in_the_least_squares_pose() {
    // a point seen at two keypoints: the pose is the minimum over every row, the one Levenberg-Marquardt reaches
    // from the truth on all rows, and it differs from the pose of the rows without the second keypoints
    let mut rng = Rng::new(7);
    for seed in 0..10u64 {
        let base = sim::wang_zhao_scene(12, 1.0, seed % 2 == 0, None, 100 + seed).unwrap();
        let s = with_repeats(&base, 6, 1, 1.0, &mut rng);
        let camera = Some((
            &s.camera as &dyn resect_core::camera::CameraModel,
            &s.pixels[..],
        ));
        let found = solve_pnp(
            &s.object_points,
            &bearings_of(&s),
            Method::Auto,
            &SolveOptions::default(),
            camera,
        )
        .unwrap();
        let tight = LmOptions {
            max_iterations: 200,
            ..LmOptions::default()
        };
        let reference =
            refine_reprojection(&s.pose_true, &s.object_points, &s.pixels, &s.camera, &tight);
        let (rot, centre) = rotation_and_centre_error(&reference.pose, &found.pose);
        let without = solve_pnp(
            &base.object_points,
            &base.bearings(),
            Method::Auto,
            &SolveOptions::default(),
            Some((&base.camera, &base.pixels[..])),
        )
        .unwrap();
        let (moved, _) = rotation_and_centre_error(&without.pose, &found.pose);
        // the second keypoints move the pose (by about 1e-4 rad here); the all-rows minimum is reached to a
        // thousandth of that
        assert!(
            moved > 1e-6,
            "seed {seed}: the second keypoints changed nothing"
        );
        assert!(
            rot < 1e-3 * moved && centre < 1e-7,
            "seed {seed}: {rot} rad, {centre} off the all-rows minimum (the repeats moved it {moved} rad)"
        );
        assert_eq!(found.residuals.len(), s.object_points.len());
    }
}

#[test]
fn too_few_distinct_positions_is_a_degenerate_error_that_counts_them() {
    let base = sim::wang_zhao_scene(6, 0.0, false, None, 3).unwrap();
    let mut rng = Rng::new(1);
    // three distinct positions in nine rows
    let mut three = base.clone();
    three.object_points.truncate(3);
    three.pixels.truncate(3);
    three.pixels_true.truncate(3);
    let s = with_repeats(&three, 3, 2, 0.0, &mut rng);
    let bearings = bearings_of(&s);
    for method in [Method::Epnp, Method::Dlt, Method::WangZhao, Method::Auto] {
        let err = solve_pnp(
            &s.object_points,
            &bearings,
            method,
            &SolveOptions::default(),
            None,
        )
        .unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Degenerate, "{method:?}: {err}");
        match err {
            Error::TooFewDistinctPoints {
                distinct, total, ..
            } => assert_eq!((distinct, total), (3, 9), "{method:?}"),
            other => panic!("{method:?}: {other}"),
        }
    }
    // every row one point: a pose needs more than that, whatever the method
    let mut one = s.clone();
    one.object_points = vec![s.object_points[0]; 9];
    let err = solve_pnp(
        &one.object_points,
        &bearings,
        Method::Auto,
        &SolveOptions::default(),
        None,
    )
    .unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Degenerate, "{err}");
    assert!(err.to_string().contains("1 distinct"), "{err}");
}

#[test]
fn collinearity_is_judged_on_the_distinct_positions() {
    // two of five coplanar points repeated 400 times each: the rows crowd on two positions (their covariance is
    // that of nearly collinear points) but the five distinct positions are a plane
    let base = sim::wang_zhao_scene(5, 0.0, true, None, 9).unwrap();
    let mut rng = Rng::new(2);
    let s = with_repeats(&base, 2, 400, 0.0, &mut rng);
    let camera = Some((
        &s.camera as &dyn resect_core::camera::CameraModel,
        &s.pixels[..],
    ));
    let all = solve_pnp_all(
        &s.object_points,
        &bearings_of(&s),
        Method::Auto,
        &SolveOptions::default(),
        camera,
    )
    .unwrap();
    let (rot, centre) = rotation_and_centre_error(&s.pose_true, &all[0].pose);
    assert!(rot < 1e-7 && centre < 1e-7, "{rot} rad, {centre}");
}
