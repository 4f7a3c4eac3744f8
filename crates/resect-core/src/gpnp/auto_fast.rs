//! The fast path of the generalized `auto`: a few exact NP3P starts (C.-S. Chen, W.-Y. Chang, "On pose recovery
//! for generalized visual sensors", IEEE TPAMI 26(7), 2004, Section 3.1; [`super::np3p`]) ranked on the data,
//! the best of them refined on the angular error ([`super::point_to_ray::refine_angular`]), and a cheap test of
//! whether the answer can be trusted. The central `auto` has the same shape ([`crate::pnp::auto_fast`]).
//!
//! Starts: NP3P on every triple of up to [`ALL_TRIPLES_UP_TO`] points, else on the widest triple and
//! [`RANDOM_TRIPLES`] seeded random ones (drawn in the canonical order of Algorithm 1's sampler, so that the order
//! of the correspondences does not matter). Each pose is scored by the angular cost on at most [`SCORE_POINTS`]
//! points spread over that order, and the best [`REFINED_SMALL`] (small n) or [`REFINED_LARGE`] distinct starts
//! are refined.
//!
//! The answer stands only when the problem is easy ([`fit_holds`], [`attitude_pinned`]): every point in front along its ray, a cost the
//! noise explains (the chi-square test of [`crate::pnp::is_explained_by_noise`] at [`FIT_SIGNIFICANCE`], with the
//! caller's sigma or [`DEFAULT_SIGMA_RAD`]), no other refined minimum the noise explains and an attitude the noise
//! pins down. Otherwise `auto` runs its full search (Algorithm 1, the NP3P triples, multi-start Algorithm 2 and
//! the angular refinement of the best starts), so the hard problems get the same answer as before.

use super::chen_chang_init::canonical_order;
use super::np3p::np3p;
use super::point_to_ray::AngularRays;
use super::GpnpSolution;
use crate::camera::Rays;
use crate::pnp::is_explained_by_noise;
use crate::pose::{rotation_angle, Pose};
use crate::refine::{max_rotation_std, LmOptions};
use crate::rng::Rng;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Up to this many points the fast path solves NP3P on every triple (C(5, 3) = 10).
pub const ALL_TRIPLES_UP_TO: usize = 5;
/// Random triples beside the widest one above [`ALL_TRIPLES_UP_TO`] points.
pub const RANDOM_TRIPLES: usize = 0;
/// The most points a start is scored on.
pub const SCORE_POINTS: usize = 24;
/// Distinct starts refined for up to [`ALL_TRIPLES_UP_TO`] points.
pub const REFINED_SMALL: usize = 2;
/// Distinct starts refined for more points.
pub const REFINED_LARGE: usize = 1;
/// Above [`ALL_TRIPLES_UP_TO`] points, a start whose score exceeds the best one's by this factor is not refined.
const SCORE_RATIO: f64 = 10.0;
/// Starts closer than this (radians) in attitude count as one.
const DISTINCT_ANGLE: f64 = 0.02;
/// Significance of the fit test of the fast answer: a cost the noise explains at this level is accepted.
pub const FIT_SIGNIFICANCE: f64 = 1e-3;
/// Significance at which a second refined minimum counts as explained by the noise (an ambiguous problem).
pub const AMBIGUITY_SIGNIFICANCE: f64 = 0.05;
/// The attitude must be pinned down to this (degrees) at two standard deviations.
pub const AMBIGUITY_ANGLE_DEG: f64 = 10.0;
/// The noise of the ray directions the fit test assumes when the caller gives none (radians per tangent
/// component, about 0.6 degrees): a wrong minimum of a well-posed problem fits far worse, and noisier data takes
/// the full search.
pub const DEFAULT_SIGMA_RAD: f64 = 0.01;

/// How many starts the fast path refines for `n` points.
pub fn refined_starts(n: usize) -> usize {
    if n <= ALL_TRIPLES_UP_TO {
        REFINED_SMALL
    } else {
        REFINED_LARGE
    }
}

/// The triangle of the three points with the widest spread, found greedily: the point farthest from the
/// centroid, the point farthest from it, and the point farthest from their line.
pub fn widest_triple(points: &[V3]) -> Option<[usize; 3]> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let centroid = points.iter().sum::<V3>() / n as f64;
    let farthest = |from: &V3| {
        (0..n)
            .max_by(|&a, &b| {
                (points[a] - from)
                    .norm_squared()
                    .total_cmp(&(points[b] - from).norm_squared())
            })
            .unwrap_or(0)
    };
    let i = farthest(&centroid);
    let j = farthest(&points[i]);
    let side = points[j] - points[i];
    let k = (0..n)
        .max_by(|&a, &b| {
            let area = |m: usize| side.cross(&(points[m] - points[i])).norm_squared();
            area(a).total_cmp(&area(b))
        })
        .unwrap_or(0);
    (i != j && j != k && i != k).then_some([i, j, k])
}

/// The triples the fast path solves: every one up to [`ALL_TRIPLES_UP_TO`] points, else the widest and
/// [`RANDOM_TRIPLES`] seeded random ones drawn by position in `order`.
fn triples(points: &[V3], order: &[usize]) -> Vec<[usize; 3]> {
    let n = points.len();
    let mut out: Vec<[usize; 3]> = Vec::with_capacity(10);
    if n <= ALL_TRIPLES_UP_TO {
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    out.push([order[i], order[j], order[k]]);
                }
            }
        }
        return out;
    }
    out.extend(widest_triple(points));
    let mut rng = Rng::new(0x9e37_79b9 ^ n as u64);
    for _ in 0..RANDOM_TRIPLES {
        let i = rng.below(n);
        let j = (i + 1 + rng.below(n - 1)) % n;
        let mut k = rng.below(n);
        while k == i || k == j {
            k = (k + 1) % n;
        }
        let t = [order[i], order[j], order[k]];
        if !out.iter().any(|u| {
            let mut a = *u;
            let mut b = t;
            a.sort_unstable();
            b.sort_unstable();
            a == b
        }) {
            out.push(t);
        }
    }
    out
}

