//! PnP with unknown intrinsics: the pose with the focal length, or the focal length and the division
//! coefficient, exact on noise-free data from a guess far off; on noisy data the estimated focal length lies
//! within 3 of its reported standard deviations of the truth about as often as a Gaussian says; a scene that
//! cannot pin the focal length down is flagged; bad input names the argument.

mod common;

use common::rotation_and_centre_error;
use nalgebra::{Vector2, Vector3};
use resect_core::camera::{Camera, CameraModel, Division, Model, Pinhole};
use resect_core::estimate::{solve_pnp_intrinsics, IntrinsicsSolution, SolveOptions, Unknown};
use resect_core::rng::Rng;
use resect_core::sim::wang_zhao_scene;

/// A crane-paper scene re-imaged through `truth` (the pose and points of `wang_zhao_scene`), with pixel noise.
fn scene(
    n: usize,
    coplanar: bool,
    seed: u64,
    truth: &Camera,
    noise: f64,
    rng: &mut Rng,
) -> (Vec<Vector3<f64>>, Vec<Vector2<f64>>, resect_core::Pose) {
    let s = wang_zhao_scene(n, 0.0, coplanar, None, seed).unwrap();
    let pixels = s
        .object_points
        .iter()
        .map(|x| {
            truth.project(&s.pose_true.transform(x)).unwrap()
                + Vector2::new(rng.normal(), rng.normal()) * noise
        })
        .collect();
    (s.object_points, pixels, s.pose_true)
}

fn pinhole(f: f64) -> Camera {
    Camera::new(Model::Pinhole(Pinhole::new(f, f, 320.0, 240.0)), None).unwrap()
}

fn solve(
    obj: &[Vector3<f64>],
    px: &[Vector2<f64>],
    guess: &Camera,
    unknown: Unknown,
    sigma: f64,
) -> IntrinsicsSolution {
    let options = SolveOptions {
        noise_sigma: Some(sigma),
        ..SolveOptions::default()
    };
    let mut all = solve_pnp_intrinsics(obj, px, guess, unknown, &options).unwrap();
    all.swap_remove(0)
}

fn focal_of(camera: &Camera) -> f64 {
    camera.as_pinhole().map_or_else(
        || match camera.model() {
            Model::Division(d) => d.pinhole.fx,
            _ => f64::NAN,
        },
        |p| p.fx,
    )
}

#[test]
fn focal_length_and_pose_are_exact_on_noise_free_data_from_a_guess_far_off() {
    let mut rng = Rng::new(1);
    let mut trusted = 0;
    for seed in 0..30 {
        let f_true = 500.0 + 100.0 * seed as f64;
        let (obj, px, truth) = scene(8, false, 100 + seed, &pinhole(f_true), 0.0, &mut rng);
        let found = solve(&obj, &px, &pinhole(1000.0), Unknown::Focal, 1.0);
        let (rot, centre) = rotation_and_centre_error(&truth, &found.solution.pose);
        let f = focal_of(&found.camera);
        assert!(rot < 1e-8 && centre < 1e-8, "seed {seed}: {rot} {centre}");
        assert!(
            ((f - f_true) / f_true).abs() < 1e-9,
            "seed {seed}: {f} against {f_true}"
        );
        // trusted unless the geometry leaves the focal length uncertain by more than a quarter (2 sigma)
        let pinned = 2.0 * found.focal_std.unwrap() <= 0.25 * f;
        let warnings = &found.solution.warnings;
        assert!(found.solution.fit_ok, "seed {seed}: {warnings:?}");
        assert_eq!(
            found.solution.ambiguous, !pinned,
            "seed {seed}: {warnings:?}"
        );
        trusted += usize::from(pinned);
    }
    assert!(
        trusted >= 20,
        "only {trusted} of 30 scenes pin the focal length down"
    );
}

