//! Camera models: round trips over whole images, analytic Jacobians, non-invertible distortion, COLMAP
//! constructors, validation, rigs, and the registry of models (every registered model through its parameters,
//! COLMAP and the fuzz targets).

#[path = "../../../fuzz/bodies.rs"]
#[allow(dead_code)]
mod bodies;

use nalgebra::{Matrix2x3, Vector2, Vector3};
use resect_core::camera::{
    checked_unproject, Camera, CameraModel, Fisheye, ImageSize, Model, OpenCv, Photogrammetric,
    Pinhole, Rig, Source, UnprojectError, COLMAP_MODELS, MODELS,
};
use resect_core::pose::matrix_from_rvec;
use resect_core::rng::Rng;
use resect_core::{ErrorKind, Pose};

fn opencv_polynomial() -> Camera {
    Camera::opencv(
        1000.0,
        1005.0,
        959.3,
        541.2,
        &[-0.28, 0.07, 1e-3, -5e-4, 1e-3],
    )
    .unwrap()
    .with_image_size(1920, 1080)
    .unwrap()
}

fn opencv_rational() -> Camera {
    Camera::opencv(
        900.0,
        900.0,
        640.5,
        479.5,
        &[0.9, -0.1, 4e-4, -3e-4, 0.002, 1.2, 0.05, 0.001],
    )
    .unwrap()
    .with_image_size(1280, 960)
    .unwrap()
}

fn fisheye_wide() -> Camera {
    // The image corners are about 113 degrees from the axis: beyond the hemisphere.
    Camera::fisheye(420.0, 421.0, 639.5, 511.5, [0.05, -0.01, 0.002, -0.0005])
        .unwrap()
        .with_image_size(1280, 1024)
        .unwrap()
}

fn crane() -> Camera {
    Camera::photogrammetric(Photogrammetric::crane_paper()).unwrap()
}

fn photogrammetric_full() -> Camera {
    let model = Photogrammetric::new(24.0, 0.0039, 6000, 4000)
        .with_pixel_size(0.0039, 0.0041)
        .with_principal_point(-0.12, 0.08)
        .with_radial(-0.15, 0.09)
        .with_decentering(2e-4, -1e-4)
        .with_thin_prism(5e-5, -7e-5);
    Camera::photogrammetric(model).unwrap()
}

fn pinhole_skewed() -> Camera {
    Camera::pinhole(800.0, 810.0, 320.0, 240.0, 1.5)
        .unwrap()
        .with_image_size(640, 480)
        .unwrap()
}

fn opencv_thin_prism_tilted() -> Camera {
    Camera::opencv(
        1000.0,
        1004.0,
        640.3,
        480.7,
        &[
            -0.25, 0.06, 8e-4, -4e-4, 2e-3, 0.01, -0.002, 3e-4, 1.5e-3, -4e-4, -1e-3, 2e-4, 0.02,
            -0.015,
        ],
    )
    .unwrap()
    .with_image_size(1280, 960)
    .unwrap()
}

/// A camera of a registered model from its parameters, with an image size.
fn sized(model: &str, params: &[f64], width: u32, height: u32) -> Camera {
    Camera::from_params(model, params, Some(ImageSize { width, height })).unwrap()
}

fn all_cameras() -> Vec<(&'static str, Camera)> {
    vec![
        ("opencv polynomial", opencv_polynomial()),
        ("opencv rational", opencv_rational()),
        ("opencv thin prism tilted", opencv_thin_prism_tilted()),
        ("fisheye wide", fisheye_wide()),
        ("crane", crane()),
        ("photogrammetric full", photogrammetric_full()),
        ("pinhole skewed", pinhole_skewed()),
        // FOV of a Tango-like wide lens: the image corners about 70 degrees from the axis
        (
            "fov",
            sized("fov", &[330.0, 331.0, 319.4, 239.6, 0.93], 640, 480),
        ),
        (
            "division barrel",
            sized("division", &[600.0, 601.0, 639.5, 479.5, -0.25], 1280, 960),
        ),
        (
            "division pincushion",
            sized("division", &[900.0, 900.0, 639.5, 479.5, 0.08], 1280, 960),
        ),
        (
            "thin prism fisheye",
            sized(
                "thin_prism_fisheye",
                &[
                    280.0, 281.0, 319.5, 239.5, 0.04, -0.006, 3e-4, -2e-4, 5e-4, -5e-5, 4e-4, -3e-4,
                ],
                640,
                480,
            ),
        ),
        (
            "eucm",
            sized("eucm", &[600.0, 601.0, 639.5, 479.5, 0.63, 1.04], 1280, 960),
        ),
        (
            "rad tan thin prism fisheye",
            sized(
                "rad_tan_thin_prism_fisheye",
                &[
                    241.0, 241.5, 319.5, 239.5, 0.03, -0.006, 0.001, -1e-4, 1e-5, -1e-6, 3e-4,
                    -2e-4, 1e-3, -2e-4, -5e-4, 1e-4,
                ],
                640,
                480,
            ),
        ),
    ]
}

