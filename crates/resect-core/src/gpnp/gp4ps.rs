//! Generalized pose and scale from four points (gP4Ps) by the intersection of three quadrics: Z. Kukelova,
//! J. Heller, A. Fitzgibbon, "Efficient intersection of three quadrics and applications in computer vision",
//! CVPR 2016 (one of its applications), on [`crate::geometry::three_quadrics`]. The problem: J. Ventura, C. Arth,
//! G. Reitmayr, D. Schmalstieg, "A minimal solution to the generalized pose-and-scale problem", CVPR 2014.
//!
//! Four world points `X_i` lie on the rays `p_i + mu_i d_i` of a device that sees the world at an unknown scale:
//! `s R X_i + t = p_i + mu_i d_i`, `s > 0`, `mu_i > 0`. Divided by `s`, with `tau = t / s` and `lambda = 1 / s`,
//! each ray gives two equations linear in `(tau, lambda)` and in `R`: `n . (R X_i + tau - lambda p_i) = 0` for the
//! two directions `n` of a tangent basis of `d_i`. The eight equations `A (tau, lambda) + B vec(R) = 0` lose their
//! four linear unknowns on the left null space of `A` (the last four rows of `Q^T` in the Householder QR of `A`):
//! four constraints `<G_k, R> = 0`, linear and homogeneous in `R`. Three of them, with `R` in Cayley parameters,
//! are the quadrics ([`cayley_quadric`]) of E3Q3 (up to 8 rotations); for each, `(tau, lambda)` is the
//! least-squares solution of the eight equations (the triangular solve of the QR). Seven unknowns meet eight
//! equations: the fourth constraint is left over, and each candidate is measured by the largest angle between a
//! ray and the direction to its point, zero for a solution of the problem.
//!
//! Returned: the candidates with a positive scale and every point in front of its ray (`mu_i > 0`) whose largest
//! ray angle is below `ANGLE_TOLERANCE` (0.1 rad), the smallest first. Noise-free data give the true pose first
//! (angles at rounding) and a spurious candidate in about one instance in eight (on PoseLib's protocol); with rays
//! turned by 1e-3 rad the true pose's largest angle has a median of 1.4e-3 and is below the tolerance in about
//! 98 % of the instances, while the spurious candidates' median is 0.23.
//!
//! As in [`super::gp3p`], the world is turned first by the fixed rotation [`super::gp3p::PRE_ROTATION`]
//! (`R = R' R_0`, solved for `R'`), so that the common poses stay far from the half turns the Cayley form misses.
//! Normalization: world points centred and scaled by their largest distance from the centroid, ray origins the
//! same by theirs (the two scales are independent: the world's is unknown anyway). Degenerate input gives no pose:
//! non-finite values, zero directions, coincident or collinear world points, a central device (all origins
//! equal: the scale is unobservable), rays all parallel.

use super::gp3p::PRE_ROTATION;
use super::ScaledPose;
use crate::geometry::tangent::tangent_basis;
use crate::geometry::three_quadrics::{cayley_quadric, cayley_rotation, intersect_three_quadrics};
use crate::geometry::unit_direction;
use crate::pose::{matrix_from_quaternion, Pose};
use nalgebra::{Matrix3, Matrix4, SMatrix, Vector3, Vector4};

type V3 = Vector3<f64>;

/// Candidates whose largest angle between a ray and the direction to its point exceeds this (radians) are no
/// solution.
const ANGLE_TOLERANCE: f64 = 0.1;
/// World points within this fraction of their extent from a line are collinear.
const COLLINEAR_RATIO: f64 = 1e-9;
/// A diagonal entry of the QR's triangle below this fraction of the largest: the linear unknowns are not
/// determined (rays all parallel, or origins and directions that leave the scale free).
const RANK_RATIO: f64 = 1e-12;

