//! The two-surface ray model (Chen & Chang 2004, Section 6.1) and stereo with posed devices (Section 6.2) on a
//! simulated non-central catadioptric device (pinhole + spherical mirror, exact ray tracing).
//!
//! Run with `--nocapture` to see the error tables.

use nalgebra::{Vector2, Vector3};
use resect_core::camera::catadioptric::{
    catadioptric_device, catadioptric_device_with_focal, CatadioptricDevice,
};
use resect_core::camera::RayMap;
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::pose::{matrix_from_rvec, rotation_angle, Pose};
use resect_core::rng::Rng;
use resect_core::triangulation::stereo::{
    distance_to_matching_curve, matching_curve, ray_to_world, triangulate, MatchingCurveOptions,
};
use resect_core::ErrorKind;

mod common;
use common::upper_median;

type V3 = Vector3<f64>;

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// Errors of the interpolated rays against the true ones on a 121 x 121 grid of test pixels: angle between the
/// directions (rad), and distance of the true ray's origin (on the mirror) from the interpolated line; all
/// pixels, and those at least 10% of the domain away from its border.
struct Errors {
    angle_all: Vec<f64>,
    angle_inner: Vec<f64>,
    origin_all: Vec<f64>,
    origin_inner: Vec<f64>,
}

fn interpolation_errors(dev: &CatadioptricDevice, map: &RayMap) -> Errors {
    let d = dev.domain;
    let n = 121;
    let mut e = Errors {
        angle_all: Vec::new(),
        angle_inner: Vec::new(),
        origin_all: Vec::new(),
        origin_inner: Vec::new(),
    };
    for j in 0..n {
        for i in 0..n {
            let (a, b) = (i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64);
            let px = Vector2::new(
                d.u_min + a * (d.u_max - d.u_min),
                d.v_min + b * (d.v_max - d.v_min),
            );
            let (to, td) = dev.true_ray(&px).unwrap();
            let (c, dir) = map.ray(&px).unwrap();
            let angle = td.cross(&dir).norm().atan2(td.dot(&dir));
            let w = to - c;
            let off = (w - dir * w.dot(&dir)).norm();
            e.angle_all.push(angle);
            e.origin_all.push(off);
            if (0.1..=0.9).contains(&a) && (0.1..=0.9).contains(&b) {
                e.angle_inner.push(angle);
                e.origin_inner.push(off);
            }
        }
    }
    e
}

#[test]
fn simulated_device_is_non_central_and_its_marks_lie_on_the_true_rays() {
    let dev = catadioptric_device();
    let map = dev.ray_map(8, 8).unwrap();
    // At the marks the ray map reproduces the true rays exactly.
    for px in map.mark_pixels() {
        let (to, td) = dev.true_ray(&px).unwrap();
        let (c, d) = map.ray(&px).unwrap();
        assert!(td.cross(&d).norm() < 1e-12);
        let w = to - c;
        assert!((w - d * w.dot(&d)).norm() < 1e-12);
    }
    // Non-central: the rays do not meet in one point (least-squares point far from the rays).
    let rays = dev.true_rays(&map.mark_pixels()).unwrap();
    let lines: Vec<(V3, V3)> = (0..rays.len())
        .map(|i| (rays.origins[i], rays.directions[i]))
        .collect();
    let t = resect_core::triangulation::stereo::triangulate_many(&lines).unwrap();
    assert!(max(&t.residuals) > 0.05, "{:?}", max(&t.residuals));
    // The field of view is wide.
    let corner = dev.true_ray(&Vector2::new(100.0, 100.0)).unwrap().1;
    let centre = dev.true_ray(&Vector2::new(0.0, 0.0)).unwrap().1;
    let spread = corner.angle(&centre).to_degrees();
    println!("angle between the centre's and a corner's ray: {spread:.1} deg");
    assert!(spread > 90.0);
}