#[test]
fn focal_length_and_division_are_exact_on_noise_free_data() {
    let mut rng = Rng::new(2);
    for seed in 0..20 {
        let f_true = 600.0 + 50.0 * seed as f64;
        let k = -0.05 - 0.01 * seed as f64;
        let truth = Camera::new(
            Model::Division(Division {
                pinhole: Pinhole::new(f_true, f_true, 320.0, 240.0),
                k,
            }),
            None,
        )
        .unwrap();
        let (obj, px, pose) = scene(10, false, 300 + seed, &truth, 0.0, &mut rng);
        let found = solve(&obj, &px, &pinhole(900.0), Unknown::FocalRadial, 1.0);
        let (rot, centre) = rotation_and_centre_error(&pose, &found.solution.pose);
        let Model::Division(d) = *found.camera.model() else {
            panic!("a division camera")
        };
        assert!(rot < 1e-8 && centre < 1e-8, "seed {seed}: {rot} {centre}");
        assert!(
            ((d.pinhole.fx - f_true) / f_true).abs() < 1e-9,
            "seed {seed}: {} {f_true}",
            d.pinhole.fx
        );
        assert!((d.k - k).abs() < 1e-9, "seed {seed}: {} {k}", d.k);
        assert!(found.division_std.is_some());
    }
}

#[test]
fn the_focal_lengths_standard_deviation_covers_its_error() {
    let mut rng = Rng::new(3);
    let (mut within, mut total) = (0, 0);
    for seed in 0..200 {
        let (obj, px, _) = scene(12, false, 1000 + seed, &pinhole(800.0), 1.0, &mut rng);
        let found = solve(&obj, &px, &pinhole(1100.0), Unknown::Focal, 1.0);
        let (f, s) = (focal_of(&found.camera), found.focal_std.unwrap());
        total += 1;
        within += usize::from((f - 800.0).abs() <= 3.0 * s);
    }
    // 99.7 % for a Gaussian; first-order errors at 1 px leave a little room
    assert!(
        within as f64 >= 0.97 * total as f64,
        "{within} of {total} within 3 sigma"
    );
}

#[test]
fn a_fronto_parallel_plane_does_not_pin_the_focal_length_and_says_so() {
    // a plane seen straight on: the focal length trades against the distance
    let truth = resect_core::Pose::new(nalgebra::Matrix3::identity(), Vector3::new(0.0, 0.0, 8.0));
    let obj: Vec<Vector3<f64>> = (0..9)
        .map(|i| Vector3::new((i % 3) as f64 - 1.0, (i / 3) as f64 - 1.0, 0.0))
        .collect();
    let camera = pinhole(800.0);
    let px: Vec<Vector2<f64>> = obj
        .iter()
        .map(|x| camera.project(&truth.transform(x)).unwrap())
        .collect();
    let options = SolveOptions::default();
    let found = solve_pnp_intrinsics(&obj, &px, &pinhole(700.0), Unknown::Focal, &options).unwrap();
    assert!(
        found[0].solution.ambiguous,
        "{:?}",
        found[0].solution.warnings
    );
    assert!(found[0]
        .solution
        .warnings
        .iter()
        .any(|w| w.contains("focal length")));
}

#[test]
fn bad_input_is_a_typed_error_naming_the_argument() {
    let mut rng = Rng::new(4);
    let (obj, px, _) = scene(8, false, 5, &pinhole(800.0), 0.0, &mut rng);
    let options = SolveOptions::default();
    let err = |r: resect_core::Result<Vec<IntrinsicsSolution>>| r.unwrap_err().to_string();
    assert!(err(solve_pnp_intrinsics(
        &obj[..3],
        &px[..3],
        &pinhole(800.0),
        Unknown::Focal,
        &options
    ))
    .contains("4"));
    assert!(err(solve_pnp_intrinsics(
        &obj,
        &px[..7],
        &pinhole(800.0),
        Unknown::Focal,
        &options
    ))
    .contains("pixels"));
    let fisheye = Camera::from_params(
        "fisheye",
        &[800.0, 800.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0],
        None,
    )
    .unwrap();
    assert!(err(solve_pnp_intrinsics(
        &obj,
        &px,
        &fisheye,
        Unknown::Focal,
        &options
    ))
    .contains("camera"));
    assert!(Unknown::from_name("focal+skew")
        .unwrap_err()
        .to_string()
        .contains("focal+radial"));
}

