//! Sizes a caller chooses are bounded before anything is allocated or looped over (`resect_core::limits`): the
//! bound itself is accepted, anything above it is an `OutOfRange` error naming the parameter, so no argument can
//! abort the process on a failed allocation. Directions of any finite non-zero scale are accepted.

use nalgebra::{Vector2, Vector3};
use resect_core::camera::catadioptric::catadioptric_device;
use resect_core::camera::{CameraModel, PixelRect, Rays};
use resect_core::estimate::{ransac_pnp, solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::limits::{MAX_CURVE_SAMPLES, MAX_SCENE_POINTS, MAX_TRIPLES};
use resect_core::pose::Pose;
use resect_core::robust::RansacOptions;
use resect_core::sim::{chen_chang_scene, wang_zhao_scene};
use resect_core::triangulation::stereo::{matching_curve_with, MatchingCurveOptions};
use resect_core::Error;

fn names(result: Result<impl std::fmt::Debug, Error>, parameter: &str) {
    match result {
        Err(Error::OutOfRange { parameter: p, .. }) => assert_eq!(p, parameter),
        other => panic!("expected OutOfRange on {parameter}, got {other:?}"),
    }
}

#[test]
fn scene_sizes_are_bounded() {
    names(
        wang_zhao_scene(10_000_000_000, 1.0, false, None, 1).map(|_| ()),
        "n",
    );
    names(
        wang_zhao_scene(MAX_SCENE_POINTS + 1, 1.0, false, None, 1).map(|_| ()),
        "n",
    );
    names(
        chen_chang_scene(10_000_000_000, 30.0, 5.0, (1.0, 2.0), 1).map(|_| ()),
        "n_rays",
    );
    assert!(wang_zhao_scene(1_000, 1.0, false, None, 1).is_ok());
}

#[test]
fn the_random_triples_are_bounded_alone_and_times_the_points() {
    let s = chen_chang_scene(50, 30.0, 5.0, (1.0, 2.0), 3).unwrap();
    let solve = |triples: usize| {
        let mut options = GpnpOptions::default();
        options.init.triples = triples;
        solve_gpnp(&s.object_points, &s.rays, GpnpMethod::ChenChang, &options).map(|_| ())
    };
    names(solve(1 << 62), "triples");
    names(solve(1_000_000_000), "triples");
    names(solve(MAX_TRIPLES + 1), "triples");
    assert!(solve(200).is_ok());
    let many = chen_chang_scene(20_000, 30.0, 5.0, (1.0, 2.0), 3).unwrap();
    let mut options = GpnpOptions::default();
    options.init.triples = MAX_TRIPLES;
    let r = solve_gpnp(
        &many.object_points,
        &many.rays,
        GpnpMethod::ChenChang,
        &options,
    );
    names(r.map(|_| ()), "triples * points");
}

#[test]
fn the_ray_map_grid_is_bounded() {
    let device = catadioptric_device();
    names(device.ray_map(100_000, 100_000).map(|_| ()), "rows * cols");
    names(device.ray_map(100_001, 2).map(|_| ()), "rows");
}

#[test]
fn the_matching_curve_samples_are_bounded() {
    let domain = PixelRect {
        u_min: 0.0,
        u_max: 100.0,
        v_min: 0.0,
        v_max: 100.0,
    };
    let options = MatchingCurveOptions {
        samples: MAX_CURVE_SAMPLES + 1,
        ..MatchingCurveOptions::default()
    };
    let ray = (Vector3::zeros(), Vector3::z());
    let none = |_: &Vector2<f64>| None;
    let r = matching_curve_with(ray, none, &domain, &[], &Pose::identity(), &options);
    names(r, "samples");
}

#[test]
fn ransac_iterations_are_bounded_and_huge_or_tiny_bearings_are_directions() {
    let s = wang_zhao_scene(40, 0.5, false, None, 9).unwrap();
    let bearings = s.bearings();
    let cam = Some((&s.camera as &dyn CameraModel, s.pixels.as_slice()));
    let options = RansacOptions {
        threshold: 3.0,
        max_iterations: 1 << 62,
        ..RansacOptions::default()
    };
    names(
        ransac_pnp(&s.object_points, &bearings, cam, &options).map(|_| ()),
        "max_iterations",
    );
    // the same bearings at 1e200 and 1e-200: one pose
    let options = RansacOptions {
        threshold: 3.0,
        ..RansacOptions::default()
    };
    let base = ransac_pnp(&s.object_points, &bearings, cam, &options).unwrap();
    for scale in [1e200, 1e-200] {
        let scaled: Vec<Vector3<f64>> = bearings.iter().map(|b| b * scale).collect();
        let found = ransac_pnp(&s.object_points, &scaled, cam, &options).unwrap();
        assert!(
            (found.pose.rotation - base.pose.rotation).norm() < 1e-9,
            "{scale}"
        );
    }
    let rays = Rays::new(
        vec![Vector3::zeros(); 2],
        vec![
            Vector3::new(1e200, 1e200, 1e200),
            Vector3::new(0.0, 1e-300, 0.0),
        ],
    )
    .unwrap();
    assert!(
        (rays.directions[0].norm() - 1.0).abs() < 1e-15
            && (rays.directions[1].y - 1.0).abs() < 1e-15
    );
    assert!(Rays::new(vec![Vector3::zeros()], vec![Vector3::zeros()]).is_err());
}
