//! The generalized three-point pose (gP3P) by the intersection of three quadrics: Z. Kukelova, J. Heller,
//! A. Fitzgibbon, "Efficient intersection of three quadrics and applications in computer vision", CVPR 2016 (the
//! generalized absolute pose is one of its applications), on [`crate::geometry::three_quadrics`]. The problem and
//! its 8 solutions: D. Nister, H. Stewenius, "A minimal solution to the generalised 3-point pose problem",
//! CVPR 2004.
//!
//! Three world points `X_i` lie on the rays `p_i + s_i d_i` of the device: `R X_i + t - p_i = s_i d_i`, `s_i > 0`.
//! Each ray gives two equations (the components orthogonal to `d_i`), six in all, linear in `t` and in `R`:
//! `n . (R X_i + t - p_i) = 0` for `n` orthogonal to `d_i`. Their combinations free of `t` are the triples
//! `(n_0, n_1, n_2)` with `n_i . d_i = 0` and `n_0 + n_1 + n_2 = 0`, a space of dimension three:
//! `n_0 = w_0 a_0 + w_1 b_0`, `n_1 = w_2 a_1 + w_3 b_1` in tangent bases of `d_0`, `d_1`, and `n_2 = -(n_0 + n_1)`
//! orthogonal to `d_2`, i.e. `w` orthogonal to `c = (a_0 . d_2, b_0 . d_2, a_1 . d_2, b_1 . d_2)`. An orthonormal
//! basis of that complement (a Householder reflection of `c`) gives three constraints, linear in `R`,
//! `n_0 . (R (X_0 - X_2) - (p_0 - p_2)) + n_1 . (R (X_1 - X_2) - (p_1 - p_2)) = 0`. With `R` in Cayley parameters
//! each is a quadric ([`cayley_quadric`]); E3Q3 gives up to 8 rotations. For each, `t` is the least-squares
//! solution of the six equations, `t = (sum P_i)^-1 sum P_i (p_i - R X_i)`, `P_i = I - d_i d_i^T` (exact for an
//! exact rotation), and a pose is kept when every ray parameter `s_i = d_i . (R X_i + t - p_i)` is positive.
//!
//! The Cayley form misses the half turns, and its parameters grow like `tan(angle / 2)` near them. The world is
//! turned first by a fixed rotation `R_0` ([`PRE_ROTATION`]) and `R = R' R_0` is solved for `R'`: the common
//! poses (the identity, the quarter and half turns about the axes, the 24 rotations of a cube) are then at least
//! 10.5 degrees from the half turns of `R'` (`|q| < 11`). Over rotations uniform on SO(3) any fixed (or random)
//! `R_0` leaves the same share near a half turn. Those keep their digits (E3Q3 finds its large roots to full
//! relative precision: poses 1e-6 rad from a half turn, `|q| = 2e6`, are exact to 1e-9, see the tests); only
//! rotations within about 1e-8 rad of a half turn relative to `R_0` are lost (their root is at infinity).
//!
//! Normalization: world points centred and both frames scaled by the longest side of the world triangle, device
//! origins centred. Degenerate input (non-finite values, zero directions, coincident or collinear points, rays
//! all parallel, a system whose solutions form a curve) gives no pose. The poses are those of
//! [`super::np3p`] (Chen & Chang's octic in a ray parameter) on random problems, at about a fifth of its time.
//! Speed: stack arrays throughout; the returned poses are the only allocation besides E3Q3's.

use crate::geometry::tangent::tangent_basis;
use crate::geometry::three_quadrics::{cayley_quadric, cayley_rotation, intersect_three_quadrics};
use crate::geometry::unit_direction;
use crate::pose::{matrix_from_quaternion, Pose};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

type V3 = Vector3<f64>;