/// `n` x `n` pixels from corner to corner of the image, the outer pixel corners included.
fn image_grid(size: ImageSize, n: usize) -> Vec<Vector2<f64>> {
    let (w, h) = (f64::from(size.width), f64::from(size.height));
    let mut grid = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let s = i as f64 / (n - 1) as f64;
            let t = j as f64 / (n - 1) as f64;
            grid.push(Vector2::new(-0.5 + s * w, -0.5 + t * h));
        }
    }
    grid
}

#[test]
fn unproject_then_project_is_exact_over_the_whole_image() {
    for (name, cam) in all_cameras() {
        let mut worst: f64 = 0.0;
        for pixel in image_grid(cam.image_size().unwrap(), 61) {
            let bearing = cam
                .unproject(&pixel)
                .unwrap_or_else(|e| panic!("{name}: {pixel:?} {e:?}"));
            assert!(
                (bearing.norm() - 1.0).abs() < 1e-14,
                "{name}: bearing not unit"
            );
            let back = cam
                .project(&(bearing * 7.5))
                .unwrap_or_else(|| panic!("{name}: {pixel:?} not imaged"));
            worst = worst.max((back - pixel).norm());
        }
        assert!(worst < 1e-9, "{name}: worst round trip error {worst:e} px");
    }
}

#[test]
fn project_then_unproject_recovers_the_bearing() {
    for (name, cam) in all_cameras() {
        let size = cam.image_size().unwrap();
        let mut rng = Rng::new(7);
        for _ in 0..500 {
            // A bearing whose pixel is on the image.
            let pixel = Vector2::new(
                rng.uniform_in(0.0, f64::from(size.width) - 1.0),
                rng.uniform_in(0.0, f64::from(size.height) - 1.0),
            );
            let bearing = cam.unproject(&pixel).unwrap();
            let point = bearing * rng.uniform_in(0.5, 50.0);
            let again = cam.unproject(&cam.project(&point).unwrap()).unwrap();
            assert!(
                (again - bearing).norm() < 1e-11,
                "{name}: {pixel:?}: {:e}",
                (again - bearing).norm()
            );
        }
    }
}

fn central_difference(cam: &Camera, p: &Vector3<f64>) -> Matrix2x3<f64> {
    let h = 1e-6 * p.norm();
    let mut j = Matrix2x3::zeros();
    for c in 0..3 {
        let mut e = Vector3::zeros();
        e[c] = h;
        let d = (cam.project(&(p + e)).unwrap() - cam.project(&(p - e)).unwrap()) / (2.0 * h);
        j.set_column(c, &d);
    }
    j
}

#[test]
fn analytic_jacobians_match_central_differences() {
    for (name, cam) in all_cameras() {
        let size = cam.image_size().unwrap();
        let mut rng = Rng::new(11);
        for _ in 0..200 {
            let pixel = Vector2::new(
                rng.uniform_in(0.0, f64::from(size.width) - 1.0),
                rng.uniform_in(0.0, f64::from(size.height) - 1.0),
            );
            let point = cam.unproject(&pixel).unwrap() * rng.uniform_in(0.5, 20.0);
            let (projected, analytic) = cam.project_with_jacobian(&point).unwrap();
            assert!(
                (projected - cam.project(&point).unwrap()).norm() < 1e-12,
                "{name}"
            );
            let numeric = central_difference(&cam, &point);
            let error = (analytic - numeric).norm() / analytic.norm();
            assert!(
                error < 1e-6,
                "{name}: relative Jacobian error {error:e} at {point:?}"
            );
        }
    }
}