/// Every pose and scale (0 to 8, usually 1) putting the four world points, scaled, on the four rays
/// `origins[i] + mu directions[i]` (device frame) with `mu > 0`; `scale R X + t` is the point in the device frame.
/// See the module documentation for the candidates kept.
pub fn gp4ps(points: &[V3; 4], origins: &[V3; 4], directions: &[V3; 4]) -> Vec<ScaledPose> {
    let finite = |v: &V3| v.iter().all(|x| x.is_finite());
    if !(points.iter().all(finite) && origins.iter().all(finite)) {
        return Vec::new();
    }
    let (Some(d0), Some(d1), Some(d2), Some(d3)) = (
        unit_direction(&directions[0]),
        unit_direction(&directions[1]),
        unit_direction(&directions[2]),
        unit_direction(&directions[3]),
    ) else {
        return Vec::new();
    };
    let d = [d0, d1, d2, d3];
    let (world_centre, world_radius) = centre_and_radius(points);
    let (device_centre, device_radius) = centre_and_radius(origins);
    if !(world_radius > 0.0
        && device_radius > 0.0
        && world_radius.is_finite()
        && device_radius.is_finite())
    {
        return Vec::new();
    }
    let x: [V3; 4] = std::array::from_fn(|i| (points[i] - world_centre) / world_radius);
    let p: [V3; 4] = std::array::from_fn(|i| (origins[i] - device_centre) / device_radius);
    if collinear(&x) {
        return Vec::new();
    }
    // The world turned by R0: R X = R' (R0 X).
    let r0 = matrix_from_quaternion(PRE_ROTATION);
    let turned: [V3; 4] = std::array::from_fn(|i| r0 * x[i]);
    let Some(system) = System::new(&turned, &p, &d) else {
        return Vec::new();
    };
    // The kept candidates in increasing angle, and their angles.
    let mut found: Vec<ScaledPose> = Vec::with_capacity(8);
    let mut angles = [0.0; 8];
    for q in intersect_three_quadrics(&system.quadrics()) {
        let r_turned = cayley_rotation(&q);
        let Some((angle, tau, lambda)) = system.candidate(&r_turned, &turned, &p, &d) else {
            continue;
        };
        if angle > ANGLE_TOLERANCE {
            continue;
        }
        // Back to the input units: s = s' r_d / r_w, t = r_d t' + c_d - s R c_w (s' = 1 / lambda, t' = tau s').
        let r = r_turned * r0;
        let scale = device_radius / (lambda * world_radius);
        let t = tau * (device_radius / lambda) + device_centre - r * world_centre * scale;
        let pose = Pose::new(r, t);
        if pose.is_finite() && scale.is_finite() && found.len() < angles.len() {
            let at = angles[..found.len()].partition_point(|a| *a <= angle);
            angles.copy_within(at..found.len(), at + 1);
            angles[at] = angle;
            found.insert(at, ScaledPose { pose, scale });
        }
    }
    found
}

/// The centroid of four points and their largest distance from it.
fn centre_and_radius(v: &[V3; 4]) -> (V3, f64) {
    let centre = (v[0] + v[1] + v[2] + v[3]) / 4.0;
    (
        centre,
        v.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max),
    )
}

/// Whether the normalized points (radius 1) lie on a line: every one within `COLLINEAR_RATIO` of the line through
/// the two farthest apart.
fn collinear(x: &[V3; 4]) -> bool {
    let mut far = (0, 1, 0.0);
    for i in 0..4 {
        for j in i + 1..4 {
            let dist = (x[i] - x[j]).norm();
            if dist > far.2 {
                far = (i, j, dist);
            }
        }
    }
    let axis = (x[far.1] - x[far.0]) / far.2;
    x.iter()
        .all(|v| (v - x[far.0]).cross(&axis).norm() <= COLLINEAR_RATIO)
}