/// The fixed turn of the world (a quaternion `(w, x, y, z)`, normalized when used): chosen so that none of the 24
/// rotations of a cube is within 10.5 degrees of a half turn relative to it.
pub const PRE_ROTATION: [f64; 4] = [0.56, 0.70, 0.43, -0.10];
/// A world triangle whose doubled area is below this fraction of its longest squared side is collinear.
const COLLINEAR_RATIO: f64 = 1e-9;

/// Every pose (0 to 8) putting the three world points on the three rays `origins[i] + s directions[i]` (device
/// frame, any non-zero direction lengths) with `s > 0`; `R X + t` is the point in the device frame.
pub fn gp3p(points: &[V3; 3], origins: &[V3; 3], directions: &[V3; 3]) -> Vec<Pose> {
    let finite = |v: &V3| v.iter().all(|x| x.is_finite());
    if !(points.iter().all(finite) && origins.iter().all(finite)) {
        return Vec::new();
    }
    let Some(d) = unit_directions(directions) else {
        return Vec::new();
    };
    let (e1, e2) = (points[1] - points[0], points[2] - points[0]);
    let longest2 = e1
        .norm_squared()
        .max(e2.norm_squared())
        .max((points[2] - points[1]).norm_squared());
    if !(longest2 > 0.0 && longest2.is_finite())
        || e1.cross(&e2).norm() <= COLLINEAR_RATIO * longest2
    {
        return Vec::new();
    }
    let scale = longest2.sqrt();
    let world_centre = (points[0] + points[1] + points[2]) / 3.0;
    let device_centre = (origins[0] + origins[1] + origins[2]) / 3.0;
    let x: [V3; 3] = std::array::from_fn(|i| (points[i] - world_centre) / scale);
    let p: [V3; 3] = std::array::from_fn(|i| (origins[i] - device_centre) / scale);
    let Some(translation) = TranslationSolver::new(&d, &p) else {
        return Vec::new();
    };
    // The world turned by R0: R X = R' (R0 X).
    let r0 = matrix_from_quaternion(PRE_ROTATION);
    let turned: [V3; 3] = std::array::from_fn(|i| r0 * x[i]);
    let Some(quadrics) = rotation_quadrics(&turned, &p, &d) else {
        return Vec::new();
    };
    let mut poses = Vec::with_capacity(8);
    // E3Q3's points are distinct, and so are their rotations.
    for q in intersect_three_quadrics(&quadrics) {
        let r_turned = cayley_rotation(&q);
        let y: [V3; 3] = std::array::from_fn(|i| r_turned * turned[i]);
        let t = translation.solve(&y);
        if (0..3).all(|i| d[i].dot(&(y[i] + t)) > translation.depth_offsets[i]) {
            let r = r_turned * r0;
            let t = t * scale + device_centre - r * world_centre;
            if (r.sum() + t.sum()).is_finite() {
                poses.push(Pose::new(r, t));
            }
        }
    }
    poses
}

/// The directions at unit length; `None` for a zero or non-finite one.
fn unit_directions(directions: &[V3; 3]) -> Option<[V3; 3]> {
    Some([
        unit_direction(&directions[0])?,
        unit_direction(&directions[1])?,
        unit_direction(&directions[2])?,
    ])
}

/// The three quadrics in the Cayley parameters of `R'` (normalized world points turned by `R_0`, `x`, origins
/// `p`, unit directions `d`); `None` when the rays are all parallel.
fn rotation_quadrics(x: &[V3; 3], p: &[V3; 3], d: &[V3; 3]) -> Option<[[f64; 10]; 3]> {
    let (a0, b0) = tangent_basis(&d[0]);
    let (a1, b1) = tangent_basis(&d[1]);
    let c = Vector4::new(a0.dot(&d[2]), b0.dot(&d[2]), a1.dot(&d[2]), b1.dot(&d[2]));
    let basis = orthogonal_complement(&c)?;
    let (d02, d12) = (x[0] - x[2], x[1] - x[2]);
    let (p02, p12) = (p[0] - p[2], p[1] - p[2]);
    Some(std::array::from_fn(|k| {
        let w = basis[k];
        let n0 = a0 * w[0] + b0 * w[1];
        let n1 = a1 * w[2] + b1 * w[3];
        let g = n0 * d02.transpose() + n1 * d12.transpose();
        cayley_quadric(&g, n0.dot(&p02) + n1.dot(&p12))
    }))
}

