//! Invariance of every solver's answer: under a change of world origin, a rotation of the world frame, a uniform
//! scale of the world (the device frame scaled with it), the crane's millimetres against metres, and a
//! permutation of the correspondences, the pose found on the transformed problem is the transformed pose.
//!
//! A world similarity `X' = s Q X + d` maps the pose (R, t) to (R Q^T, s t - R Q^T d), with the rays' origins
//! (or nothing, for a central camera) scaled by s.

use nalgebra::{Matrix3, Vector2, Vector3};
use proptest::prelude::*;
use resect_core::camera::{CameraModel, Rays};
use resect_core::estimate::{solve_gpnp, GpnpMethod, GpnpOptions};
use resect_core::estimate::{solve_pnp, Method, SolveOptions};
use resect_core::pose::{matrix_from_rvec, rotation_angle, Pose};
use resect_core::sim::{chen_chang_scene, wang_zhao_scene};

type V3 = Vector3<f64>;

/// A world similarity X' = s Q X + d.
#[derive(Clone, Debug)]
struct Similarity {
    scale: f64,
    rotation: Matrix3<f64>,
    offset: V3,
}

impl Similarity {
    fn point(&self, x: &V3) -> V3 {
        self.scale * self.rotation * x + self.offset
    }
    fn pose(&self, p: &Pose) -> Pose {
        let r = p.rotation * self.rotation.transpose();
        Pose::new(r, self.scale * p.translation - r * self.offset)
    }
}

fn similarity() -> impl Strategy<Value = Similarity> {
    (
        prop_oneof![Just(1.0), Just(1e-3), Just(1e3), 1e-2..1e2f64],
        prop::array::uniform3(-3.0..3.0f64),
        prop::array::uniform3(-1e4..1e4f64),
    )
        .prop_map(|(scale, r, d)| Similarity {
            scale,
            rotation: matrix_from_rvec(&Vector3::from(r)),
            offset: Vector3::from(d),
        })
}

/// The span of the crane paper's simulated points, [-2, 2]^2 x [0, 4].
const CRANE_SCENE_SIZE: f64 = 4.0;
/// How much a pose from 8 points (coplanar too) amplifies a relative change of its points.
const INPUT_AMPLIFICATION: f64 = 1e4;

/// The relative precision the moved points keep: they carry the offset in the same 53 bits as the scene, so a
/// scene of `size` scaled by `s` and moved `|d|` away keeps `eps |d| / (s size)` of its shape (at s = 1e-3 and
/// |d| = 8,000, 4e-10: a pose can follow the similarity only to that).
fn input_precision(sim: &Similarity, size: f64) -> f64 {
    f64::EPSILON * sim.offset.norm() / (sim.scale * size)
}

/// The same pose up to the solvers' convergence: rotation and centre (relative to the scene's scale).
fn assert_same(a: &Pose, b: &Pose, scale: f64, what: &str) -> Result<(), TestCaseError> {
    assert_within(a, b, scale, 1e-7, what)
}

fn assert_within(
    a: &Pose,
    b: &Pose,
    scale: f64,
    tolerance: f64,
    what: &str,
) -> Result<(), TestCaseError> {
    let rot = rotation_angle(&a.rotation, &b.rotation);
    let centre = (a.center() - b.center()).norm() / scale;
    prop_assert!(
        rot < tolerance && centre < tolerance,
        "{what}: rotation differs by {rot:.2e} rad, centre by {centre:.2e} (relative)"
    );
    Ok(())
}

/// ICP (Algorithm 2) converges linearly and stops on a relative decrease of 1e-10: its answer moves with the
/// rounding of the input by far more than the Newton-type refinements' do.
fn generalized_tolerance(method: GpnpMethod) -> f64 {
    match method {
        GpnpMethod::Icp | GpnpMethod::ChenChang => 1e-5,
        _ => 1e-7,
    }
}

const CENTRAL: &[(Method, bool)] = &[
    (Method::Auto, false),
    (Method::Auto, true),
    (Method::Dlt, false),
    (Method::Epnp, false),
    (Method::Oi, false),
    (Method::Rpp, true),
    (Method::Posit, false),
    (Method::Ansar, false),
    (Method::Sqpnp, false),
    (Method::WangZhao, false),
    (Method::WangZhao, true),
    (Method::P3p, false),
    (Method::Ippe, true),
];

struct CentralProblem {
    points: Vec<V3>,
    pixels: Vec<Vector2<f64>>,
    camera: resect_core::camera::pinhole::Pinhole,
}

fn central_problem(seed: u64, coplanar: bool) -> CentralProblem {
    let s = wang_zhao_scene(8, 0.5, coplanar, None, seed).unwrap();
    CentralProblem {
        points: s.object_points,
        pixels: s.pixels,
        camera: s.camera,
    }
}

fn solve_central(
    method: Method,
    p: &CentralProblem,
    points: &[V3],
    pixels: &[Vector2<f64>],
) -> Pose {
    let bearings: Vec<V3> = pixels
        .iter()
        .map(|u| p.camera.unproject(u).unwrap())
        .collect();
    let cam = (&p.camera as &dyn CameraModel, pixels);
    solve_pnp(
        points,
        &bearings,
        method,
        &SolveOptions::default(),
        Some(cam),
    )
    .unwrap()
    .pose
}

