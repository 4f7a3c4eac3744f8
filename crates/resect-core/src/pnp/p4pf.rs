//! Absolute pose and focal length from four points (P4Pf) by the intersection of three quadrics: the formulation of
//! V. Larsson, Z. Kukelova, Y. Zheng, "Making minimal solvers for absolute pose estimation compact and robust",
//! ICCV 2017, solved by E3Q3 (Z. Kukelova, J. Heller, A. Fitzgibbon, "Efficient intersection of three quadrics
//! and applications in computer vision", CVPR 2016; [`crate::geometry::three_quadrics`]).
//!
//! Pixels `(u, v)` are relative to the principal point, pixels square, no skew: the camera matrix is, up to scale,
//! `P = [f r_1, f t_1; f r_2, f t_2; r_3, t_3]` (`r_k` the rows of `R`), with rows `P_1, P_2, P_3`. Each point
//! `X~ = (X, 1)` gives the radial equation `u P_2 . X~ - v P_1 . X~ = 0` (free of `P_3` and of the focal length):
//! four homogeneous equations in the eight entries of `(P_1, P_2)`, whose null space is spanned by four vectors,
//! so `(P_1, P_2) = N alpha`, `alpha = (a_1, a_2, a_3, 1)` once the scale is fixed. The remaining equations
//! `u_i P_3 . X~_i = P_1 . X~_i` (or `v_i P_3 . X~_i = P_2 . X~_i`, whichever of `u_i, v_i` is larger) give
//! `P_3 = A^-1 B alpha`, linear in `alpha`. A rotation's rows are orthogonal and of equal length, scaled here by
//! `f, f, 1`: the four constraints `P_1' . P_2' = 0`, `P_1' . P_3' = 0`, `P_2' . P_3' = 0` and
//! `|P_1'| = |P_2'|` (`P_k'` the first three entries) are quadrics in `a_1, a_2, a_3`. The first three go to
//! E3Q3 (up to 8 candidates); the fourth is left over, because four points over-determine the seven unknowns by
//! one equation, and measures each candidate: the two focal estimates `f_x = |P_1'| / |P_3'|`,
//! `f_y = |P_2'| / |P_3'|` agree for a solution of the problem. Each candidate gives `R` (the rows of `P`
//! normalized, the sign of `P` making `det P' > 0`), `f = (f_x + f_y) / 2` (positive by construction) and `t`.
//!
//! Returned: the candidates with every point in front of the camera whose focal estimates agree to
//! `ASPECT_TOLERANCE` (relative difference `|f_x - f_y| / (f_x + f_y) <= 1/3`, a ratio within `(1/2, 2)`), the
//! best agreement first. Noise-free data give the true pose first (agreement to rounding) and about one spurious
//! candidate in three instances; with noise the true pose's agreement degrades gracefully (on PoseLib's protocol
//! with 1 px of noise, median 0.006, 99 % below 0.47) while the spurious candidates' median is 0.3: a consensus
//! loop ranks the few candidates, a caller wanting one takes the first.
//!
//! Non-general cases give no pose: coplanar points (the four `X~_i` are then dependent and `A` is singular: the
//! radial null space no longer fixes `P_3`; a planar solver is needed), a point on the principal axis (`u = v = 0`
//! makes its radial equation vanish), non-finite input. Normalization: world points centred and scaled by their
//! largest distance from the centroid, pixels by their mean distance from the principal point.

use crate::geometry::three_quadrics::intersect_three_quadrics;
use crate::pose::Pose;
use nalgebra::{Matrix3, Matrix4, SMatrix, Vector2, Vector3, Vector4};

type V2 = Vector2<f64>;
type V3 = Vector3<f64>;

/// A pose with the camera's focal length (pixels), for pixels relative to the principal point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FocalPose {
    /// World -> camera.
    pub pose: Pose,
    /// Focal length in the pixels' unit (positive).
    pub focal: f64,
}

/// Candidates whose two focal estimates differ by more than this (relative to their sum) are no solution: `1 / 3`
/// is a ratio `f_x / f_y` within `(1/2, 2)`.
const ASPECT_TOLERANCE: f64 = 1.0 / 3.0;
/// A tetrahedron whose volume (six times it) is below this fraction of its longest edge cubed is coplanar.
const COPLANAR_RATIO: f64 = 1e-9;
/// A pixel closer to the principal point than this fraction of the mean distance is on the principal axis.
const ON_AXIS_RATIO: f64 = 1e-12;

