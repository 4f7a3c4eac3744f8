//! Initialization of the NPnP problem: Algorithm 1 of C.-S. Chen, W.-Y. Chang, "On pose recovery for generalized
//! visual sensors", IEEE TPAMI 26(7), 2004, Section 4.1.
//!
//! Step 1, repeated `K` times ([`InitOptions::triples`], the paper's 100): draw three correspondences at random
//! (seeded, [`crate::rng::Rng`]); drop the triple (Step 1.2) when
//! 1. its three rays are too parallel to each other: the largest angle between two of the lines
//!    (`acos |v_i . v_j|`) is below [`InitOptions::parallel_angle_deg`] (near the orthographic singular case);
//! 2. its world points are too collinear: the smallest angle of the world triangle is below
//!    [`InitOptions::collinear_angle_deg`] (the paper tests the angle at `P_i`; the smallest angle also catches a
//!    triangle that is flat at another vertex);
//! 3. its "image triangle" is too small: for rays the image points are the directions, so the area of the
//!    triangle spanned by the tips of the three unit directions (about half the solid angle they subtend) below
//!    [`InitOptions::min_image_area`] drops it.
//!
//! Step 1.3 computes the poses of the triple. By default (as in the paper's simulations) the device is
//! approximated by a perspective camera: the virtual centre `P_c` of eq. (15) (the point nearest all lines) and
//! the infinite-plane strategy (each approximated line passes through `P_c` parallel to its ray, so the
//! approximation error is the constant `dist(P_c, l_m)` whatever the depth of the point, and it stays defined when
//! the rays are nearly parallel), then P3P ([`crate::pnp::p3p::p3p`]) on the bearings `v_m` from `P_c`. With
//! [`InitOptions::exact_triples`] the exact NP3P solutions of Section 3.1 ([`super::np3p::np3p`]) are used
//! instead (exact on noise-free data, slower).
//!
//! Step 1.4 scores every candidate by the SSD of eq. (18) over all points, reported as the mean squared distance
//! `e(R, t)`; the distance is to the ray (the closest point clamped to `s >= 0`), which equals the paper's
//! distance to the line when the points are in front and penalizes poses that put points behind their rays.
//! Step 2 keeps the smallest; here every candidate is returned ranked, so that Algorithm 2 can restart from each.
//!
//! When no triple survives the dropping rules in `K` draws (a device with a tiny field of view), `K` more triples
//! are drawn under the collinearity rule only.

use super::np3p::np3p;
use super::special_cases::virtual_centre;
use crate::camera::Rays;
use crate::pnp::p3p::p3p;
use crate::pose::Pose;
use crate::rng::Rng;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Options of Algorithm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitOptions {
    /// `K`, the number of random triples drawn (default 100, the paper's).
    pub triples: usize,
    /// Dropping rule 1: the largest angle between two of the three lines below this (degrees) drops the triple.
    /// Default 1.
    pub parallel_angle_deg: f64,
    /// Dropping rule 2: the smallest angle of the world triangle below this (degrees) drops the triple.
    /// Default 2.
    pub collinear_angle_deg: f64,
    /// Dropping rule 3: the area of the triangle of the three unit direction tips below this drops the triple.
    /// Default 1e-4 (three directions about 0.9 deg apart).
    pub min_image_area: f64,
    /// Apply the dropping rules (default true; the paper's Fig. 6 compares with and without).
    pub dropping_rules: bool,
    /// Solve each triple exactly (NP3P, Section 3.1) instead of by P3P on the perspective approximation.
    /// Default false.
    pub exact_triples: bool,
    /// Seed of the triple sampler (default 0).
    pub seed: u64,
}

impl Default for InitOptions {
    fn default() -> Self {
        Self {
            triples: 100,
            parallel_angle_deg: 1.0,
            collinear_angle_deg: 2.0,
            min_image_area: 1e-4,
            dropping_rules: true,
            exact_triples: false,
            seed: 0,
        }
    }
}

/// A candidate pose of Algorithm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The pose world -> device.
    pub pose: Pose,
    /// Its mean squared point-to-ray distance over all points, `e(R, t)` of eq. (18).
    pub error: f64,
    /// The correspondences it was computed from.
    pub triple: [usize; 3],
}

/// What Algorithm 1 did.
#[derive(Debug, Clone, PartialEq)]
pub struct InitReport {
    /// Every candidate, smallest error first.
    pub candidates: Vec<Candidate>,
    /// Triples drawn.
    pub drawn: usize,
    /// Triples dropped by the rules of Step 1.2.
    pub dropped: usize,
    /// The virtual centre of eq. (15).
    pub virtual_centre: V3,
}