/// The Householder QR of `a` (8x4) applied to `b` as well: `b` becomes `Q^T b`, and the upper triangle `R` of
/// `a = Q R` is returned (`None` for a zero column). Written out on fixed-size columns (the reflections' vectors
/// zero above their row), four reflections.
fn householder_eliminate(
    a: &SMatrix<f64, 8, 4>,
    b: &mut SMatrix<f64, 8, 9>,
) -> Option<Matrix4<f64>> {
    let mut columns: [[f64; 8]; 13] = std::array::from_fn(|c| {
        std::array::from_fn(|r| if c < 4 { a[(r, c)] } else { b[(r, c - 4)] })
    });
    let dot = |u: &[f64; 8], w: &[f64; 8]| u.iter().zip(w).map(|(x, y)| x * y).sum::<f64>();
    let mut triangle = Matrix4::zeros();
    for k in 0..4 {
        let mut v = columns[k];
        for x in v.iter_mut().take(k) {
            *x = 0.0;
        }
        let norm = dot(&v, &v).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        // v = a_k - alpha e_k, alpha of the opposite sign to a_kk (no cancellation); H = I - 2 v v^T / |v|^2.
        let alpha = -norm.copysign(v[k]);
        v[k] -= alpha;
        let scale = 2.0 / dot(&v, &v);
        for column in columns.iter_mut().skip(k + 1) {
            let s = scale * dot(&v, column);
            for (x, vr) in column.iter_mut().zip(&v) {
                *x -= s * vr;
            }
        }
        triangle[(k, k)] = alpha;
        for c in k + 1..4 {
            triangle[(k, c)] = columns[c][k];
        }
    }
    for c in 0..9 {
        for r in 0..8 {
            b[(r, c)] = columns[c + 4][r];
        }
    }
    Some(triangle)
}

/// The eight equations after the QR of their linear part: `Q^T B` (rows 0-3 give `(tau, lambda)` with the
/// triangle, rows 4-7 the constraints on `R`).
struct System {
    triangle: Matrix4<f64>,
    reduced: SMatrix<f64, 8, 9>,
}

impl System {
    /// `None` when the linear unknowns are not determined (see `RANK_RATIO`).
    fn new(x: &[V3; 4], p: &[V3; 4], d: &[V3; 4]) -> Option<Self> {
        let mut a = SMatrix::<f64, 8, 4>::zeros();
        let mut b = SMatrix::<f64, 8, 9>::zeros();
        for i in 0..4 {
            let (u, v) = tangent_basis(&d[i]);
            for (row, n) in [(2 * i, u), (2 * i + 1, v)] {
                a.fixed_view_mut::<1, 3>(row, 0).copy_from(&n.transpose());
                a[(row, 3)] = -n.dot(&p[i]);
                // n . (R X) = <n X^T, R>, row-major.
                for j in 0..3 {
                    for k in 0..3 {
                        b[(row, 3 * j + k)] = n[j] * x[i][k];
                    }
                }
            }
        }
        let triangle = householder_eliminate(&a, &mut b)?;
        let diagonal = triangle.diagonal().abs();
        let determined = diagonal.min() > RANK_RATIO * diagonal.max();
        if !determined {
            return None;
        }
        Some(Self {
            triangle,
            reduced: b,
        })
    }

    /// The first three constraints `<G_k, R'> = 0` as quadrics in the Cayley parameters.
    fn quadrics(&self) -> [[f64; 10]; 3] {
        std::array::from_fn(|k| {
            let g = Matrix3::from_fn(|j, l| self.reduced[(4 + k, 3 * j + l)]);
            cayley_quadric(&g, 0.0)
        })
    }