/// At most [`SCORE_POINTS`] indices evenly strided over `order`.
pub fn score_subset(order: &[usize]) -> Vec<usize> {
    let n = order.len();
    let m = n.min(SCORE_POINTS);
    (0..m).map(|k| order[k * n / m]).collect()
}

/// The starts of the fast path (poses of the normalized problem), best score first: at most `keep` of them, each
/// at least [`DISTINCT_ANGLE`] from the ones before it in attitude, and above [`ALL_TRIPLES_UP_TO`] points none
/// scoring beyond [`SCORE_RATIO`] times the best.
pub fn fast_starts(
    objective: &AngularRays<'_>,
    points: &[V3],
    rays: &Rays,
    keep: usize,
) -> Vec<Pose> {
    let n = points.len();
    if n < 3 || rays.len() != n {
        return Vec::new();
    }
    let order = canonical_order(points);
    let subset = score_subset(&order);
    let mut scored: Vec<(f64, Pose)> = Vec::with_capacity(16);
    for t in triples(points, &order) {
        let p = t.map(|m| points[m]);
        let c = t.map(|m| rays.origins[m]);
        let v = t.map(|m| rays.directions[m]);
        for pose in np3p(&p, (&c, &v)) {
            let score = objective.cost_on(&pose, &subset);
            if score.is_finite() {
                scored.push((score, pose));
            }
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bound = match scored.first() {
        Some((best, _)) if n > ALL_TRIPLES_UP_TO => best * SCORE_RATIO,
        _ => f64::INFINITY,
    };
    let mut out: Vec<Pose> = Vec::with_capacity(keep);
    for (score, pose) in scored {
        if out.len() >= keep || score > bound {
            break;
        }
        if !out
            .iter()
            .any(|q| rotation_angle(&q.rotation, &pose.rotation) < DISTINCT_ANGLE)
        {
            out.push(pose);
        }
    }
    out
}

/// A refined minimum of the normalized problem: the pose, its angular cost, the steps taken, whether it converged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    /// The pose (normalized frame).
    pub pose: Pose,
    /// Its angular cost `0.5 sum |r_i|^2`.
    pub cost: f64,
    /// Levenberg-Marquardt steps.
    pub iterations: usize,
    /// Whether the refinement converged.
    pub converged: bool,
}

/// The fast path's minima: its starts ([`fast_starts`], [`refined_starts`] of them) refined on the angular error,
/// lowest cost first, near-duplicates merged.
pub fn fast_minima(
    objective: &AngularRays<'_>,
    points: &[V3],
    rays: &Rays,
    options: &LmOptions,
) -> Vec<Minimum> {
    let starts = fast_starts(objective, points, rays, refined_starts(points.len()));
    let mut minima: Vec<Minimum> = starts
        .iter()
        .filter_map(|s| objective.refine(s, options))
        .filter(|(p, c, _, _)| c.is_finite() && is_finite_pose(p))
        .map(|(pose, cost, iterations, converged)| Minimum {
            pose,
            cost,
            iterations,
            converged,
        })
        .collect();
    minima.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let mut distinct: Vec<Minimum> = Vec::with_capacity(minima.len());
    for m in minima {
        if !distinct
            .iter()
            .any(|d| rotation_angle(&d.pose.rotation, &m.pose.rotation) < SAME_MINIMUM_ANGLE)
        {
            distinct.push(m);
        }
    }
    distinct
}

/// Refined minima closer than this (radians) in attitude count as one.
const SAME_MINIMUM_ANGLE: f64 = 1e-7;

fn is_finite_pose(p: &Pose) -> bool {
    p.rotation
        .iter()
        .chain(p.translation.iter())
        .all(|v| v.is_finite())
}

/// The chi-square test of a minimum's cost against the noise `sigma` with `n` points at `significance`.
fn explained(cost: f64, n: usize, sigma: f64, significance: f64) -> bool {
    (cost / (sigma * sigma)).is_finite() && is_explained_by_noise(cost, n, sigma, significance)
}

/// The first half of the test of the fast answer (`minima` lowest cost first): the best puts every point in front
/// along its ray and has a cost the noise `sigma` explains at [`FIT_SIGNIFICANCE`], and no other minimum in front
/// is explained at [`AMBIGUITY_SIGNIFICANCE`].
pub fn fit_holds(objective: &AngularRays<'_>, minima: &[Minimum], n: usize, sigma: f64) -> bool {
    let Some(best) = minima.first() else {
        return false;
    };
    objective.all_in_front(&best.pose)
        && explained(best.cost, n, sigma, FIT_SIGNIFICANCE)
        && !minima[1..].iter().any(|m| {
            objective.all_in_front(&m.pose) && explained(m.cost, n, sigma, AMBIGUITY_SIGNIFICANCE)
        })
}

/// The second half: the attitude of the best solution pinned down to [`AMBIGUITY_ANGLE_DEG`] at two standard
/// deviations with the noise `sigma` (false without a precision).
pub fn attitude_pinned(best: &GpnpSolution, sigma: f64) -> bool {
    best.precision.is_some_and(|p| {
        let c = p.with_sigma(sigma).covariance_rotation_translation();
        2.0 * max_rotation_std(&c) <= AMBIGUITY_ANGLE_DEG.to_radians()
    })
}