/// Every pose and focal length (0 to 8, usually 1) of four world points and their pixels (relative to the
/// principal point, square pixels, zero skew) with all points in front of the camera; see the module
/// documentation for the candidates kept.
pub fn p4pf(points: &[V3; 4], pixels: &[V2; 4]) -> Vec<FocalPose> {
    let finite = points.iter().all(|p| p.iter().all(|v| v.is_finite()))
        && pixels.iter().all(|p| p.iter().all(|v| v.is_finite()));
    if !finite {
        return Vec::new();
    }
    let centre = (points[0] + points[1] + points[2] + points[3]) / 4.0;
    let radius = points
        .iter()
        .map(|p| (p - centre).norm())
        .fold(0.0, f64::max);
    let focal_unit = pixels.iter().map(|p| p.norm()).sum::<f64>() / 4.0;
    if !(radius > 0.0 && focal_unit > 0.0 && radius.is_finite() && focal_unit.is_finite()) {
        return Vec::new();
    }
    let x: [V3; 4] = std::array::from_fn(|i| (points[i] - centre) / radius);
    let uv: [V2; 4] = std::array::from_fn(|i| pixels[i] / focal_unit);
    if coplanar(&x) || uv.iter().any(|p| p.norm() <= ON_AXIS_RATIO) {
        return Vec::new();
    }
    let Some(camera) = CameraMatrices::new(&x, &uv) else {
        return Vec::new();
    };
    // The kept candidates in increasing mismatch, and their mismatches.
    let mut out: Vec<FocalPose> = Vec::with_capacity(8);
    let mut mismatches = [0.0; 8];
    for a in intersect_three_quadrics(&camera.quadrics()) {
        let Some((mismatch, focal, pose)) = camera.pose(&a, &x) else {
            continue;
        };
        if mismatch <= ASPECT_TOLERANCE && out.len() < mismatches.len() {
            // Back to the input units: X = centre + radius X', pixels = focal_unit uv.
            let t = pose.translation * radius - pose.rotation * centre;
            let pose = Pose::new(pose.rotation, t);
            if pose.is_finite() {
                let at = mismatches[..out.len()].partition_point(|m| *m <= mismatch);
                mismatches.copy_within(at..out.len(), at + 1);
                mismatches[at] = mismatch;
                out.insert(
                    at,
                    FocalPose {
                        pose,
                        focal: focal * focal_unit,
                    },
                );
            }
        }
    }
    out
}

/// Whether the four points are coplanar (see `COPLANAR_RATIO`).
fn coplanar(x: &[V3; 4]) -> bool {
    let (e1, e2, e3) = (x[1] - x[0], x[2] - x[0], x[3] - x[0]);
    let longest = [e1, e2, e3, x[2] - x[1], x[3] - x[1], x[3] - x[2]]
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max);
    e1.cross(&e2).dot(&e3).abs() <= COPLANAR_RATIO * longest.powi(3)
}

/// The camera matrix rows as linear functions of `alpha = (a_1, a_2, a_3, 1)`: `P_1 = N1 alpha`,
/// `P_2 = N2 alpha`, `P_3 = C alpha` (columns of 4-vectors).
struct CameraMatrices {
    n1: Matrix4<f64>,
    n2: Matrix4<f64>,
    c: Matrix4<f64>,
}