    /// The least-squares `(tau, lambda)` of a rotation and its largest ray angle (sine); `None` for a negative
    /// scale or a point behind its ray.
    fn candidate(
        &self,
        r: &Matrix3<f64>,
        x: &[V3; 4],
        p: &[V3; 4],
        d: &[V3; 4],
    ) -> Option<(f64, V3, f64)> {
        let vec_r = SMatrix::<f64, 9, 1>::from_iterator(r.transpose().iter().copied());
        let rhs: Vector4<f64> = -(self.reduced.fixed_rows::<4>(0) * vec_r);
        let y = self.triangle.solve_upper_triangular(&rhs)?;
        let (tau, lambda) = (V3::new(y[0], y[1], y[2]), y[3]);
        if lambda.is_nan() || lambda <= 0.0 {
            return None;
        }
        // The largest squared sine, 1 - (d . e)^2 / |e|^2 for the unit direction d and the offset e.
        let mut largest = 0.0f64;
        for i in 0..4 {
            let e = r * x[i] + tau - p[i] * lambda;
            let depth = d[i].dot(&e);
            if depth.is_nan() || depth <= 0.0 {
                return None;
            }
            largest = largest.max(1.0 - depth * depth / e.norm_squared());
        }
        Some((largest.max(0.0).sqrt(), tau, lambda))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpnp::gp3p::tests::{close, scaled_instance, scene_size, Instance};
    use crate::rng::Rng;

    fn arrays(inst: &Instance) -> ([V3; 4], [V3; 4], [V3; 4]) {
        let a = |v: &Vec<V3>| [v[0], v[1], v[2], v[3]];
        (a(&inst.points), a(&inst.origins), a(&inst.directions))
    }

    /// The largest of the rotation angle, the translation error relative to the scene's size and the scale's
    /// relative error.
    fn error(found: &ScaledPose, inst: &Instance) -> f64 {
        crate::pose::rotation_angle(&found.pose.rotation, &inst.pose.rotation)
            .max((found.pose.translation - inst.pose.translation).norm() / scene_size(inst))
            .max((found.scale - inst.scale).abs() / inst.scale)
    }

    fn exact(found: &ScaledPose, inst: &Instance, tol: f64) -> bool {
        close(&found.pose, &inst.pose, scene_size(inst), tol)
            && (found.scale - inst.scale).abs() < tol * inst.scale
    }

    /// PoseLib's protocol with the scale: the device sees the world at a scale uniform in [0.1, 10].
    fn instance(rng: &mut Rng) -> Instance {
        let scale = rng.uniform_in(0.1, 10.0);
        scaled_instance(rng, 4, scale)
    }

    #[test]
    fn noise_free_poses_and_scales_are_exact() {
        let mut rng = Rng::new(41);
        let trials = 5000;
        let (mut hits, mut first, mut count) = (0, 0, 0);
        for _ in 0..trials {
            let inst = instance(&mut rng);
            let (x, o, d) = arrays(&inst);
            let found = gp4ps(&x, &o, &d);
            assert!(found.len() <= 8);
            count += found.len();
            hits += found.iter().any(|f| exact(f, &inst, 1e-9)) as usize;
            first += found.first().is_some_and(|f| exact(f, &inst, 1e-9)) as usize;
            for f in &found {
                assert!(f.scale > 0.0);
                for i in 0..4 {
                    let y = f.pose.rotation * x[i] * f.scale + f.pose.translation;
                    assert!(d[i].dot(&(y - o[i])) > 0.0);
                }
            }
        }
        eprintln!(
            "gp4ps: {hits}/{trials} exact, {first} first, {:.3} candidates each",
            count as f64 / trials as f64
        );
        assert!(hits as f64 >= 0.995 * trials as f64, "{hits}/{trials}");
        assert!(
            first as f64 >= 0.99 * trials as f64,
            "{first}/{trials} first"
        );
    }

    #[test]
    fn a_point_seen_by_two_rays() {
        // Three world points, one of them on two rays (two cameras of a rig): a valid configuration.
        let mut rng = Rng::new(42);
        let trials = 1000;
        let mut hits = 0;
        for _ in 0..trials {
            let mut inst = instance(&mut rng);
            let seen = inst.pose.rotation * inst.points[0] * inst.scale + inst.pose.translation;
            inst.points[1] = inst.points[0];
            inst.directions[1] = (seen - inst.origins[1]).normalize();
            let (x, o, d) = arrays(&inst);
            hits += gp4ps(&x, &o, &d).iter().any(|f| exact(f, &inst, 1e-9)) as usize;
        }
        eprintln!("gp4ps, a point on two rays: {hits}/{trials}");
        assert!(hits as f64 >= 0.99 * trials as f64, "{hits}/{trials}");
    }

    #[test]
    fn noisy_rays_keep_the_candidate_nearest_the_truth() {
        // Rays turned by about 1e-3 rad: of the candidates (positive scale, in front), the one nearest the true
        // rotation passes the ray angle test.
        let mut rng = Rng::new(43);
        let trials = 2000;
        let (mut kept, mut any) = (0, 0);
        for _ in 0..trials {
            let mut inst = instance(&mut rng);
            for dir in &mut inst.directions {
                *dir = (*dir + rng.unit_vector() * 1e-3).normalize();
            }
            let (x, o, d) = arrays(&inst);
            let found = gp4ps(&x, &o, &d);
            assert!(found.iter().all(|f| f.pose.is_finite() && f.scale > 0.0));
            let (wc, wr) = centre_and_radius(&x);
            let (dc, dr) = centre_and_radius(&o);
            let r0 = matrix_from_quaternion(PRE_ROTATION);
            let turned: [V3; 4] = std::array::from_fn(|i| r0 * (x[i] - wc) / wr);
            let pn: [V3; 4] = std::array::from_fn(|i| (o[i] - dc) / dr);
            let system = System::new(&turned, &pn, &d).unwrap();
            let angle = |r: &Matrix3<f64>| crate::pose::rotation_angle(r, &inst.pose.rotation);
            let nearest = intersect_three_quadrics(&system.quadrics())
                .iter()
                .map(cayley_rotation)
                .filter(|r| system.candidate(r, &turned, &pn, &d).is_some())
                .map(|r| angle(&(r * r0)))
                .fold(f64::INFINITY, f64::min);
            if nearest.is_finite() {
                any += 1;
                kept += found
                    .iter()
                    .any(|f| (angle(&f.pose.rotation) - nearest).abs() < 1e-12)
                    as usize;
            }
        }
        assert!(kept as f64 >= 0.95 * any as f64, "{kept}/{any}");
    }

    #[test]
    fn units_do_not_matter() {
        let mut rng = Rng::new(44);
        let trials = 1000;
        let mut hits = 0;
        for _ in 0..trials {
            let inst = instance(&mut rng);
            // The world in millimetres, 30 m away; the device in metres, 20 m away: the scale shrinks 1000 times.
            let (k, shift, offset) = (1e3, V3::new(-3e4, 5e3, 2e4), V3::new(12.0, -16.0, 0.0));
            let (x, o, d) = arrays(&inst);
            let x = x.map(|v| v * k + shift);
            let o = o.map(|v| v + offset);
            let scale = inst.scale / k;
            let r = inst.pose.rotation;
            let truth = Instance {
                pose: Pose::new(r, inst.pose.translation + offset - r * shift * scale),
                scale,
                points: x.to_vec(),
                origins: o.to_vec(),
                directions: d.to_vec(),
            };
            hits += gp4ps(&x, &o, &d).iter().any(|f| exact(f, &truth, 1e-8)) as usize;
        }
        assert!(hits as f64 >= 0.995 * trials as f64, "{hits}/{trials}");
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let mut rng = Rng::new(45);
        let inst = instance(&mut rng);
        let (x, o, d) = arrays(&inst);
        let none = |x: &[V3; 4], o: &[V3; 4], d: &[V3; 4]| gp4ps(x, o, d).is_empty();
        // Collinear and coincident world points.
        let line = [x[0], x[1], x[0] * 2.0 - x[1], x[0] * 0.5 + x[1] * 0.5];
        assert!(none(&line, &o, &d));
        assert!(none(&[x[0]; 4], &o, &d));
        // A central device: the scale is unobservable.
        assert!(none(&x, &[o[0]; 4], &d));
        // Rays all parallel.
        assert!(none(&x, &o, &[d[0]; 4]));
        // Non-finite values, a zero direction.
        let mut bad = x;
        bad[3].x = f64::NAN;
        assert!(none(&bad, &o, &d));
        let mut bad = o;
        bad[0].z = f64::NEG_INFINITY;
        assert!(none(&x, &bad, &d));
        let mut bad = d;
        bad[2] = V3::zeros();
        assert!(none(&x, &o, &bad));
        // Nearly degenerate input: whatever comes back is finite.
        for eps in [1e-12, 1e-8, 1e-4] {
            let thin = [line[0], line[1], line[2] + V3::new(eps, 0.0, -eps), line[3]];
            let near_central = o.map(|v| o[0] + (v - o[0]) * eps);
            for f in gp4ps(&thin, &o, &d)
                .into_iter()
                .chain(gp4ps(&x, &near_central, &d))
            {
                assert!(f.pose.is_finite() && f.scale.is_finite() && f.scale > 0.0);
            }
        }
    }

    /// Timing (1e5 calls); run with `--ignored --nocapture`.
    #[test]
    #[ignore]
    fn timing() {
        let mut rng = Rng::new(46);
        let problems: Vec<([V3; 4], [V3; 4], [V3; 4])> =
            (0..20000).map(|_| arrays(&instance(&mut rng))).collect();
        let start = std::time::Instant::now();
        let count: usize = (0..5)
            .map(|_| {
                problems
                    .iter()
                    .map(|(x, o, d)| gp4ps(x, o, d).len())
                    .sum::<usize>()
            })
            .sum();
        let per_call = start.elapsed().as_secs_f64() / 1e5 * 1e6;
        eprintln!(
            "gp4ps {per_call:.3} us per call, {:.2} candidates",
            count as f64 / 1e5
        );
    }

    /// The success share on instances written by a script (one instance a line: R row-major, t, scale, focal,
    /// then per point X, ray origin, ray direction, pixel; PoseLib's convention `R X + t = scale p + mu d`), the
    /// path in `RESECT_GP4PS_INSTANCES`; run with `--ignored --nocapture`.
    #[test]
    #[ignore]
    fn success_share_on_external_instances() {
        let Ok(path) = std::env::var("RESECT_GP4PS_INSTANCES") else {
            return;
        };
        let text = std::fs::read_to_string(path).unwrap();
        let (mut n, mut strict, mut loose, mut first, mut count) = (0, 0, 0, 0, 0);
        let mut errors = Vec::new();
        for line in text.lines() {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|w| w.parse().unwrap())
                .collect();
            let at = |i: usize, k: usize| {
                V3::new(v[14 + 11 * i + k], v[15 + 11 * i + k], v[16 + 11 * i + k])
            };
            // Ours: (1 / s) R X + t / s = p + (mu / s) d.
            let s = v[12];
            let inst = Instance {
                pose: Pose::new(
                    Matrix3::from_row_slice(&v[..9]),
                    V3::new(v[9], v[10], v[11]) / s,
                ),
                scale: 1.0 / s,
                points: (0..4).map(|i| at(i, 0)).collect(),
                origins: (0..4).map(|i| at(i, 3)).collect(),
                directions: (0..4).map(|i| at(i, 6)).collect(),
            };
            let (x, o, d) = arrays(&inst);
            let found = gp4ps(&x, &o, &d);
            n += 1;
            count += found.len();
            strict += found.iter().any(|f| exact(f, &inst, 1e-9)) as usize;
            loose += found.iter().any(|f| exact(f, &inst, 1e-6)) as usize;
            first += found.first().is_some_and(|f| exact(f, &inst, 1e-9)) as usize;
            errors.push(
                found
                    .iter()
                    .map(|f| error(f, &inst))
                    .fold(f64::INFINITY, f64::min),
            );
        }
        errors.sort_by(f64::total_cmp);
        let pct = |k: usize| 100.0 * k as f64 / n as f64;
        eprintln!(
            "gp4ps: {n} instances, {:.2} candidates each; true pose to 1e-9: {:.4} % (first: {:.4} %), to 1e-6: {:.4} %; \
             error median {:.2e}, 99 % {:.2e}",
            count as f64 / n as f64,
            pct(strict),
            pct(first),
            pct(loose),
            errors[n / 2],
            errors[n * 99 / 100]
        );
    }
}
