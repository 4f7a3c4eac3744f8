//! A pose from three world points on three rays: the ray parameters polished by Newton's method on the side
//! equations, then the rigid transform of the world triangle onto the triangle on the rays (Chen & Chang 2004,
//! Section 3.1, the last step of NP3P and of its special cases).

use crate::geometry::rigid::fit_rigid;
use crate::pose::Pose;
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// Lines whose direction sine is below this count as parallel (feet by projection, the partially parallel case).
pub const PARALLEL_SINE: f64 = 1e-9;
/// After polishing, the side equations must hold to this (normalized squared lengths).
const SIDE_TOLERANCE: f64 = 1e-10;
/// Newton steps on the ray parameters.
const NEWTON_STEPS: usize = 8;

/// The pose that puts the points `p` on the rays `(c, v)` at ray parameters polished from `s0` (Newton on the
/// side equations, `side2` = the squared sides `|p0 p1|, |p0 p2|, |p1 p2|`); `None` for a spurious start or a
/// point behind its ray (`s_k <= 0`).
pub(crate) fn pose_on_rays(
    p: &[V3; 3],
    c: &[V3; 3],
    v: &[V3; 3],
    side2: &[f64; 3],
    s0: [f64; 3],
) -> Option<Pose> {
    let s = polish_ray_parameters(c, v, side2, s0)?;
    if s.iter().any(|sk| *sk <= 0.0) {
        return None;
    }
    let q = [c[0] + v[0] * s[0], c[1] + v[1] * s[1], c[2] + v[2] * s[2]];
    rigid_from_triangles(p, &q)
}

/// The rigid transform taking the triangle `p` onto the congruent triangle `q`. For three exact pairs this is the
/// Arun/Umeyama least-squares fit ([`fit_rigid`]), which is used when the triads below cannot be formed; the
/// closed form maps the orthonormal triad of `p` (first side, normal, their cross product) onto that of `q`, whose
/// error grows like `longest / height` of the triangle instead of the square of it through the cross-covariance's
/// second singular value, which matters for thin triangles.
pub(crate) fn rigid_from_triangles(p: &[V3; 3], q: &[V3; 3]) -> Option<Pose> {
    let triad = |x: &[V3; 3]| -> Option<Matrix3<f64>> {
        let e1 = (x[1] - x[0]).try_normalize(1e-300)?;
        let n = (x[1] - x[0]).cross(&(x[2] - x[0])).try_normalize(1e-300)?;
        Some(Matrix3::from_columns(&[e1, n, e1.cross(&n)]))
    };
    let r = match (triad(p), triad(q)) {
        (Some(a), Some(b)) => b * a.transpose(),
        _ => {
            let (r, t) = fit_rigid(p, q, None)?;
            return Some(Pose::new(r, t));
        }
    };
    let r = crate::pose::nearest_rotation(&r);
    let (pc, qc) = ((p[0] + p[1] + p[2]) / 3.0, (q[0] + q[1] + q[2]) / 3.0);
    Some(Pose::new(r, qc - r * pc))
}

/// Newton's method on `|Q_i - Q_j|^2 = D_ij^2` in the ray parameters; `None` when the equations do not hold
/// to [`SIDE_TOLERANCE`] afterwards (a spurious root).
pub(crate) fn polish_ray_parameters(
    c: &[V3; 3],
    v: &[V3; 3],
    side2: &[f64; 3],
    mut s: [f64; 3],
) -> Option<[f64; 3]> {
    const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];
    let residual = |s: &[f64; 3]| {
        let q = [c[0] + v[0] * s[0], c[1] + v[1] * s[1], c[2] + v[2] * s[2]];
        let f = Vector3::from_fn(|k, _| {
            let (i, j) = PAIRS[k];
            (q[i] - q[j]).norm_squared() - side2[k]
        });
        (f, q)
    };
    let (mut f, mut q) = residual(&s);
    for _ in 0..NEWTON_STEPS {
        if f.amax() == 0.0 {
            break;
        }
        let mut jac = Matrix3::zeros();
        for (k, &(i, j)) in PAIRS.iter().enumerate() {
            let d = q[i] - q[j];
            jac[(k, i)] = 2.0 * d.dot(&v[i]);
            jac[(k, j)] = -2.0 * d.dot(&v[j]);
        }
        let Some(step) = solve3(&jac, &(-f)) else {
            break;
        };
        let trial = [s[0] + step[0], s[1] + step[1], s[2] + step[2]];
        let (ft, qt) = residual(&trial);
        if ft.amax().is_nan() || ft.amax() >= f.amax() {
            break;
        }
        (s, f, q) = (trial, ft, qt);
    }
    (f.amax() <= SIDE_TOLERANCE && s.iter().all(|x| x.is_finite())).then_some(s)
}

/// `a x = b` for a 3 x 3 system by the adjugate (Cramer's rule); `None` when `a` is singular or the solution is
/// not finite. Newton steps on three equations do not need pivoting's accuracy (a step that does not lower the
/// residual is rejected), and this is several times cheaper than an LU factorization.
fn solve3(a: &Matrix3<f64>, b: &V3) -> Option<V3> {
    let (c0, c1, c2) = (a.column(0), a.column(1), a.column(2));
    let (x0, x1, x2) = (c1.cross(&c2), c2.cross(&c0), c0.cross(&c1));
    let det = c0.dot(&x0);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    // Rows of the inverse are the cross products over the determinant.
    let x = V3::new(x0.dot(b), x1.dot(b), x2.dot(b)) / det;
    x.iter().all(|v| v.is_finite()).then_some(x)
}