#[test]
fn focal_length_scales_the_pixels_not_the_rays() {
    let (small, large) = (
        catadioptric_device(),
        catadioptric_device_with_focal(1500.0),
    );
    assert_eq!(large.domain.u_max, 3.0 * small.domain.u_max);
    for px in [
        Vector2::new(0.0, 0.0),
        Vector2::new(37.0, -81.0),
        Vector2::new(100.0, 100.0),
    ] {
        let (o1, d1) = small.true_ray(&px).unwrap();
        let (o2, d2) = large.true_ray(&(px * 3.0)).unwrap();
        assert!((o1 - o2).norm() < 1e-12 && (d1 - d2).norm() < 1e-12);
        // the exact projection inverts the ray
        let x = o2 + d2 * 40.0;
        let (back, dist) = large.project(&x).unwrap();
        assert!(
            (back - px * 3.0).norm() < 1e-6 && dist < 1e-9,
            "{back:?} {dist}"
        );
    }
}

#[test]
fn interpolated_rays_converge_to_the_true_rays() {
    let dev = catadioptric_device();
    println!(
        "marks   | angle max (rad)  median    inner max | origin-to-line max  median    inner max"
    );
    let mut rows = Vec::new();
    for n in [8, 16, 32] {
        let map = dev.ray_map(n, n).unwrap();
        let mut e = interpolation_errors(&dev, &map);
        let r = [
            max(&e.angle_all),
            upper_median(&mut e.angle_all),
            max(&e.angle_inner),
            max(&e.origin_all),
            upper_median(&mut e.origin_all),
            max(&e.origin_inner),
        ];
        println!(
            "{n:>2}x{n:<2}   | {:.3e}  {:.3e}  {:.3e} | {:.3e}  {:.3e}  {:.3e}",
            r[0], r[1], r[2], r[3], r[4], r[5]
        );
        rows.push(r);
    }
    for k in 0..2 {
        let ratio = |c: usize| rows[k][c] / rows[k + 1][c];
        println!(
            "ratio {}->{}: angle max {:.1}, median {:.1}, inner {:.1}; origin max {:.1}, median {:.1}, inner {:.1}",
            [8, 16][k],
            [16, 32][k],
            ratio(0),
            ratio(1),
            ratio(2),
            ratio(3),
            ratio(4),
            ratio(5)
        );
        // Halving h: O(h^4) gives 16x in the interior; the natural end condition's O(h^2) border error still
        // gives 4x on the maximum over the whole grid.
        assert!(ratio(0) > 3.0 && ratio(3) > 3.0, "{:?}", rows);
        assert!(
            ratio(1) > 8.0 && ratio(2) > 8.0 && ratio(5) > 8.0,
            "{:?}",
            rows
        );
    }
    assert!(rows[2][0] < 1e-3 && rows[2][2] < 1e-5, "{:?}", rows[2]);
}

fn random_pose(rng: &mut Rng) -> Pose {
    let rvec = rng.unit_vector() * rng.uniform_in(0.0, 1.0);
    let t = V3::new(
        rng.uniform_in(-50.0, 50.0),
        rng.uniform_in(-50.0, 50.0),
        rng.uniform_in(-50.0, 50.0),
    );
    Pose::new(matrix_from_rvec(&rvec), t)
}

fn random_pixel(rng: &mut Rng, dev: &CatadioptricDevice) -> Vector2<f64> {
    let d = dev.domain;
    Vector2::new(
        rng.uniform_in(d.u_min, d.u_max),
        rng.uniform_in(d.v_min, d.v_max),
    )
}

#[test]
fn gpnp_poses_the_device_from_ray_map_rays() {
    let dev = catadioptric_device();
    let mut rng = Rng::new(2004);
    for n in [16, 32] {
        let map = dev.ray_map(n, n).unwrap();
        let mut rot_errs = Vec::new();
        let mut pos_errs = Vec::new();
        for _ in 0..5 {
            let pose = random_pose(&mut rng);
            let pixels: Vec<Vector2<f64>> = (0..38).map(|_| random_pixel(&mut rng, &dev)).collect();
            let truth = dev.true_rays(&pixels).unwrap();
            let points: Vec<V3> = (0..38)
                .map(|i| {
                    let x = truth.origins[i] + truth.directions[i] * rng.uniform_in(20.0, 200.0);
                    pose.inverse().transform(&x)
                })
                .collect();
            let rays = map.rays(&pixels).unwrap();
            let sol =
                &solve_gpnp(&points, &rays, GpnpMethod::Auto, &GpnpOptions::default()).unwrap()[0];
            rot_errs.push(rotation_angle(&pose.rotation, &sol.pose.rotation));
            pos_errs.push((pose.center() - sol.pose.center()).norm());
        }
        let e = interpolation_errors(&dev, &map);
        let (ang, off) = (max(&e.angle_all), max(&e.origin_all));
        println!(
            "{n}x{n} marks, 38 points at 20-200: rotation error max {:.3e} rad (ray angle error max {ang:.3e}), \
             position error max {:.3e} (origin offset max {off:.3e}, 200 x angle {:.3e})",
            max(&rot_errs),
            max(&pos_errs),
            200.0 * ang
        );
        assert!(max(&rot_errs) < ang, "{rot_errs:?}");
        assert!(max(&pos_errs) < 200.0 * ang + off, "{pos_errs:?}");
    }
}