impl CameraMatrices {
    /// The null space of the radial equations and `P_3` from the others; `None` when they are degenerate.
    fn new(x: &[V3; 4], uv: &[V2; 4]) -> Option<Self> {
        let homogeneous = |i: usize| Vector4::new(x[i].x, x[i].y, x[i].z, 1.0);
        // Radial equations: -v X~ . P_1 + u X~ . P_2 = 0, rows of M (unknowns P_1 then P_2).
        let mut m = SMatrix::<f64, 8, 4>::zeros();
        for i in 0..4 {
            let h = homogeneous(i);
            for k in 0..4 {
                m[(k, i)] = -uv[i].y * h[k];
                m[(k + 4, i)] = uv[i].x * h[k];
            }
        }
        // The last four columns of the full Q of M^T's QR span the null space of M.
        let qr = m.qr();
        let mut basis = SMatrix::<f64, 8, 8>::identity();
        qr.q_tr_mul(&mut basis);
        let null = basis.fixed_rows::<4>(4).transpose();
        let n1: Matrix4<f64> = null.fixed_rows::<4>(0).into();
        let n2: Matrix4<f64> = null.fixed_rows::<4>(4).into();
        // u P_3 . X~ = P_1 . X~ (or with v and P_2): A P_3 = B alpha.
        let mut a = Matrix4::zeros();
        let mut b = Matrix4::zeros();
        for i in 0..4 {
            let h = homogeneous(i);
            let (w, rows) = if uv[i].x.abs() >= uv[i].y.abs() {
                (uv[i].x, &n1)
            } else {
                (uv[i].y, &n2)
            };
            a.set_row(i, &(h * w).transpose());
            b.set_row(i, &(rows.transpose() * h).transpose());
        }
        let c = a.try_inverse()? * b;
        c.iter()
            .all(|v| v.is_finite())
            .then_some(Self { n1, n2, c })
    }

    /// The three orthogonality constraints as quadrics in `(a_1, a_2, a_3)`.
    fn quadrics(&self) -> [[f64; 10]; 3] {
        let dot = |p: &Matrix4<f64>, q: &Matrix4<f64>| {
            // alpha^T (p'^T q') alpha, p' the first three rows (the rotation part).
            bilinear_quadric(&(p.fixed_rows::<3>(0).transpose() * q.fixed_rows::<3>(0)))
        };
        [
            dot(&self.n1, &self.n2),
            dot(&self.n1, &self.c),
            dot(&self.n2, &self.c),
        ]
    }

    /// The candidate of `a = (a_1, a_2, a_3)` in the normalized frame: the focal mismatch
    /// `|f_x - f_y| / (f_x + f_y)`, the focal length and the pose; `None` when a point is behind the camera or a
    /// row vanishes.
    fn pose(&self, a: &[f64; 3], x: &[V3; 4]) -> Option<(f64, f64, Pose)> {
        let alpha = Vector4::new(a[0], a[1], a[2], 1.0);
        let mut rows = [self.n1 * alpha, self.n2 * alpha, self.c * alpha];
        let block = |r: &[Vector4<f64>; 3]| Matrix3::from_fn(|i, j| r[i][j]);
        if block(&rows).determinant() < 0.0 {
            rows = rows.map(|r| -r);
        }
        let norms = rows.map(|r| r.fixed_rows::<3>(0).norm());
        if !norms.iter().all(|n| *n > 0.0 && n.is_finite()) {
            return None;
        }
        let (fx, fy) = (norms[0] / norms[2], norms[1] / norms[2]);
        let r = Matrix3::from_fn(|i, j| rows[i][j] / norms[i]);
        let t = V3::new(
            rows[0][3] / norms[0],
            rows[1][3] / norms[1],
            rows[2][3] / norms[2],
        );
        let in_front = x.iter().all(|p| r.row(2).dot(&p.transpose()) + t.z > 0.0);
        in_front.then_some((
            (fx - fy).abs() / (fx + fy),
            0.5 * (fx + fy),
            Pose::new(r, t),
        ))
    }
}