/// An orthonormal basis of the complement of `c` in R^4: the columns of the Householder reflection taking `c` to
/// an axis, but that axis's; `None` for a zero `c`.
fn orthogonal_complement(c: &Vector4<f64>) -> Option<[Vector4<f64>; 3]> {
    let k = c.iamax();
    let norm = c.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return None;
    }
    let mut v = *c;
    v[k] += norm.copysign(c[k]);
    let h = Matrix4::identity() - v * v.transpose() * (2.0 / v.norm_squared());
    let mut out = [Vector4::zeros(); 3];
    for (slot, j) in out.iter_mut().zip((0..4).filter(|&j| j != k)) {
        *slot = h.column(j).into();
    }
    Some(out)
}

/// The least-squares translation of a rotation: `t = M^-1 sum P_i (p_i - R X_i)`, `P_i = I - d_i d_i^T`,
/// `M = sum P_i` (inverted once, with `sum P_i p_i`), and the ray parameter offsets `d_i . p_i`.
struct TranslationSolver {
    d: [V3; 3],
    inverse: Matrix3<f64>,
    projected_origins: V3,
    depth_offsets: [f64; 3],
}

impl TranslationSolver {
    /// `None` when the rays are all parallel (`M` singular).
    fn new(d: &[V3; 3], p: &[V3; 3]) -> Option<Self> {
        let m = Matrix3::identity() * 3.0
            - (d[0] * d[0].transpose() + d[1] * d[1].transpose() + d[2] * d[2].transpose());
        // M's eigenvalues lie in [0, 3]; the smallest is about the squared sine between the rays.
        if m.determinant() <= 1e-18 {
            return None;
        }
        let project = |v: &V3, i: usize| v - d[i] * d[i].dot(v);
        Some(Self {
            d: *d,
            inverse: m.try_inverse()?,
            projected_origins: project(&p[0], 0) + project(&p[1], 1) + project(&p[2], 2),
            depth_offsets: std::array::from_fn(|i| d[i].dot(&p[i])),
        })
    }