/// Two devices: A at the world origin, B 20 units along x and slanted by 10 deg (the paper's experiment 2).
fn stereo_pair() -> (Pose, Pose) {
    let pose_a = Pose::identity();
    let r = matrix_from_rvec(&V3::new(0.0, 10f64.to_radians(), 0.0));
    let pose_b = Pose::from_center(r, V3::new(20.0, 0.0, 0.0));
    (pose_a, pose_b)
}

/// World points seen by both devices with their exact pixels in A and B.
fn stereo_points(
    dev: &CatadioptricDevice,
    pose_a: &Pose,
    pose_b: &Pose,
    count: usize,
    rng: &mut Rng,
) -> Vec<(V3, Vector2<f64>, Vector2<f64>)> {
    let mut out = Vec::new();
    let shrink = |p: &Vector2<f64>| p.x.abs() < 90.0 && p.y.abs() < 90.0;
    while out.len() < count {
        let a = random_pixel(rng, dev);
        let (o, d) = dev.true_ray(&a).unwrap();
        let (o, d) = ray_to_world(pose_a, &o, &d);
        let x = o + d * rng.uniform_in(20.0, 100.0);
        if let Some((b, dist)) = dev.project(&pose_b.transform(&x)) {
            if dist < 1e-9 && shrink(&a) && shrink(&b) {
                out.push((x, a, b));
            }
        }
    }
    out
}

#[test]
fn stereo_triangulation_and_matching_curves_on_a_catadioptric_pair() {
    let dev = catadioptric_device();
    let (pose_a, pose_b) = stereo_pair();
    let mut rng = Rng::new(62);
    let pts = stereo_points(&dev, &pose_a, &pose_b, 10, &mut rng);
    for n in [16, 32] {
        let map = dev.ray_map(n, n).unwrap();
        let e = interpolation_errors(&dev, &map);
        let ang = max(&e.angle_all);
        let pa: Vec<Vector2<f64>> = pts.iter().map(|p| p.1).collect();
        let pb: Vec<Vector2<f64>> = pts.iter().map(|p| p.2).collect();
        let tri = triangulate(
            &map.rays(&pa).unwrap(),
            &pose_a,
            &map.rays(&pb).unwrap(),
            &pose_b,
        )
        .unwrap();
        let point_errs: Vec<f64> = tri
            .iter()
            .zip(&pts)
            .map(|(t, p)| (t.point - p.0).norm())
            .collect();
        let resid: Vec<f64> = tri.iter().flat_map(|t| t.residuals.clone()).collect();
        assert!(tri.iter().all(|t| t.in_front && !t.near_parallel));
        // Exact rays triangulate exactly.
        let exact = triangulate(
            &dev.true_rays(&pa).unwrap(),
            &pose_a,
            &dev.true_rays(&pb).unwrap(),
            &pose_b,
        )
        .unwrap();
        for (t, p) in exact.iter().zip(&pts) {
            assert!(
                (t.point - p.0).norm() < 1e-7,
                "{:?}",
                (t.point - p.0).norm()
            );
        }
        // Matching curves.
        let options = MatchingCurveOptions {
            depth_min: 5.0,
            depth_max: 500.0,
            samples: 400,
            tolerance: 1e-6,
        };
        let mut curve_dists = Vec::new();
        let mut vertices = Vec::new();
        for p in &pts {
            let (o, d) = map.ray(&p.1).unwrap();
            let curve =
                matching_curve(ray_to_world(&pose_a, &o, &d), &map, &pose_b, &options).unwrap();
            vertices.push(curve.len());
            curve_dists.push(distance_to_matching_curve(&p.2, &curve));
        }
        println!(
            "{n}x{n} marks, 10 points at 20-100, baseline 20: triangulation error max {:.3e} median {:.3e}, \
             ray residual max {:.3e}; matching-curve distance max {:.3e} px median {:.3e} px ({}-{} vertices); \
             ray angle error max {ang:.3e} rad",
            max(&point_errs),
            upper_median(&mut point_errs.clone()),
            max(&resid),
            max(&curve_dists),
            upper_median(&mut curve_dists.clone()),
            vertices.iter().min().unwrap(),
            vertices.iter().max().unwrap(),
        );
        // A ray angle error of `ang` moves a point at 100 by about 100 ang across, which the baseline of 20
        // turns into a depth error of up to about 100 / 20 times that.
        assert!(max(&point_errs) < 5.0 * 100.0 * ang * 5.0, "{point_errs:?}");
        // 500 px per radian of the camera; the mirror's curvature magnifies angles by a few times.
        assert!(
            max(&curve_dists) < 500.0 * ang * 10.0 + 1e-3,
            "{curve_dists:?}"
        );
        assert!(max(&curve_dists) < 0.5, "{curve_dists:?}");
    }
}

