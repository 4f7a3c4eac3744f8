//! The batched unprojection of every distortion model (`Camera::unproject_all`): exact round trips over whole
//! images up to the corners, strong distortion included; the same bearings as the per-point solver of each model
//! and the same errors where the distortion is not invertible; the batched iteration serving every pixel of the
//! image; the invertible disc of a distortion; distortion-free cameras unprojected as pinholes.

use nalgebra::{Matrix2, Vector2};
use resect_core::camera::distortion::MAX_INVERTIBLE_RADIUS;
use resect_core::camera::{
    checked_unproject, BrownDistortion, Camera, CameraModel, ImageSize, Model, Photogrammetric,
    UnprojectAll,
};

/// Cameras of every distortion model (OpenCV with 5 and 8 coefficients, thin prism, the COLMAP radial-tangential
/// models, fisheye, photogrammetric), a few with strong distortion whose image corners lie close to the fold.
fn cameras() -> Vec<(&'static str, Camera)> {
    let colmap = |model: &str, params: &[f64], w: u32, h: u32| {
        Camera::colmap(model, params, w, h).unwrap_or_else(|e| panic!("{model}: {e}"))
    };
    let opencv = |dist: &[f64], w: u32, h: u32| {
        let (cx, cy) = (f64::from(w) / 2.0 - 0.3, f64::from(h) / 2.0 + 0.2);
        Camera::opencv(1000.0, 1004.0, cx, cy, dist)
            .and_then(|c| c.with_image_size(w, h))
            .unwrap()
    };
    let photogrammetric = |model: Photogrammetric| Camera::photogrammetric(model).unwrap();
    vec![
        (
            "opencv 5",
            opencv(&[-0.28, 0.07, 1e-3, -5e-4, 1e-3], 1920, 1080),
        ),
        (
            "opencv 8 (rational)",
            opencv(
                &[0.9, -0.1, 4e-4, -3e-4, 0.002, 1.2, 0.05, 0.001],
                1280,
                960,
            ),
        ),
        (
            "opencv k1 = -0.3, corners near the fold",
            opencv(&[-0.3, 0.0, 0.0, 0.0], 1000, 900),
        ),
        (
            "opencv k1 = -0.3 with decentering",
            opencv(&[-0.3, 0.02, 2e-3, -1.5e-3, 0.0], 1000, 900),
        ),
        (
            "opencv k1 = +0.3",
            opencv(&[0.3, 0.1, 0.0, 0.0, 0.02], 1600, 1200),
        ),
        (
            "SIMPLE_RADIAL",
            colmap("SIMPLE_RADIAL", &[1000.0, 640.0, 480.0, -0.1], 1280, 960),
        ),
        (
            "RADIAL",
            colmap("RADIAL", &[1100.0, 640.0, 480.0, -0.12, 0.03], 1280, 960),
        ),
        (
            "OPENCV",
            colmap(
                "OPENCV",
                &[1000.0, 1002.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4],
                1280,
                960,
            ),
        ),
        (
            "FULL_OPENCV",
            colmap(
                "FULL_OPENCV",
                &[
                    900.0, 905.0, 640.0, 480.0, 0.4, -0.05, 3e-4, 2e-4, 0.01, 0.6, 0.02, 0.001,
                ],
                1280,
                960,
            ),
        ),
        (
            "OPENCV_FISHEYE",
            colmap(
                "OPENCV_FISHEYE",
                &[420.0, 421.0, 640.0, 512.0, 0.05, -0.01, 0.002, -0.0005],
                1280,
                1024,
            ),
        ),
        (
            "fisheye, negative coefficients",
            colmap(
                "OPENCV_FISHEYE",
                &[480.0, 480.0, 640.0, 480.0, -0.013, -0.0039, 0.0015, -0.0003],
                1280,
                960,
            ),
        ),
        ("crane", photogrammetric(Photogrammetric::crane_paper())),
        (
            "photogrammetric with thin prism",
            photogrammetric(
                Photogrammetric::new(24.0, 0.0039, 6000, 4000)
                    .with_pixel_size(0.0039, 0.0041)
                    .with_principal_point(-0.12, 0.08)
                    .with_radial(-0.15, 0.09)
                    .with_decentering(2e-4, -1e-4)
                    .with_thin_prism(5e-5, -7e-5),
            ),
        ),
    ]
}