#[test]
fn fisheye_jacobian_on_and_near_the_axis_and_behind_the_image_plane() {
    let cam = fisheye_wide();
    for p in [
        Vector3::new(1e-12, -2e-12, 3.0),
        Vector3::new(1e-5, 2e-5, 1.0),
        Vector3::new(0.3, -0.2, 1e-9),
        Vector3::new(1.0, 0.5, -0.3),
    ] {
        let (_, analytic) = cam.project_with_jacobian(&p).unwrap();
        let numeric = central_difference(&cam, &p);
        let error = (analytic - numeric).norm() / analytic.norm();
        assert!(error < 1e-6, "relative Jacobian error {error:e} at {p:?}");
    }
}

/// Over a grid reaching far outside the image, every unprojection either fails with `NoConvergence` or gives a
/// bearing that re-projects onto the pixel; some must fail.
fn assert_no_wrong_bearings(name: &str, cam: &Camera, extent: f64) {
    let size = cam.image_size().unwrap();
    let (w, h) = (f64::from(size.width), f64::from(size.height));
    let mut failures = 0;
    for i in 0..81 {
        for j in 0..81 {
            let pixel = Vector2::new(
                w * 0.5 + extent * w * (i as f64 / 40.0 - 1.0),
                h * 0.5 + extent * h * (j as f64 / 40.0 - 1.0),
            );
            match cam.unproject(&pixel) {
                Ok(bearing) => {
                    let back = cam
                        .project(&bearing)
                        .unwrap_or_else(|| panic!("{name}: {pixel:?} not imaged"));
                    assert!(
                        (back - pixel).norm() < 1e-6,
                        "{name}: {pixel:?} -> {back:?}"
                    );
                }
                Err(e) => {
                    assert_eq!(e, UnprojectError::NoConvergence, "{name}");
                    failures += 1;
                }
            }
        }
    }
    assert!(
        failures > 0,
        "{name}: the grid should reach where the distortion is not invertible"
    );
}

#[test]
fn non_invertible_distortion_gives_no_convergence_not_a_wrong_bearing() {
    // x (1 - 0.5 r²) turns back at r = 0.816, radius 0.544: about 544 px from the centre.
    let opencv = Camera::opencv(1000.0, 1000.0, 959.5, 539.5, &[-0.5, 0.0, 0.0, 0.0]).unwrap();
    let opencv = opencv.with_image_size(1920, 1080).unwrap();
    assert_eq!(
        opencv.unproject(&Vector2::new(959.5 + 700.0, 539.5)),
        Err(UnprojectError::NoConvergence)
    );
    assert_eq!(
        opencv.unproject(&Vector2::new(4000.0, -3000.0)),
        Err(UnprojectError::NoConvergence)
    );
    assert_no_wrong_bearings("opencv k1 = -0.5", &opencv, 1.5);

    let tangential =
        Camera::opencv(1000.0, 1000.0, 959.5, 539.5, &[-0.3, 0.0, 0.02, -0.03, 0.0]).unwrap();
    assert_no_wrong_bearings(
        "opencv tangential",
        &tangential.with_image_size(1920, 1080).unwrap(),
        2.0,
    );

    assert_no_wrong_bearings("fisheye wide", &fisheye_wide(), 1.5);

    let strong = Photogrammetric {
        k1: -1.5,
        ..Photogrammetric::crane_paper()
    };
    assert_no_wrong_bearings(
        "photogrammetric k1 = -1.5",
        &Camera::photogrammetric(strong).unwrap(),
        1.5,
    );

    assert_no_wrong_bearings("crane", &crane(), 6.0);
}

#[test]
fn not_finite_pixels_are_rejected() {
    for (name, cam) in all_cameras() {
        assert_eq!(
            cam.unproject(&Vector2::new(f64::NAN, 1.0)),
            Err(UnprojectError::NotFinite),
            "{name}"
        );
        assert_eq!(
            cam.unproject(&Vector2::new(1.0, f64::INFINITY)),
            Err(UnprojectError::NotFinite),
            "{name}"
        );
        assert!(
            cam.project(&Vector3::new(f64::NAN, 0.0, 1.0)).is_none(),
            "{name}"
        );
        assert!(
            cam.project(&Vector3::new(0.0, 0.0, 0.0)).is_none(),
            "{name}"
        );
    }
}