/// `e(R, t)` of eq. (18): the mean squared distance of the transformed points from their rays.
pub fn point_to_ray_error(pose: &Pose, points: &[V3], rays: &Rays) -> f64 {
    let sum: f64 = points
        .iter()
        .enumerate()
        .map(|(i, p)| rays.distance(i, &pose.transform(p)).powi(2))
        .sum();
    sum / points.len().max(1) as f64
}

/// The smallest angle (radians) of the triangle `a b c`.
fn smallest_angle(a: &V3, b: &V3, c: &V3) -> f64 {
    let angle = |p: &V3, q: &V3, r: &V3| (q - p).angle(&(r - p));
    let (x, y) = (angle(a, b, c), angle(b, c, a));
    let z = std::f64::consts::PI - x - y;
    x.min(y).min(z)
}

/// Whether Step 1.2 drops the triple (rule 2 always, rules 1 and 3 when `all`).
fn dropped_by(points: &[V3], rays: &Rays, t: [usize; 3], o: &InitOptions, all: bool) -> bool {
    let [i, j, k] = t;
    if smallest_angle(&points[i], &points[j], &points[k]) < o.collinear_angle_deg.to_radians() {
        return true;
    }
    if !all {
        return false;
    }
    let v = &rays.directions;
    let line_angle = |a: usize, b: usize| v[a].dot(&v[b]).abs().min(1.0).acos();
    let widest = line_angle(i, j).max(line_angle(i, k)).max(line_angle(j, k));
    if widest < o.parallel_angle_deg.to_radians() {
        return true;
    }
    let area = 0.5 * (v[j] - v[i]).cross(&(v[k] - v[i])).norm();
    area < o.min_image_area
}

/// The poses of one triple by Step 1.3 (perspective approximation from `centre`, or exact NP3P).
pub fn triple_poses(
    points: &[V3],
    rays: &Rays,
    t: [usize; 3],
    exact: bool,
    centre: &V3,
) -> Vec<Pose> {
    let p = t.map(|m| points[m]);
    let v = t.map(|m| rays.directions[m]);
    if exact {
        let c = t.map(|m| rays.origins[m]);
        return np3p(&p, (&c, &v));
    }
    p3p(&p, &v)
        .into_iter()
        .map(|q| Pose::new(q.rotation, q.translation + centre))
        .collect()
}

/// The point indices ordered by distance from the points' centroid: an order that a permutation of the
/// correspondences or a similarity of the world does not change, so that the triples drawn (by position in this
/// order) and hence the answer do not depend on the order the caller lists the points in.
pub(crate) fn canonical_order(points: &[V3]) -> Vec<usize> {
    let centroid = points.iter().sum::<V3>() / points.len().max(1) as f64;
    let mut keyed: Vec<(f64, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| ((p - centroid).norm_squared(), i))
        .collect();
    // Stable, so that equal distances keep the caller's order as before.
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Algorithm 1: every candidate pose of `K` random triples, ranked by eq. (18) over all points. Needs at least
/// three points and one ray per point (otherwise no candidate).
pub fn chen_chang_init(points: &[V3], rays: &Rays, options: &InitOptions) -> InitReport {
    let n = points.len();
    let centre = virtual_centre(&rays.origins, &rays.directions);
    let mut report = InitReport {
        candidates: Vec::new(),
        drawn: 0,
        dropped: 0,
        virtual_centre: centre,
    };
    if n < 3 || rays.len() != n {
        return report;
    }
    let mut rng = Rng::new(options.seed);
    let order = canonical_order(points);
    let mut kept: Vec<[usize; 3]> = Vec::with_capacity(options.triples);
    for pass in 0..2 {
        let all_rules = pass == 0;
        let draws = if n == 3 { 1 } else { options.triples.max(1) };
        for _ in 0..draws {
            let t = if n == 3 {
                [0, 1, 2]
            } else {
                rng.distinct_triple(n).map(|m| order[m])
            };
            report.drawn += 1;
            if options.dropping_rules && dropped_by(points, rays, t, options, all_rules) {
                report.dropped += 1;
                continue;
            }
            kept.push(t);
        }
        if !kept.is_empty() || !options.dropping_rules {
            break;
        }
    }
    for t in kept {
        for pose in triple_poses(points, rays, t, options.exact_triples, &centre) {
            let error = point_to_ray_error(&pose, points, rays);
            if error.is_finite() {
                report.candidates.push(Candidate {
                    pose,
                    error,
                    triple: t,
                });
            }
        }
    }
    report
        .candidates
        .sort_by(|a, b| a.error.total_cmp(&b.error));
    report
}