/// `n` x `n` pixels from corner to corner of the image, the outer pixel corners included.
fn image_grid(size: ImageSize, n: usize) -> Vec<Vector2<f64>> {
    let (w, h) = (f64::from(size.width), f64::from(size.height));
    let at = |i: usize| i as f64 / (n - 1) as f64;
    (0..n * n)
        .map(|k| Vector2::new(-0.5 + at(k / n) * w, -0.5 + at(k % n) * h))
        .collect()
}

/// The Brown distortion and its invertible radius of a camera that has one.
fn brown(cam: &Camera) -> Option<(BrownDistortion, f64)> {
    match cam.model() {
        Model::OpenCv(m) => Some((m.distortion(), m.prepare())),
        Model::Photogrammetric(m) => Some((m.distortion(), m.prepare())),
        _ => None,
    }
}

/// The distorted normalized coordinates of pixels, for the Brown models.
fn distorted(cam: &Camera, pixels: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    pixels
        .iter()
        .map(|p| match cam.model() {
            Model::OpenCv(m) => m.pinhole().normalized_from_pixel(p),
            Model::Photogrammetric(m) => {
                let mm = m.image_mm_from_pixel(p);
                Vector2::new(mm.x - m.dx_mm, mm.y - m.dy_mm) / m.focal_mm
            }
            _ => unreachable!("a Brown model"),
        })
        .collect()
}

#[test]
fn round_trips_are_exact_over_whole_images_and_agree_with_the_per_point_solver() {
    for (name, cam) in cameras() {
        let pixels = image_grid(cam.image_size().unwrap(), 101);
        let bearings = cam
            .unproject_all(&pixels)
            .unwrap_or_else(|(i, e)| panic!("{name}: pixel {:?}: {e:?}", pixels[i]));
        let (mut worst_px, mut worst_bearing): (f64, f64) = (0.0, 0.0);
        for (pixel, bearing) in pixels.iter().zip(&bearings) {
            assert!((bearing.norm() - 1.0).abs() < 1e-14, "{name}: not unit");
            let back = cam
                .project(&(bearing * 3.0))
                .unwrap_or_else(|| panic!("{name}: {pixel:?} not imaged"));
            worst_px = worst_px.max((back - pixel).norm());
            let reference = checked_unproject(cam.model(), pixel)
                .unwrap_or_else(|e| panic!("{name}: per point {pixel:?}: {e:?}"));
            worst_bearing = worst_bearing.max((bearing - reference).norm());
        }
        assert!(worst_px < 1e-10, "{name}: worst round trip {worst_px:e} px");
        assert!(
            worst_bearing < 1e-12,
            "{name}: {worst_bearing:e} from the per-point solver"
        );
    }
}

#[test]
fn the_batched_iteration_settles_every_pixel_of_the_image() {
    // no pixel of these images goes to the per-point solver
    for (name, cam) in cameras() {
        let Some((distortion, radius)) = brown(&cam) else {
            continue;
        };
        let pixels = image_grid(cam.image_size().unwrap(), 101);
        let (_, unsettled) = distortion.undistort_all(radius, &distorted(&cam, &pixels));
        assert!(
            unsettled.is_empty(),
            "{name}: {} of {} pixels unsettled, the first {:?}",
            unsettled.len(),
            pixels.len(),
            pixels[unsettled[0]]
        );
    }
}

/// Strong distortions with a fold, unprojected over a grid reaching twice beyond the image.
fn folding_cameras() -> Vec<(&'static str, Camera)> {
    let opencv = |dist: &[f64]| {
        Camera::opencv(1000.0, 1000.0, 959.5, 539.5, dist)
            .and_then(|c| c.with_image_size(1920, 1080))
            .unwrap()
    };
    let strong = Photogrammetric {
        k1: -1.5,
        ..Photogrammetric::crane_paper()
    };
    vec![
        ("k1 = -0.5", opencv(&[-0.5, 0.0, 0.0, 0.0])),
        ("k1 = -0.3", opencv(&[-0.3, 0.0, 0.0, 0.0])),
        ("k1 = -0.3, k2 = 0.02", opencv(&[-0.3, 0.02, 0.0, 0.0])),
        ("tangential", opencv(&[-0.3, 0.0, 0.02, -0.03, 0.0])),
        (
            "rational",
            opencv(&[-0.4, 0.0, 1e-3, 0.0, 0.0, 0.2, 0.0, 0.0]),
        ),
        (
            "fisheye",
            Camera::fisheye(420.0, 421.0, 639.5, 511.5, [0.05, -0.01, 0.002, -0.0005])
                .and_then(|c| c.with_image_size(1280, 1024))
                .unwrap(),
        ),
        (
            "photogrammetric k1 = -1.5",
            Camera::photogrammetric(strong).unwrap(),
        ),
    ]
}