fn permutation() -> impl Strategy<Value = Vec<usize>> {
    Just((0..8usize).collect::<Vec<_>>()).prop_shuffle()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn central_solvers_follow_a_world_similarity(seed in 0u64..1000, sim in similarity()) {
        for &(method, coplanar) in CENTRAL {
            let p = central_problem(seed, coplanar);
            let base = solve_central(method, &p, &p.points, &p.pixels);
            let moved: Vec<V3> = p.points.iter().map(|x| sim.point(x)).collect();
            let got = solve_central(method, &p, &moved, &p.pixels);
            let scale = sim.scale * base.center().norm().max(1.0);
            let tolerance = 1e-7 + INPUT_AMPLIFICATION * input_precision(&sim, CRANE_SCENE_SIZE);
            let what = format!("{method} coplanar={coplanar}");
            assert_within(&got, &sim.pose(&base), scale, tolerance, &what)?;
        }
    }

    #[test]
    fn central_solvers_ignore_the_order_of_correspondences(seed in 0u64..1000, order in permutation()) {
        for &(method, coplanar) in CENTRAL {
            let p = central_problem(seed, coplanar);
            let base = solve_central(method, &p, &p.points, &p.pixels);
            let points: Vec<V3> = order.iter().map(|&i| p.points[i]).collect();
            let pixels: Vec<Vector2<f64>> = order.iter().map(|&i| p.pixels[i]).collect();
            let got = solve_central(method, &p, &points, &pixels);
            assert_same(&got, &base, base.center().norm().max(1.0), &format!("{method} coplanar={coplanar}"))?;
        }
    }
}

const GENERALIZED: &[GpnpMethod] = &[
    GpnpMethod::Auto,
    GpnpMethod::ChenChangInit,
    GpnpMethod::Icp,
    GpnpMethod::ChenChang,
    GpnpMethod::GaussNewton,
    GpnpMethod::LevenbergMarquardt,
];

fn solve_generalized(method: GpnpMethod, points: &[V3], rays: &Rays) -> Pose {
    solve_gpnp(points, rays, method, &GpnpOptions::default()).unwrap()[0].pose
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn generalized_solvers_follow_a_world_similarity(seed in 0u64..1000, sim in similarity()) {
        let s = chen_chang_scene(10, 50.0, 1.0, (10.0, 500.0), seed).unwrap();
        let moved: Vec<V3> = s.object_points.iter().map(|x| sim.point(x)).collect();
        let origins: Vec<V3> = s.rays.origins.iter().map(|c| sim.scale * c).collect();
        let rays = Rays::new(origins, s.rays.directions.clone()).unwrap();
        for &method in GENERALIZED {
            let base = solve_generalized(method, &s.object_points, &s.rays);
            let got = solve_generalized(method, &moved, &rays);
            let scale = sim.scale * base.center().norm().max(1.0);
            let tolerance = generalized_tolerance(method);
            assert_within(&got, &sim.pose(&base), scale, tolerance, &format!("{method}"))?;
        }
    }

    #[test]
    fn generalized_solvers_ignore_the_order_of_correspondences(
        seed in 0u64..1000,
        order in Just((0..10usize).collect::<Vec<_>>()).prop_shuffle(),
    ) {
        let s = chen_chang_scene(10, 50.0, 1.0, (10.0, 500.0), seed).unwrap();
        let points: Vec<V3> = order.iter().map(|&i| s.object_points[i]).collect();
        let rays = Rays::new(
            order.iter().map(|&i| s.rays.origins[i]).collect(),
            order.iter().map(|&i| s.rays.directions[i]).collect(),
        )
        .unwrap();
        for &method in GENERALIZED {
            let base = solve_generalized(method, &s.object_points, &s.rays);
            let got = solve_generalized(method, &points, &rays);
            let scale = base.center().norm().max(1.0);
            let tolerance = generalized_tolerance(method);
            assert_within(&got, &base, scale, tolerance, &format!("{method}"))?;
        }
    }
}

/// The crane example in millimetres and in metres: the same attitude, the centre scaled by 1000.
#[test]
fn crane_millimetres_against_metres() {
    let mm = Similarity {
        scale: 1e-3,
        rotation: Matrix3::identity(),
        offset: V3::zeros(),
    };
    for coplanar in [false, true] {
        let p = central_problem(2019, coplanar);
        let points_mm: Vec<V3> = p
            .points
            .iter()
            .map(|x| 1e4 * x + V3::new(44630.3, -44985.8, 1526.5))
            .collect();
        let points_m: Vec<V3> = points_mm.iter().map(|x| mm.point(x)).collect();
        for method in [Method::Auto, Method::WangZhao, Method::Epnp, Method::Sqpnp] {
            let a = solve_central(method, &p, &points_mm, &p.pixels);
            let b = solve_central(method, &p, &points_m, &p.pixels);
            assert!(rotation_angle(&a.rotation, &b.rotation) < 1e-8, "{method}");
            assert!(
                (1e-3 * a.center() - b.center()).norm() < 1e-8 * b.center().norm(),
                "{method}"
            );
        }
    }
}