#[test]
fn colmap_models_map_to_ours_with_the_half_pixel_shift() {
    let cam = Camera::colmap("SIMPLE_PINHOLE", &[500.0, 320.0, 240.0], 640, 480).unwrap();
    assert_eq!(
        cam.model(),
        &Model::Pinhole(Pinhole::new(500.0, 500.0, 319.5, 239.5))
    );
    assert_eq!(
        cam.image_size(),
        Some(ImageSize {
            width: 640,
            height: 480
        })
    );

    let cam = Camera::colmap("PINHOLE", &[500.0, 510.0, 320.0, 240.0], 640, 480).unwrap();
    assert_eq!(
        cam.model(),
        &Model::Pinhole(Pinhole::new(500.0, 510.0, 319.5, 239.5))
    );
    assert_eq!(cam.model_name(), "pinhole");
    assert_eq!(cam.params(), vec![500.0, 510.0, 319.5, 239.5, 0.0]);

    let cam = Camera::colmap("SIMPLE_RADIAL", &[500.0, 320.0, 240.0, -0.1], 640, 480).unwrap();
    let expected = OpenCv::new(
        500.0,
        500.0,
        319.5,
        239.5,
        [-0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(cam.model(), &Model::OpenCv(expected));

    let cam = Camera::colmap("RADIAL", &[500.0, 320.0, 240.0, -0.1, 0.02], 640, 480).unwrap();
    let expected = OpenCv::new(
        500.0,
        500.0,
        319.5,
        239.5,
        [-0.1, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(cam.model(), &Model::OpenCv(expected));

    let p = [500.0, 510.0, 320.0, 240.0, -0.1, 0.02, 1e-3, -2e-3];
    let cam = Camera::colmap("OPENCV", &p, 640, 480).unwrap();
    let expected = OpenCv::new(
        500.0,
        510.0,
        319.5,
        239.5,
        [-0.1, 0.02, 1e-3, -2e-3, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(cam.model(), &Model::OpenCv(expected));
    assert_eq!(cam.model_name(), "opencv");
    assert_eq!(cam.to_colmap(), Some(("OPENCV", p.to_vec())));

    let p = [
        500.0, 510.0, 320.0, 240.0, -0.1, 0.02, 1e-3, -2e-3, 0.01, 0.2, 0.03, 0.004,
    ];
    let cam = Camera::colmap("FULL_OPENCV", &p, 640, 480).unwrap();
    let expected = OpenCv::new(
        500.0,
        510.0,
        319.5,
        239.5,
        [-0.1, 0.02, 1e-3, -2e-3, 0.01, 0.2, 0.03, 0.004],
    );
    assert_eq!(cam.model(), &Model::OpenCv(expected));
    assert_eq!(cam.to_colmap(), Some(("FULL_OPENCV", p.to_vec())));

    let p = [300.0, 301.0, 320.0, 240.0, 0.05, -0.01, 0.002, -0.0005];
    let cam = Camera::colmap("opencv_fisheye", &p, 640, 480).unwrap();
    let expected = Fisheye::new(300.0, 301.0, 319.5, 239.5, [0.05, -0.01, 0.002, -0.0005]);
    assert_eq!(cam.model(), &Model::Fisheye(expected));
    assert_eq!(cam.model_name(), "fisheye");
    assert_eq!(
        cam.params(),
        vec![300.0, 301.0, 319.5, 239.5, 0.05, -0.01, 0.002, -0.0005]
    );
    assert_eq!(cam.to_colmap(), Some(("OPENCV_FISHEYE", p.to_vec())));

    // COLMAP's principal point (320, 240) is our (319.5, 239.5): the optical axis hits our pixel 319.5.
    let cam = Camera::colmap("PINHOLE", &[500.0, 500.0, 320.0, 240.0], 640, 480).unwrap();
    assert_eq!(
        cam.project(&Vector3::new(0.0, 0.0, 1.0)).unwrap(),
        Vector2::new(319.5, 239.5)
    );
}

#[test]
fn colmap_errors_name_the_model_and_the_counts() {
    // a model COLMAP has that resect does not (spherical): the message lists the supported ones
    let err = Camera::colmap("EQUIRECTANGULAR", &[640.0, 480.0], 640, 480).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    let msg = err.to_string();
    assert!(
        msg.contains("EQUIRECTANGULAR") && msg.contains("THIN_PRISM_FISHEYE"),
        "{msg}"
    );

    let err = Camera::colmap("OPENCV", &[500.0, 500.0, 320.0, 240.0, 0.1], 640, 480).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    let msg = err.to_string();
    assert!(
        msg.contains("OPENCV") && msg.contains("takes 8") && msg.contains("got 5"),
        "{msg}"
    );

    let msg = Camera::colmap("SIMPLE_PINHOLE", &[500.0, 320.0], 640, 480)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("SIMPLE_PINHOLE") && msg.contains("takes 3") && msg.contains("got 2"),
        "{msg}"
    );

    let msg = Camera::colmap("PINHOLE", &[500.0, 500.0, 320.0, 240.0], 0, 480)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("image size"), "{msg}");
    let msg = Camera::colmap("PINHOLE", &[500.0, f64::NAN, 320.0, 240.0], 640, 480)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("fy"), "{msg}");
}

#[test]
fn constructors_validate() {
    let msg = Camera::opencv(500.0, 500.0, 320.0, 240.0, &[0.1; 6])
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("4, 5, 8, 12 or 14") && msg.contains("got 6"),
        "{msg}"
    );
    for count in [4, 5, 8, 12, 14] {
        let dist = vec![0.01; count];
        let cam = Camera::opencv(500.0, 500.0, 320.0, 240.0, &dist).unwrap();
        assert_eq!(cam.params()[5..5 + count], dist[..], "{count}");
        assert!(cam.params()[5 + count..].iter().all(|&c| c == 0.0));
    }

    let msg = Camera::pinhole(0.0, 500.0, 320.0, 240.0, 0.0)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("fx") && msg.contains("positive"), "{msg}");
    let msg = Camera::pinhole(500.0, -500.0, 320.0, 240.0, 0.0)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("fy") && msg.contains("-500"), "{msg}");
    let msg = Camera::fisheye(300.0, 300.0, f64::INFINITY, 0.0, [0.0; 4])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("cx"), "{msg}");
    let msg = Camera::photogrammetric(Photogrammetric::new(50.0, 0.0, 100, 100))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("pixel"), "{msg}");
    let msg = Camera::photogrammetric(Photogrammetric::new(50.0, 0.005, 100, 0))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("image size"), "{msg}");
    let msg = Camera::photogrammetric(Photogrammetric::new(0.0, 0.005, 100, 100))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("focal"), "{msg}");

    // The photogrammetric model's size is its own.
    let cam = crane();
    assert_eq!(
        cam.image_size(),
        Some(ImageSize {
            width: 8688,
            height: 5792
        })
    );
    assert!(cam.with_image_size(8688, 5792).is_ok());
    assert!(cam.with_image_size(100, 100).is_err());
    assert_eq!(cam.model_name(), "photogrammetric");
    assert_eq!(cam.params().len(), cam.param_names().len());
    assert!(cam.to_colmap().is_none());

    let cam = pinhole_skewed();
    assert!(cam.is_in_image(&Vector2::new(-0.5, 479.5)));
    assert!(!cam.is_in_image(&Vector2::new(-0.51, 0.0)));
    assert!(!cam.is_in_image(&Vector2::new(f64::NAN, 0.0)));
}