#[test]
fn ray_map_rejects_bad_input() {
    let dev = catadioptric_device();
    let us: Vec<f64> = (0..5).map(|i| -100.0 + 50.0 * i as f64).collect();
    let (inner, outer) = dev.calibration_marks(&us, &us).unwrap();
    let ok = RayMap::new(us.clone(), us.clone(), inner.clone(), outer.clone()).unwrap();
    let err = ok
        .rays(&[Vector2::new(0.0, 0.0), Vector2::new(150.0, 0.0)])
        .unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(err.to_string().contains("pixel 1 = (150, 0)"), "{err}");
    let e = |r: resect_core::Result<RayMap>| r.unwrap_err().to_string();
    assert!(e(RayMap::new(
        us[..3].to_vec(),
        us.clone(),
        inner.clone(),
        outer.clone()
    ))
    .contains("at least 4"));
    let mut bad_u = us.clone();
    bad_u[2] = bad_u[1];
    assert!(
        e(RayMap::new(bad_u, us.clone(), inner.clone(), outer.clone()))
            .contains("strictly increasing")
    );
    assert!(e(RayMap::new(
        us.clone(),
        us.clone(),
        inner[..24].to_vec(),
        outer.clone()
    ))
    .contains("24 marks"));
    let mut nan = inner.clone();
    nan[7].x = f64::NAN;
    assert!(e(RayMap::new(us.clone(), us.clone(), nan, outer.clone())).contains("inner[7]"));
    let mut same = outer.clone();
    same[3] = inner[3];
    assert!(e(RayMap::new(us.clone(), us.clone(), inner.clone(), same)).contains("mark 3"));
}

#[test]
fn triangulation_flags_parallel_rays() {
    use resect_core::triangulation::stereo::triangulate_many;
    let d = V3::new(0.0, 0.0, 1.0);
    let err = triangulate_many(&[(V3::zeros(), d), (V3::new(1.0, 0.0, 0.0), -d)]).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Degenerate);
    let near = triangulate_many(&[
        (V3::zeros(), d),
        (V3::new(1.0, 0.0, 0.0), V3::new(-1e-4, 0.0, 1.0)),
    ])
    .unwrap();
    assert!(near.near_parallel);
    // Three rays through (1, 2, 3).
    let x = V3::new(1.0, 2.0, 3.0);
    let origins = [V3::zeros(), V3::new(5.0, 0.0, 0.0), V3::new(0.0, -4.0, 1.0)];
    let lines: Vec<(V3, V3)> = origins.iter().map(|o| (*o, x - o)).collect();
    let t = triangulate_many(&lines).unwrap();
    assert!((t.point - x).norm() < 1e-12 && max(&t.residuals) < 1e-12 && t.in_front);
    assert!(triangulate_many(&lines[..1]).is_err());
}