/// The quadric `alpha^T S alpha` in `(a_1, a_2, a_3)` with `alpha = (a_1, a_2, a_3, 1)` (order
/// [`crate::geometry::three_quadrics::MONOMIALS`]).
fn bilinear_quadric(s: &Matrix4<f64>) -> [f64; 10] {
    let sym = |i: usize, j: usize| s[(i, j)] + s[(j, i)];
    [
        s[(0, 0)],
        sym(0, 1),
        sym(0, 2),
        s[(1, 1)],
        sym(1, 2),
        s[(2, 2)],
        sym(0, 3),
        sym(1, 3),
        sym(2, 3),
        s[(3, 3)],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    /// PoseLib's protocol for P4Pf: rotation uniform, `t` uniform in [-1, 1]^3, bearings through a 70 degree
    /// field of view at depths uniform in [0.1, 10], focal length uniform in [100, 1000] pixels.
    struct Instance {
        pose: Pose,
        focal: f64,
        points: [V3; 4],
        pixels: [V2; 4],
    }

    fn instance(rng: &mut Rng) -> Instance {
        let pose = Pose::new(
            rng.rotation(),
            V3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
            ),
        );
        let focal = rng.uniform_in(100.0, 1000.0);
        let half = 35f64.to_radians().tan();
        let mut points = [V3::zeros(); 4];
        let mut pixels = [V2::zeros(); 4];
        for i in 0..4 {
            let (u, v) = (rng.uniform_in(-half, half), rng.uniform_in(-half, half));
            let camera = V3::new(u, v, 1.0).normalize() * rng.uniform_in(0.1, 10.0);
            points[i] = pose.rotation.transpose() * (camera - pose.translation);
            pixels[i] = V2::new(u, v) * focal;
        }
        Instance {
            pose,
            focal,
            points,
            pixels,
        }
    }

    /// The largest of the rotation angle, the translation error relative to the scene's size and the focal
    /// length's relative error.
    fn error(found: &FocalPose, inst: &Instance) -> f64 {
        let size = inst
            .points
            .iter()
            .map(|x| inst.pose.transform(x).norm())
            .fold(0.0, f64::max);
        rotation_angle(&found.pose.rotation, &inst.pose.rotation)
            .max((found.pose.translation - inst.pose.translation).norm() / size)
            .max((found.focal - inst.focal).abs() / inst.focal)
    }

    fn exact(found: &FocalPose, inst: &Instance, tol: f64) -> bool {
        error(found, inst) < tol
    }

    #[test]
    fn noise_free_poses_and_focals_are_exact() {
        let mut rng = Rng::new(31);
        let trials = 5000;
        let (mut hits, mut first, mut count) = (0, 0, 0);
        for _ in 0..trials {
            let inst = instance(&mut rng);
            let found = p4pf(&inst.points, &inst.pixels);
            assert!(found.len() <= 8);
            count += found.len();
            hits += found.iter().any(|f| exact(f, &inst, 1e-9)) as usize;
            first += found.first().is_some_and(|f| exact(f, &inst, 1e-9)) as usize;
            for f in &found {
                assert!(f.focal > 0.0);
                assert!(inst.points.iter().all(|x| f.pose.transform(x).z > 0.0));
            }
        }
        eprintln!(
            "p4pf: {hits}/{trials} exact, {first} first, {:.3} candidates each",
            count as f64 / trials as f64
        );
        assert!(hits as f64 >= 0.995 * trials as f64, "{hits}/{trials}");
        assert!(
            first as f64 >= 0.99 * trials as f64,
            "{first}/{trials} first"
        );
    }

    #[test]
    fn noisy_pixels_keep_the_candidate_nearest_the_truth() {
        // 1 px of noise: of E3Q3's candidates (in front), the one nearest the true rotation is kept by the focal
        // agreement test.
        let mut rng = Rng::new(32);
        let trials = 2000;
        let (mut kept, mut any) = (0, 0);
        for _ in 0..trials {
            let mut inst = instance(&mut rng);
            for p in &mut inst.pixels {
                *p += V2::new(rng.normal(), rng.normal());
            }
            let found = p4pf(&inst.points, &inst.pixels);
            assert!(found.iter().all(|f| f.focal > 0.0 && f.pose.is_finite()));
            let centre = inst.points.iter().sum::<V3>() / 4.0;
            let radius = inst
                .points
                .iter()
                .map(|p| (p - centre).norm())
                .fold(0.0, f64::max);
            let unit = inst.pixels.iter().map(|p| p.norm()).sum::<f64>() / 4.0;
            let x = inst.points.map(|p| (p - centre) / radius);
            let camera = CameraMatrices::new(&x, &inst.pixels.map(|p| p / unit)).unwrap();
            let angle = |r: &Matrix3<f64>| rotation_angle(r, &inst.pose.rotation);
            let nearest = intersect_three_quadrics(&camera.quadrics())
                .iter()
                .filter_map(|a| camera.pose(a, &x))
                .map(|(_, _, pose)| angle(&pose.rotation))
                .fold(f64::INFINITY, f64::min);
            if nearest.is_finite() {
                any += 1;
                kept += found
                    .iter()
                    .any(|f| (angle(&f.pose.rotation) - nearest).abs() < 1e-12)
                    as usize;
            }
        }
        assert!(kept as f64 >= 0.97 * any as f64, "{kept}/{any}");
    }

    #[test]
    fn units_do_not_matter() {
        let mut rng = Rng::new(33);
        let trials = 1000;
        let mut hits = 0;
        for _ in 0..trials {
            let inst = instance(&mut rng);
            // Millimetres, 30 m from the origin, and pixels of a quarter of the size (the focal length quadruples).
            let (k, shift) = (1e3, V3::new(-3e4, 5e3, 2e4));
            let points = inst.points.map(|x| x * k + shift);
            let pixels = inst.pixels.map(|p| p * 4.0);
            let truth = Instance {
                pose: Pose::new(
                    inst.pose.rotation,
                    inst.pose.translation * k - inst.pose.rotation * shift,
                ),
                focal: inst.focal * 4.0,
                points,
                pixels,
            };
            hits += p4pf(&points, &pixels)
                .iter()
                .any(|f| exact(f, &truth, 1e-8)) as usize;
        }
        assert!(hits as f64 >= 0.995 * trials as f64, "{hits}/{trials}");
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let mut rng = Rng::new(34);
        let inst = instance(&mut rng);
        let (x, uv) = (inst.points, inst.pixels);
        // Coplanar points (the fourth in the plane of the first three), coincident points.
        let mut flat = x;
        flat[3] = x[0] + (x[1] - x[0]) * 0.3 + (x[2] - x[0]) * 0.5;
        assert!(p4pf(&flat, &uv).is_empty());
        assert!(p4pf(&[x[0], x[0], x[0], x[0]], &uv).is_empty());
        // A pixel at the principal point, all pixels there, non-finite values.
        let mut axis = uv;
        axis[2] = V2::zeros();
        assert!(p4pf(&x, &axis).is_empty());
        assert!(p4pf(&x, &[V2::zeros(); 4]).is_empty());
        let mut nan = uv;
        nan[1].x = f64::NAN;
        assert!(p4pf(&x, &nan).is_empty());
        let mut inf = x;
        inf[0].z = f64::INFINITY;
        assert!(p4pf(&inf, &uv).is_empty());
        // Nearly coplanar or nearly on the axis: whatever comes back is finite.
        for eps in [1e-10, 1e-7, 1e-4] {
            let mut thin = flat;
            thin[3] += (x[1] - x[0]).cross(&(x[2] - x[0])) * eps;
            let mut near = uv;
            near[2] = V2::new(eps, -eps);
            for f in p4pf(&thin, &uv).into_iter().chain(p4pf(&x, &near)) {
                assert!(f.pose.is_finite() && f.focal.is_finite() && f.focal > 0.0);
            }
        }
    }

    /// Timing (1e5 calls); run with `--ignored --nocapture`.
    #[test]
    #[ignore]
    fn timing() {
        let mut rng = Rng::new(35);
        let problems: Vec<Instance> = (0..20000).map(|_| instance(&mut rng)).collect();
        let start = std::time::Instant::now();
        let count: usize = (0..5)
            .map(|_| {
                problems
                    .iter()
                    .map(|p| p4pf(&p.points, &p.pixels).len())
                    .sum::<usize>()
            })
            .sum();
        let per_call = start.elapsed().as_secs_f64() / 1e5 * 1e6;
        eprintln!(
            "p4pf {per_call:.3} us per call, {:.2} candidates",
            count as f64 / 1e5
        );
    }

    /// The success share on instances written by a script (one instance a line: R row-major, t, scale, focal,
    /// then per point X, ray origin, ray direction, pixel), the path in `RESECT_P4PF_INSTANCES`; run with
    /// `--ignored --nocapture`.
    #[test]
    #[ignore]
    fn success_share_on_external_instances() {
        let Ok(path) = std::env::var("RESECT_P4PF_INSTANCES") else {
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
            let pose = Pose::new(
                Matrix3::from_row_slice(&v[..9]),
                V3::new(v[9], v[10], v[11]),
            );
            let at = |i: usize, k: usize| 14 + 11 * i + k;
            let inst = Instance {
                pose,
                focal: v[13],
                points: std::array::from_fn(|i| V3::new(v[at(i, 0)], v[at(i, 1)], v[at(i, 2)])),
                pixels: std::array::from_fn(|i| V2::new(v[at(i, 9)], v[at(i, 10)])),
            };
            let found = p4pf(&inst.points, &inst.pixels);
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
            "p4pf: {n} instances, {:.2} candidates each; true pose to 1e-9: {:.4} % (first: {:.4} %), to 1e-6: {:.4} %; \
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