#[test]
fn crane_pixel_and_millimetre_conversions() {
    let model = Photogrammetric::crane_paper();
    // The image centre is pixel (4343.5, 2895.5) and (0, 0) mm; one pixel right and up is (+4.14 µm, +4.14 µm).
    let centre = Vector2::new(4343.5, 2895.5);
    assert_eq!(model.image_mm_from_pixel(&centre), Vector2::zeros());
    let mm = model.image_mm_from_pixel(&Vector2::new(4344.5, 2894.5));
    assert!((mm - Vector2::new(0.00414, 0.00414)).norm() < 1e-15);
    let corner = Vector2::new(-0.5, -0.5);
    let corner_mm = model.image_mm_from_pixel(&corner);
    assert!((corner_mm - Vector2::new(-4344.0 * 0.00414, 2896.0 * 0.00414)).norm() < 1e-12);
    assert!((model.pixel_from_image_mm(&corner_mm) - corner).norm() < 1e-9);
    // Measuring in mm and unprojecting gives the same bearing as unprojecting the pixel.
    let pixel = Vector2::new(1234.0, 4321.0);
    let via_mm = model
        .unproject_image_mm(&model.image_mm_from_pixel(&pixel))
        .unwrap();
    assert!((via_mm - model.unproject(&pixel).unwrap()).norm() < 1e-15);
    // A point up and to the left of the axis (y down negative) is imaged at negative x and positive y mm.
    let mm = model
        .project_image_mm(&Vector3::new(-1.0, -1.0, 10.0))
        .unwrap();
    assert!(mm.x < 0.0 && mm.y > 0.0, "{mm:?}");
}