#[test]
fn ransac_with_unknown_focal_finds_the_inliers_and_the_focal_length() {
    use resect_core::estimate::ransac_pnp_intrinsics;
    use resect_core::robust::RansacOptions;
    let mut rng = Rng::new(8);
    for seed in 0..6 {
        let (obj, mut px, truth) = scene(150, false, 2000 + seed, &pinhole(1200.0), 1.0, &mut rng);
        let outlier: Vec<bool> = (0..150).map(|i| i % 2 == 0).collect();
        for (p, &o) in px.iter_mut().zip(&outlier) {
            if o {
                *p = Vector2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0));
            }
        }
        let options = RansacOptions {
            threshold: 3.5,
            seed,
            ..RansacOptions::default()
        };
        let found =
            ransac_pnp_intrinsics(&obj, &px, &pinhole(800.0), Unknown::Focal, &options).unwrap();
        let recalled = found
            .robust
            .inliers
            .iter()
            .zip(&outlier)
            .filter(|(i, o)| **i && !**o)
            .count();
        assert!(recalled >= 73, "seed {seed}: {recalled} of 75 inliers");
        let f = focal_of(&found.estimate.camera);
        let s = found.estimate.focal_std.unwrap();
        assert!((f - 1200.0).abs() < 4.0 * s, "seed {seed}: {f} +- {s}");
        let (rot, _) = rotation_and_centre_error(&truth, &found.robust.pose);
        assert!(rot.to_degrees() < 0.5, "seed {seed}: {rot}");
    }
}

#[test]
fn ransac_with_unknown_focal_and_distortion_finds_both() {
    use resect_core::estimate::ransac_pnp_intrinsics;
    use resect_core::robust::RansacOptions;
    let mut rng = Rng::new(9);
    for seed in 0..4 {
        let (f_true, k) = (900.0 + 100.0 * seed as f64, -0.08 - 0.02 * seed as f64);
        let truth = Camera::new(
            Model::Division(Division {
                pinhole: Pinhole::new(f_true, f_true, 320.0, 240.0),
                k,
            }),
            None,
        )
        .unwrap();
        let (obj, mut px, pose) = scene(150, false, 2100 + seed, &truth, 0.5, &mut rng);
        let outlier: Vec<bool> = (0..150).map(|i| i % 3 == 0).collect();
        for (p, &o) in px.iter_mut().zip(&outlier) {
            if o {
                *p = Vector2::new(rng.uniform_in(0.0, 640.0), rng.uniform_in(0.0, 480.0));
            }
        }
        let options = RansacOptions {
            threshold: 2.0,
            seed,
            ..RansacOptions::default()
        };
        let found =
            ransac_pnp_intrinsics(&obj, &px, &pinhole(700.0), Unknown::FocalRadial, &options)
                .unwrap();
        let recalled = (0..150)
            .filter(|&i| found.robust.inliers[i] && !outlier[i])
            .count();
        assert!(recalled >= 97, "seed {seed}: {recalled} of 100 inliers");
        let Model::Division(d) = *found.estimate.camera.model() else {
            panic!("a division camera")
        };
        let (fs, ks) = (
            found.estimate.focal_std.unwrap(),
            found.estimate.division_std.unwrap(),
        );
        assert!(
            (d.pinhole.fx - f_true).abs() < 4.0 * fs,
            "seed {seed}: {} +- {fs}",
            d.pinhole.fx
        );
        assert!(
            (d.k - k).abs() < 4.0 * ks,
            "seed {seed}: {} +- {ks} against {k}",
            d.k
        );
        let (rot, _) = rotation_and_centre_error(&pose, &found.robust.pose);
        assert!(rot.to_degrees() < 0.5, "seed {seed}: {rot}");
    }
}

#[test]
fn four_points_give_the_focal_length_and_the_pose() {
    let mut rng = Rng::new(12);
    let mut exact = 0;
    for seed in 0..20 {
        let f_true = 700.0 + 40.0 * seed as f64;
        let (obj, px, pose) = scene(4, false, 400 + seed, &pinhole(f_true), 0.0, &mut rng);
        let found = solve(&obj, &px, &pinhole(1000.0), Unknown::Focal, 1.0);
        let (rot, centre) = rotation_and_centre_error(&pose, &found.solution.pose);
        exact += usize::from(
            rot < 1e-8 && centre < 1e-8 && (focal_of(&found.camera) - f_true).abs() < 1e-6 * f_true,
        );
    }
    assert!(exact >= 19, "{exact} of 20 exact");
    let (obj, px, _) = scene(3, false, 499, &pinhole(800.0), 0.0, &mut rng);
    let few = solve_pnp_intrinsics(
        &obj,
        &px,
        &pinhole(1000.0),
        Unknown::Focal,
        &SolveOptions::default(),
    );
    assert!(few.is_err());
}