#[test]
fn beyond_the_fold_the_errors_are_those_of_the_per_point_solver() {
    for (name, cam) in folding_cameras() {
        let size = cam.image_size().unwrap();
        let (w, h) = (f64::from(size.width), f64::from(size.height));
        let pixels: Vec<Vector2<f64>> = (0..121 * 121)
            .map(|k| {
                let (i, j) = ((k / 121) as f64 / 60.0 - 1.0, (k % 121) as f64 / 60.0 - 1.0);
                Vector2::new(w * (0.5 + 1.5 * i), h * (0.5 + 1.5 * j))
            })
            .collect();
        let (mut failed, mut solved) = (0, 0);
        for pixel in &pixels {
            let batched = cam.unproject_all(std::slice::from_ref(pixel));
            match (batched, checked_unproject(cam.model(), pixel)) {
                (Ok(b), Ok(r)) => {
                    assert!((b[0] - r).norm() < 1e-10, "{name}: {pixel:?}");
                    solved += 1;
                }
                (Err((_, e)), Err(r)) => {
                    assert_eq!(e, r, "{name}: {pixel:?}");
                    failed += 1;
                }
                (b, r) => panic!("{name}: {pixel:?}: batched {b:?}, per point {r:?}"),
            }
        }
        assert!(failed > 0 && solved > 0, "{name}: {failed} failed");
        // a whole batch stops at the first pixel the per-point solver refuses, with its error
        let first = pixels
            .iter()
            .enumerate()
            .find_map(|(i, p)| checked_unproject(cam.model(), p).err().map(|e| (i, e)));
        assert_eq!(cam.unproject_all(&pixels).err(), first, "{name}");
    }
}

/// The smallest eigenvalue of the symmetric part of the distortion's Jacobian at `n`.
fn symmetric_part_min_eigenvalue(d: &BrownDistortion, n: Vector2<f64>) -> f64 {
    let (_, j): (_, Matrix2<f64>) = d.distort_with_jacobian(&n).expect("imaged");
    let s = (j + j.transpose()) * 0.5;
    let (mean, half_gap) = (
        0.5 * s.trace(),
        (0.25 * (s.m11 - s.m22).powi(2) + s.m12 * s.m12).sqrt(),
    );
    mean - half_gap
}

#[test]
fn the_invertible_disc_of_a_radial_distortion_ends_at_its_fold() {
    // x (1 + k1 x²) turns back at x = 1 / sqrt(-3 k1)
    for k1 in [-0.5, -0.3, -0.1, -1e-3] {
        let d = BrownDistortion {
            k1,
            ..Default::default()
        };
        let fold = 1.0 / (-3.0 * k1).sqrt();
        let radius = d.invertible_radius();
        assert!(
            radius < fold && radius > fold * (1.0 - 1e-8),
            "k1 = {k1}: {radius} vs {fold}"
        );
    }
    // monotonic everywhere: no end
    for (k1, k2) in [(0.2, 0.05), (-0.3, 0.1), (0.0, 0.0)] {
        let d = BrownDistortion {
            k1,
            k2,
            ..Default::default()
        };
        assert_eq!(d.invertible_radius(), f64::INFINITY, "{k1} {k2}");
    }
    // with k2 and k3, against a fine scan of d(r R)/dr
    let d = BrownDistortion {
        k1: -0.25,
        k2: 0.08,
        k3: -0.02,
        ..Default::default()
    };
    let slope = |r: f64| {
        let s = r * r;
        1.0 + 3.0 * d.k1 * s + 5.0 * d.k2 * s * s + 7.0 * d.k3 * s * s * s
    };
    let scanned = (1..1_000_000)
        .map(|i| i as f64 * 5e-6)
        .find(|&r| slope(r) <= 0.0)
        .expect("a fold");
    let radius = d.invertible_radius();
    assert!((radius - scanned).abs() < 1e-5, "{radius} vs {scanned}");
    // a distortion with decentering terms is served up to MAX_INVERTIBLE_RADIUS at most
    let decentering = BrownDistortion {
        p1: 1e-3,
        ..Default::default()
    };
    let radius = decentering.invertible_radius();
    assert!(radius < MAX_INVERTIBLE_RADIUS && radius > MAX_INVERTIBLE_RADIUS * (1.0 - 1e-8));
    // a rational denominator that vanishes ends the disc too
    let pole = BrownDistortion {
        k1: 0.1,
        k4: -0.5,
        ..Default::default()
    };
    assert!(pole.invertible_radius() <= 2f64.sqrt());
}