#[test]
fn rig_rays_pass_through_the_world_points() {
    let cameras = vec![opencv_polynomial(), fisheye_wide()];
    // Camera 1 sits 0.4 to the right of camera 0 and is turned 30 degrees about the vertical.
    let camera_from_rig = vec![
        Pose::identity(),
        Pose::from_center(
            matrix_from_rvec(&Vector3::new(0.0, 30f64.to_radians(), 0.0)),
            Vector3::new(0.4, 0.0, 0.0),
        ),
    ];
    let rig = Rig::new(cameras, camera_from_rig.clone()).unwrap();
    assert_eq!(rig.len(), 2);
    let rig_from_world = Pose::new(
        matrix_from_rvec(&Vector3::new(0.1, -0.2, 0.05)),
        Vector3::new(0.3, -0.1, 2.0),
    );
    let mut rng = Rng::new(3);
    let world: Vec<Vector3<f64>> = (0..20)
        .map(|_| {
            Vector3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(2.0, 6.0),
            )
        })
        .collect();
    for (k, cam) in rig.cameras().iter().enumerate() {
        let world_to_camera = camera_from_rig[k].compose(&rig_from_world);
        let pixels: Vec<Vector2<f64>> = world
            .iter()
            .map(|x| cam.project(&world_to_camera.transform(x)).unwrap())
            .collect();
        let rays = rig.rays(k, &pixels).unwrap();
        assert_eq!(rays.len(), world.len());
        for (i, x) in world.iter().enumerate() {
            let in_rig = rig_from_world.transform(x);
            assert!((rays.origins[i] - camera_from_rig[k].center()).norm() < 1e-15);
            assert!(
                rays.distance(i, &in_rig) < 1e-9,
                "camera {k} point {i}: {:e}",
                rays.distance(i, &in_rig)
            );
            assert!(
                (in_rig - rays.origins[i]).dot(&rays.directions[i]) > 0.0,
                "ray points away from the point"
            );
        }
    }
    let err = rig.rays(2, &[Vector2::new(1.0, 1.0)]).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(err.to_string().contains("camera index 2"), "{err}");
    let err = rig
        .rays(0, &[Vector2::new(1.0, 1.0), Vector2::new(f64::NAN, 1.0)])
        .unwrap_err();
    assert!(err.to_string().contains("pixel 1"), "{err}");
}

#[test]
fn rig_validation() {
    let cam = opencv_polynomial();
    let err = Rig::new(vec![cam, cam], vec![Pose::identity()]).unwrap_err();
    assert!(err.to_string().contains("2 cameras but 1"), "{err}");
    let mut skewed = Pose::identity();
    skewed.rotation[(0, 1)] = 1e-3;
    let err = Rig::new(vec![cam], vec![skewed]).unwrap_err();
    assert!(err.to_string().contains("not a rotation"), "{err}");
    let mut mirrored = Pose::identity();
    mirrored.rotation[(2, 2)] = -1.0;
    assert!(Rig::new(vec![cam], vec![mirrored]).is_err());
    let mut nan = Pose::identity();
    nan.translation.x = f64::NAN;
    assert!(Rig::new(vec![cam], vec![nan]).is_err());
    let mut almost = Pose::identity();
    almost.rotation[(0, 1)] = 1e-8;
    assert!(Rig::new(vec![cam], vec![almost]).is_ok());
}