    /// `t` for the rotated points `y_i = R X_i`.
    fn solve(&self, y: &[V3; 3]) -> V3 {
        let d = &self.d;
        let projected = (0..3).fold(V3::zeros(), |acc, i| acc + y[i] - d[i] * d[i].dot(&y[i]));
        self.inverse * (self.projected_origins - projected)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::gpnp::np3p::np3p;
    use crate::pose::{matrix_from_rvec, rotation_angle};
    use crate::rng::Rng;

    /// A generalized problem with its true pose and the world's scale (the device sees `scale R X + t`).
    pub(crate) struct Instance {
        pub pose: Pose,
        pub scale: f64,
        pub points: Vec<V3>,
        pub origins: Vec<V3>,
        pub directions: Vec<V3>,
    }

    /// PoseLib's generalized protocol (its benchmark's problem generator): `t` uniform in [-1, 1]^3, rotation
    /// uniform, ray origins N(0, I), bearings through a 70 degree field of view, depths uniform in [0.1, 10].
    pub(crate) fn instance(rng: &mut Rng, n: usize) -> Instance {
        scaled_instance(rng, n, 1.0)
    }

    /// [`instance`] of a world seen at `scale`: the device points are the same, the world points `X` satisfy
    /// `scale R X + t = device point`.
    pub(crate) fn scaled_instance(rng: &mut Rng, n: usize, scale: f64) -> Instance {
        let pose = Pose::new(
            rng.rotation(),
            V3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
            ),
        );
        let half = 35f64.to_radians().tan();
        let (mut points, mut origins, mut directions) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let o = V3::new(rng.normal(), rng.normal(), rng.normal());
            let dir = V3::new(
                rng.uniform_in(-half, half),
                rng.uniform_in(-half, half),
                1.0,
            )
            .normalize();
            let device = o + dir * rng.uniform_in(0.1, 10.0);
            points.push(pose.rotation.transpose() * (device - pose.translation) / scale);
            origins.push(o);
            directions.push(dir);
        }
        Instance {
            pose,
            scale,
            points,
            origins,
            directions,
        }
    }

    /// Whether `found` is `truth` to `tol`: rotation angle, translation relative to the scene's size.
    pub(crate) fn close(found: &Pose, truth: &Pose, size: f64, tol: f64) -> bool {
        rotation_angle(&found.rotation, &truth.rotation) < tol
            && (found.translation - truth.translation).norm() < tol * size
    }

    /// The largest distance of a point from the device origin (the size translations are relative to).
    pub(crate) fn scene_size(inst: &Instance) -> f64 {
        inst.points
            .iter()
            .map(|x| (inst.pose.rotation * x * inst.scale + inst.pose.translation).norm())
            .fold(0.0, f64::max)
    }

    fn arrays(inst: &Instance) -> ([V3; 3], [V3; 3], [V3; 3]) {
        let a = |v: &Vec<V3>| [v[0], v[1], v[2]];
        (a(&inst.points), a(&inst.origins), a(&inst.directions))
    }

    #[test]
    fn noise_free_poses_are_exact() {
        let mut rng = Rng::new(21);
        let trials = 5000;
        let mut hits = 0;
        for _ in 0..trials {
            let inst = instance(&mut rng, 3);
            let (x, o, d) = arrays(&inst);
            let poses = gp3p(&x, &o, &d);
            assert!(poses.len() <= 8);
            let size = scene_size(&inst);
            hits += poses.iter().any(|p| close(p, &inst.pose, size, 1e-9)) as usize;
            for pose in &poses {
                for i in 0..3 {
                    let s = d[i].dot(&(pose.transform(&x[i]) - o[i]));
                    assert!(s > 0.0);
                    let off = (pose.transform(&x[i]) - o[i] - d[i] * s).norm();
                    assert!(off < 1e-7 * size, "{off}");
                }
            }
        }
        eprintln!("gp3p: {hits}/{trials}");
        assert!(hits as f64 >= 0.995 * trials as f64, "{hits}/{trials}");
    }

    /// Whether the two pose sets agree: every pose of one is in the other (to `tol`).
    fn same_sets(a: &[Pose], b: &[Pose], size: f64, tol: f64) -> bool {
        a.iter().all(|p| b.iter().any(|q| close(p, q, size, tol)))
            && b.iter().all(|p| a.iter().any(|q| close(p, q, size, tol)))
    }

    #[test]
    fn the_solutions_are_those_of_np3p() {
        let mut rng = Rng::new(22);
        let trials = 2000;
        let mut same = 0;
        for _ in 0..trials {
            let inst = instance(&mut rng, 3);
            let (x, o, d) = arrays(&inst);
            let ours = gp3p(&x, &o, &d);
            let theirs = np3p(&x, (&o, &d));
            same += same_sets(&ours, &theirs, scene_size(&inst), 1e-6) as usize;
        }
        assert!(
            same as f64 >= 0.999 * trials as f64,
            "{same}/{trials} equal sets"
        );
    }

    #[test]
    fn central_cameras_and_any_units() {
        let mut rng = Rng::new(23);
        let trials = 1000;
        let (mut central, mut moved) = (0, 0);
        for _ in 0..trials {
            // One centre: the P3P case (up to 4 poses).
            let mut inst = instance(&mut rng, 3);
            let centre = inst.origins[0];
            for i in 0..3 {
                let device = inst.pose.transform(&inst.points[i]);
                inst.origins[i] = centre;
                inst.directions[i] = (device - centre).normalize() * 3.0;
            }
            let (x, o, d) = arrays(&inst);
            let poses = gp3p(&x, &o, &d);
            assert!(poses.len() <= 4, "{}", poses.len());
            central += poses
                .iter()
                .any(|p| close(p, &inst.pose, scene_size(&inst), 1e-9))
                as usize;
            // Kilometres, far from the origin: the same pose in the new units.
            let inst = instance(&mut rng, 3);
            let (k, shift) = (1e3, V3::new(4e5, -2e5, 1e5));
            let x = [0, 1, 2].map(|i| inst.points[i] * k + shift);
            let o = [0, 1, 2].map(|i| inst.origins[i] * k);
            let d = [inst.directions[0], inst.directions[1], inst.directions[2]];
            let truth = Pose::new(
                inst.pose.rotation,
                inst.pose.translation * k - inst.pose.rotation * shift,
            );
            let size = scene_size(&inst) * k + shift.norm();
            moved += gp3p(&x, &o, &d)
                .iter()
                .any(|p| close(p, &truth, size, 1e-9)) as usize;
        }
        assert!(
            central as f64 >= 0.995 * trials as f64,
            "central {central}/{trials}"
        );
        assert!(
            moved as f64 >= 0.995 * trials as f64,
            "moved {moved}/{trials}"
        );
    }

    #[test]
    fn near_half_turns_of_the_pre_rotation_keep_their_digits() {
        // R R0^T a half turn but for `delta` radians: Cayley parameters of size 2 / delta.
        let mut rng = Rng::new(24);
        let r0 = matrix_from_quaternion(PRE_ROTATION);
        for delta in [1e-2, 1e-4, 1e-6] {
            let (mut hits, trials) = (0, 300);
            for _ in 0..trials {
                let mut inst = instance(&mut rng, 3);
                let device: Vec<V3> = inst.points.iter().map(|x| inst.pose.transform(x)).collect();
                let axis = rng.unit_vector();
                inst.pose.rotation =
                    matrix_from_rvec(&(axis * (std::f64::consts::PI - delta))) * r0;
                let (r, t) = (inst.pose.rotation, inst.pose.translation);
                inst.points = device.iter().map(|y| r.transpose() * (y - t)).collect();
                let (x, o, d) = arrays(&inst);
                hits += gp3p(&x, &o, &d)
                    .iter()
                    .any(|p| close(p, &inst.pose, scene_size(&inst), 1e-9))
                    as usize;
            }
            assert!(
                hits as f64 >= 0.99 * trials as f64,
                "delta {delta}: {hits}/{trials}"
            );
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let mut rng = Rng::new(25);
        let inst = instance(&mut rng, 3);
        let (x, o, d) = arrays(&inst);
        let none = |x: &[V3; 3], o: &[V3; 3], d: &[V3; 3]| gp3p(x, o, d).is_empty();
        // Coincident and collinear world points.
        assert!(none(&[x[0], x[0], x[2]], &o, &d));
        assert!(none(&[x[0], x[1], x[0] * 2.0 - x[1]], &o, &d));
        // Non-finite values, zero directions.
        let mut bad = x;
        bad[1].y = f64::NAN;
        assert!(none(&bad, &o, &d));
        let mut bad = o;
        bad[2].x = f64::INFINITY;
        assert!(none(&x, &bad, &d));
        let mut bad = d;
        bad[0] = V3::zeros();
        assert!(none(&x, &o, &bad));
        // Rays all parallel (an orthographic device): infinitely many poses.
        assert!(none(&x, &o, &[d[0], d[0] * 2.0, d[0]]));
        // Whatever comes back from near-degenerate input is finite.
        for eps in [1e-12, 1e-8, 1e-4] {
            let thin = [x[0], x[1], x[0] * 2.0 - x[1] + V3::new(eps, -eps, eps)];
            let near_parallel = [
                d[0],
                d[0] + V3::new(eps, 0.0, 0.0),
                d[0] + V3::new(0.0, eps, 0.0),
            ];
            for pose in gp3p(&thin, &o, &d)
                .into_iter()
                .chain(gp3p(&x, &o, &near_parallel))
            {
                assert!(pose.is_finite());
            }
        }
    }

    /// Timing (1e5 calls of gp3p and of np3p on the same instances) and the solution sets compared; run with
    /// `--ignored --nocapture`.
    #[test]
    #[ignore]
    fn timing_against_np3p() {
        let mut rng = Rng::new(26);
        let problems: Vec<([V3; 3], [V3; 3], [V3; 3])> =
            (0..20000).map(|_| arrays(&instance(&mut rng, 3))).collect();
        type Solver<'a> = &'a dyn Fn(&[V3; 3], &[V3; 3], &[V3; 3]) -> usize;
        let time = |solve: Solver| {
            let start = std::time::Instant::now();
            let count: usize = (0..5)
                .map(|_| {
                    problems
                        .iter()
                        .map(|(x, o, d)| solve(x, o, d))
                        .sum::<usize>()
                })
                .sum();
            (
                start.elapsed().as_secs_f64() / (5.0 * problems.len() as f64) * 1e6,
                count as f64 / 1e5,
            )
        };
        let (ours, n_ours) = time(&|x, o, d| gp3p(x, o, d).len());
        let (theirs, n_theirs) = time(&|x, o, d| np3p(x, (o, d)).len());
        eprintln!("gp3p {ours:.3} us ({n_ours:.2} poses), np3p {theirs:.3} us ({n_theirs:.2} poses) per call");
    }

    /// The success share on instances written by a script (one instance a line: R row-major, t, scale, focal,
    /// then per point X, ray origin, ray direction, pixel), the path in `RESECT_GP3P_INSTANCES`; run with
    /// `--ignored --nocapture`.
    #[test]
    #[ignore]
    fn success_share_on_external_instances() {
        let Ok(path) = std::env::var("RESECT_GP3P_INSTANCES") else {
            return;
        };
        let text = std::fs::read_to_string(path).unwrap();
        let (mut n, mut strict, mut loose, mut count) = (0, 0, 0, 0);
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
            let at = |i: usize, k: usize| {
                V3::new(v[14 + 11 * i + k], v[15 + 11 * i + k], v[16 + 11 * i + k])
            };
            let inst = Instance {
                pose,
                scale: 1.0,
                points: (0..3).map(|i| at(i, 0)).collect(),
                origins: (0..3).map(|i| at(i, 3)).collect(),
                directions: (0..3).map(|i| at(i, 6)).collect(),
            };
            let (x, o, d) = arrays(&inst);
            let poses = gp3p(&x, &o, &d);
            let size = scene_size(&inst);
            n += 1;
            count += poses.len();
            strict += poses.iter().any(|p| close(p, &pose, size, 1e-9)) as usize;
            loose += poses.iter().any(|p| close(p, &pose, size, 1e-6)) as usize;
            let error = |p: &Pose| {
                rotation_angle(&p.rotation, &pose.rotation)
                    .max((p.translation - pose.translation).norm() / size)
            };
            errors.push(poses.iter().map(error).fold(f64::INFINITY, f64::min));
        }
        errors.sort_by(f64::total_cmp);
        eprintln!(
            "gp3p: {n} instances, {:.2} poses each; true pose to 1e-9: {:.4} %, to 1e-6: {:.4} %; error median {:.2e}, \
             99 % {:.2e}",
            count as f64 / n as f64,
            100.0 * strict as f64 / n as f64,
            100.0 * loose as f64 / n as f64,
            errors[n / 2],
            errors[n * 99 / 100]
        );
    }
}