#[test]
fn inside_the_invertible_disc_the_symmetric_part_of_the_jacobian_is_positive_definite() {
    let distortions = [
        BrownDistortion {
            k1: -0.21,
            k2: 0.04,
            k3: 0.003,
            k4: 0.12,
            k5: -0.01,
            k6: 0.002,
            p1: 1.1e-3,
            p2: -6e-4,
            s1: 2e-4,
            s2: -1e-5,
            s3: -3e-4,
            s4: 2e-5,
        },
        BrownDistortion {
            k1: -0.3,
            p1: 0.02,
            p2: -0.03,
            ..Default::default()
        },
        BrownDistortion {
            k1: -0.4,
            k4: 0.2,
            p1: 1e-3,
            ..Default::default()
        },
    ];
    for d in distortions {
        let radius = d.invertible_radius();
        assert!(radius.is_finite() && radius > 0.3, "{d:?}: {radius}");
        assert_positive_definite_inside(&d, radius);
    }
    // decentering so strong that its bound at the edge exceeds the radial eigenvalues at the centre: no disc
    let strong = BrownDistortion {
        p1: 0.03,
        p2: -0.03,
        ..Default::default()
    };
    assert_eq!(strong.invertible_radius(), 0.0);
}

/// At points spread over the disc of `radius`, the symmetric part of the Jacobian is positive definite and the
/// per-point branch check holds; `radius` is no larger than the radial part's own disc.
fn assert_positive_definite_inside(d: &BrownDistortion, radius: f64) {
    let radial = BrownDistortion {
        p1: 0.0,
        p2: 0.0,
        s1: 0.0,
        s2: 0.0,
        s3: 0.0,
        s4: 0.0,
        ..*d
    };
    assert!(radius <= radial.invertible_radius(), "{d:?}");
    for i in 1..=200 {
        for a in 0..72 {
            let angle = f64::from(a) * 5f64.to_radians();
            let r = radius * f64::from(i) / 200.0;
            let n = Vector2::new(r * angle.cos(), r * angle.sin());
            assert!(
                symmetric_part_min_eigenvalue(d, n) > 0.0,
                "{d:?}: at {n:?} inside {radius}"
            );
            assert!(d.is_on_central_branch(&n), "{d:?}: {n:?}");
        }
    }
}

#[test]
fn cameras_without_distortion_are_unprojected_as_pinholes() {
    let opencv = Camera::opencv(800.0, 810.0, 320.0, 240.0, &[0.0; 5]).unwrap();
    let simple_radial =
        Camera::colmap("SIMPLE_RADIAL", &[800.0, 320.0, 240.0, 0.0], 640, 480).unwrap();
    let photogrammetric = Camera::photogrammetric(
        Photogrammetric::new(24.0, 0.004, 640, 480).with_principal_point(0.1, -0.2),
    )
    .unwrap();
    for (name, cam) in [
        ("opencv", opencv),
        ("SIMPLE_RADIAL", simple_radial),
        ("photogrammetric", photogrammetric),
    ] {
        let pinhole = cam
            .as_pinhole()
            .unwrap_or_else(|| panic!("{name}: a pinhole"));
        let pixels = image_grid(
            ImageSize {
                width: 640,
                height: 480,
            },
            21,
        );
        let bearings = cam.unproject_all(&pixels).unwrap();
        assert_eq!(
            bearings,
            pinhole.unproject_all(&(), &pixels).unwrap(),
            "{name}"
        );
        for (p, b) in pixels.iter().zip(&bearings) {
            assert!((cam.project(b).unwrap() - p).norm() < 1e-9, "{name}: {p:?}");
            let reference = checked_unproject(cam.model(), p).unwrap();
            assert!((b - reference).norm() < 1e-14, "{name}: {p:?}");
        }
    }
    // any coefficient makes it a distorted camera
    let barely = Camera::opencv(800.0, 810.0, 320.0, 240.0, &[0.0, 0.0, 1e-9, 0.0]).unwrap();
    assert!(barely.as_pinhole().is_none());
}