/// Found by fuzzing: a pixel so far outside the image that (x, y, 1) overflowed gave a zero or NaN "bearing".
#[test]
fn pixels_far_outside_the_image_give_a_unit_bearing_or_an_error() {
    let far = [1e300, -1e300, 1e308, 5e-324, 1e154];
    let colmap = Camera::colmap("SIMPLE_PINHOLE", &[500.0, 320.0, 240.0], 640, 480).unwrap();
    for (name, cam) in all_cameras()
        .into_iter()
        .chain([("simple pinhole", colmap)])
    {
        for &x in &far {
            for &y in &[0.0, x] {
                if let Ok(b) = cam.unproject(&Vector2::new(x, y)) {
                    assert!(
                        b.iter().all(|v| v.is_finite()) && (b.norm() - 1.0).abs() < 1e-12,
                        "{name}: pixel ({x}, {y}) gave {b:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn unproject_all_gives_every_pixel_its_bearing() {
    for (name, cam) in all_cameras() {
        let size = cam.image_size().unwrap();
        let mut pixels = image_grid(size, 15);
        // one pixel so far out that a plain sum of squares would overflow
        pixels.push(Vector2::new(1e300, -1e300));
        let got = cam.unproject_all(&pixels);
        // the model's per-point solver
        let want: Result<Vec<_>, _> = pixels
            .iter()
            .enumerate()
            .map(|(i, p)| checked_unproject(cam.model(), p).map_err(|e| (i, e)))
            .collect();
        match (got, want) {
            (Ok(got), Ok(want)) => {
                for (g, w) in got.iter().zip(&want) {
                    assert!((g - w).norm() <= 1e-13, "{name}: {g} vs {w}");
                }
            }
            (Err(g), Err(w)) => assert_eq!(g, w, "{name}"),
            (g, w) => panic!("{name}: {:?} vs {:?}", g.is_ok(), w.is_ok()),
        }
    }
}

/// The size the registry tests give a camera whose model has no size of its own.
const SIZE: ImageSize = ImageSize {
    width: 640,
    height: 480,
};

#[test]
fn the_registered_models_declare_themselves_consistently() {
    assert!(!MODELS.is_empty());
    for (i, info) in MODELS.iter().enumerate() {
        let name = info.name;
        assert!(
            !name.is_empty() && name == name.to_ascii_lowercase(),
            "{name}: a model's name is lower case"
        );
        assert!(
            MODELS[..i].iter().all(|other| other.name != name),
            "{name} is registered twice"
        );
        for (j, param) in info.params.iter().enumerate() {
            assert!(
                !info.params[..j].contains(param),
                "{name}: parameter {param} twice"
            );
        }
        assert_eq!(
            info.example.len(),
            info.params.len(),
            "{name}: one example value per parameter"
        );
        for (param, _) in info.positive {
            assert!(
                info.params.contains(param),
                "{name}: positive {param} is not a parameter"
            );
        }
        for form in info.colmap {
            let colmap = form.name;
            assert_eq!(colmap, colmap.to_ascii_uppercase(), "{colmap}");
            assert_eq!(
                form.ours.len(),
                info.params.len(),
                "{colmap}: one source per parameter of {name}"
            );
            let named: Vec<&str> = form
                .ours
                .iter()
                .filter_map(|s| match *s {
                    Source::Value(n) | Source::Pixel(n) => Some(n),
                    Source::Zero => None,
                })
                .collect();
            for n in &named {
                assert!(
                    form.params.contains(n),
                    "{colmap}: source {n} is not a parameter"
                );
            }
            for p in form.params {
                assert!(named.contains(p), "{colmap}: parameter {p} feeds nothing");
            }
        }
        if !info.colmap.is_empty() {
            assert!(
                info.colmap.iter().any(|f| f.written),
                "{name}: a model with COLMAP counterparts writes one of them"
            );
        }
    }
    // COLMAP_MODELS is every registered COLMAP model once, in the order of registration.
    let forms: Vec<(&str, &[&str])> = MODELS
        .iter()
        .flat_map(|m| m.colmap)
        .map(|f| (f.name, f.params))
        .collect();
    assert_eq!(COLMAP_MODELS.to_vec(), forms);
    for (i, (name, _)) in forms.iter().enumerate() {
        assert!(
            forms[..i].iter().all(|(other, _)| other != name),
            "{name} twice"
        );
    }
}

#[test]
fn every_registered_model_round_trips_through_its_parameters() {
    for info in MODELS {
        let name = info.name;
        let cam = Camera::from_params(name, info.example, None)
            .unwrap_or_else(|e| panic!("{name}: example refused: {e}"));
        assert_eq!(cam.model_name(), name);
        assert_eq!(cam.model().info(), *info);
        assert_eq!(cam.param_names(), info.params);
        assert_eq!(cam.params(), info.example, "{name}");
        assert_eq!(
            Camera::from_params(name, &cam.params(), cam.image_size()).unwrap(),
            cam,
            "{name}"
        );
        // with an image size (a model whose size is its own keeps it)
        let size = cam.image_size().unwrap_or(SIZE);
        let sized = Camera::from_params(name, info.example, Some(size)).unwrap();
        assert_eq!(sized.image_size(), Some(size), "{name}");
        // the example images the optical axis and unprojects it back
        let axis = Vector3::new(0.0, 0.0, 1.0);
        let pixel = cam.project(&axis).unwrap();
        assert!(
            (cam.unproject(&pixel).unwrap() - axis).norm() < 1e-12,
            "{name}"
        );

        let msg = Camera::from_params(name, &info.example[1..], None)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains(name)
                && msg.contains(&format!("takes {}", info.params.len()))
                && msg.contains(&format!("got {}", info.params.len() - 1)),
            "{msg}"
        );
        for (i, param) in info.params.iter().enumerate() {
            let mut bad = info.example.to_vec();
            bad[i] = f64::NAN;
            let msg = Camera::from_params(name, &bad, None)
                .unwrap_err()
                .to_string();
            assert!(
                msg.contains(&format!("parameter {param} of the {name} model is NaN")),
                "{msg}"
            );
        }
        for &(param, _) in info.positive {
            let mut bad = info.example.to_vec();
            bad[info.params.iter().position(|p| *p == param).unwrap()] = 0.0;
            let msg = Camera::from_params(name, &bad, None)
                .unwrap_err()
                .to_string();
            assert!(msg.contains(param) && msg.contains("positive"), "{msg}");
        }
    }
    let msg = Camera::from_params("PINHOLE", &[500.0, 500.0, 320.0, 240.0], None)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("'PINHOLE'") && msg.contains("pinhole, opencv, fisheye, photogrammetric"),
        "{msg}"
    );
}

#[test]
fn every_registered_colmap_model_round_trips() {
    for info in MODELS {
        for form in info.colmap {
            let colmap = form.name;
            // distinct, exactly representable values: focal lengths and principal points about 100 px, the
            // other parameters small (a field of view must be below pi)
            let params: Vec<f64> = form
                .params
                .iter()
                .enumerate()
                .map(|(j, name)| {
                    if ["f", "fx", "fy", "cx", "cy"].contains(name) {
                        100.0 + 10.0 * j as f64
                    } else {
                        0.25 + 0.0625 * j as f64
                    }
                })
                .collect();
            let cam = Camera::colmap(colmap, &params, SIZE.width, SIZE.height)
                .unwrap_or_else(|e| panic!("{colmap}: {e}"));
            assert_eq!(cam.model_name(), info.name, "{colmap}");
            assert_eq!(cam.params(), form.to_ours(&params), "{colmap}");
            assert_eq!(cam.image_size(), Some(SIZE));
            let (written, again) = cam
                .to_colmap()
                .unwrap_or_else(|| panic!("{colmap}: no COLMAP model written"));
            if form.written {
                assert_eq!((written, again.as_slice()), (colmap, params.as_slice()));
            }
            assert_eq!(
                Camera::colmap(written, &again, SIZE.width, SIZE.height).unwrap(),
                cam,
                "{colmap} -> {written}"
            );
        }
        // the model's example, when COLMAP has it, goes there and back
        let cam = Camera::from_params(info.name, info.example, Some(SIZE));
        let Ok(cam) = cam else {
            continue; // a model whose size is its own and not 640 x 480
        };
        match cam.to_colmap() {
            Some((written, params)) => assert_eq!(
                Camera::colmap(written, &params, SIZE.width, SIZE.height).unwrap(),
                cam,
                "{} -> {written}",
                info.name
            ),
            None => assert!(info.colmap.is_empty(), "{}", info.name),
        }
    }
}

#[test]
fn every_registered_model_appears_in_the_fuzz_camera_choices() {
    let mut rng = Rng::new(5);
    let mut seen: Vec<&str> = Vec::new();
    for _ in 0..2000 {
        let bytes: Vec<u8> = (0..64).map(|_| rng.below(256) as u8).collect();
        if let Some(cam) = bodies::camera(&mut bodies::Reader::new(&bytes)) {
            if !seen.contains(&cam.model_name()) {
                seen.push(cam.model_name());
            }
        }
    }
    for info in MODELS {
        assert!(
            seen.contains(&info.name),
            "the fuzz targets never build a {} camera",
            info.name
        );
    }
}
