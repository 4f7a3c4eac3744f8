//! The fast path of the generalized `auto`: a few exact NP3P starts (C.-S. Chen, W.-Y. Chang, "On pose recovery
//! for generalized visual sensors", IEEE TPAMI 26(7), 2004, Section 3.1; [`super::np3p`]) ranked on the data,
//! the best of them refined on the angular error ([`super::point_to_ray::AngularRays::refine`], the steps of
//! [`super::point_to_ray::refine_angular`]), and a cheap test of whether the answer can be trusted. The central
//! `auto` has the same shape ([`crate::pnp::auto_fast`]).
//!
//! Starts, in two stages ([`FastPath::first_minima`], [`FastPath::more_minima`]): NP3P on every triple of up to
//! [`ALL_TRIPLES_UP_TO`] points; above, on the widest triple first, and when its answer fails the test on
//! [`RANDOM_TRIPLES`] seeded random ones (drawn in the canonical order of Algorithm 1's sampler, so that the order
//! of the correspondences does not matter). Each pose is scored by the angular cost on at most [`SCORE_POINTS`]
//! points spread over that order, and the best [`REFINED_SMALL`] (small n) or [`REFINED_LARGE`] distinct starts
//! of a stage are refined.
//!
//! The answer stands only when the problem is easy ([`FastPath::fit_holds`], [`attitude_pinned`]): every point in
//! front along its ray, a cost the noise explains (the chi-square test of [`crate::pnp::is_explained_by_noise`] at
//! [`FIT_SIGNIFICANCE`], with the caller's sigma or [`DEFAULT_SIGMA_RAD`]), no other refined minimum the noise
//! explains at [`AMBIGUITY_SIGNIFICANCE`] and an attitude the noise pins down to [`AMBIGUITY_ANGLE_DEG`].
//! Otherwise `auto` runs its full search (Algorithm 1, the NP3P triples, multi-start Algorithm 2 and the angular
//! refinement of the best starts), so the hard problems get the same answer as before.

use super::chen_chang_init::canonical_order;
use super::np3p::np3p;
use super::point_to_ray::{AngularMinimum, AngularRays};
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
/// Random triples of the second stage above [`ALL_TRIPLES_UP_TO`] points.
pub const RANDOM_TRIPLES: usize = 3;
/// The most points a start is scored on.
pub const SCORE_POINTS: usize = 24;
/// Distinct starts refined for up to [`ALL_TRIPLES_UP_TO`] points.
pub const REFINED_SMALL: usize = 2;
/// Distinct starts refined per stage for more points.
pub const REFINED_LARGE: usize = 1;
/// Above [`ALL_TRIPLES_UP_TO`] points, a start whose score exceeds the best one's by this factor is not refined.
const SCORE_RATIO: f64 = 10.0;
/// Starts closer than this (radians) in attitude count as one.
const DISTINCT_ANGLE: f64 = 0.02;
/// Refined minima closer than this (radians) in attitude count as one.
const SAME_MINIMUM_ANGLE: f64 = 1e-7;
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

/// A refined minimum of the normalized problem.
pub type Minimum = AngularMinimum;

/// The fast path on one normalized problem ([`super::Frame`]): its angular objective, the canonical order of the
/// points and the points the starts are scored on.
pub struct FastPath<'a> {
    objective: AngularRays<'a>,
    points: &'a [V3],
    rays: &'a Rays,
    order: Vec<usize>,
    subset: Vec<usize>,
}

impl<'a> FastPath<'a> {
    /// The fast path of these normalized points and rays (one ray per point, 3 points at least for any start).
    pub fn new(points: &'a [V3], rays: &'a Rays) -> Self {
        let order = canonical_order(points);
        let subset = score_subset(&order);
        Self {
            objective: AngularRays::new(points, rays),
            points,
            rays,
            order,
            subset,
        }
    }

    /// The angular objective.
    pub fn objective(&self) -> &AngularRays<'a> {
        &self.objective
    }

    /// The first stage's minima, lowest cost first: every triple up to [`ALL_TRIPLES_UP_TO`] points, else the
    /// widest one.
    pub fn first_minima(&self, options: &LmOptions) -> Vec<Minimum> {
        let n = self.points.len();
        let triples: Vec<[usize; 3]> = if n <= ALL_TRIPLES_UP_TO {
            all_triples(&self.order)
        } else {
            widest_triple(self.points).into_iter().collect()
        };
        self.refine_best(&triples, Vec::new(), options)
    }

    /// `minima` and the second stage's (above [`ALL_TRIPLES_UP_TO`] points: [`RANDOM_TRIPLES`] seeded random
    /// triples), lowest cost first; `minima` unchanged for fewer points, whose first stage took every triple.
    pub fn more_minima(&self, minima: Vec<Minimum>, options: &LmOptions) -> Vec<Minimum> {
        let n = self.points.len();
        if n <= ALL_TRIPLES_UP_TO {
            return minima;
        }
        let first = widest_triple(self.points);
        let triples = random_triples(&self.order, RANDOM_TRIPLES, first);
        self.refine_best(&triples, minima, options)
    }

    /// The NP3P poses of `triples` scored on the subset, the best [`refined_starts`] distinct ones that are not
    /// near a minimum of `minima` refined and merged into them.
    fn refine_best(
        &self,
        triples: &[[usize; 3]],
        mut minima: Vec<Minimum>,
        options: &LmOptions,
    ) -> Vec<Minimum> {
        let n = self.points.len();
        let mut scored: Vec<(f64, Pose)> = Vec::with_capacity(8 * triples.len());
        for t in triples {
            let p = t.map(|m| self.points[m]);
            let c = t.map(|m| self.rays.origins[m]);
            let v = t.map(|m| self.rays.directions[m]);
            for pose in np3p(&p, (&c, &v)) {
                let score = self.objective.cost_on(&pose, &self.subset);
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
        let keep = refined_starts(n);
        let mut starts: Vec<Pose> = Vec::with_capacity(keep);
        for (score, pose) in scored {
            if starts.len() >= keep || score > bound {
                break;
            }
            let near = |q: &Pose| rotation_angle(&q.rotation, &pose.rotation) < DISTINCT_ANGLE;
            if !starts.iter().any(near) && !minima.iter().any(|m| near(&m.pose)) {
                starts.push(pose);
            }
        }
        for s in &starts {
            if let Some(m) = self.objective.refine(s, options) {
                if m.cost.is_finite() && is_finite_pose(&m.pose) {
                    minima.push(m);
                }
            }
        }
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

    /// The first half of the test of the fast answer (`minima` lowest cost first): the best puts every point in
    /// front along its ray and has a cost the noise `sigma` explains at [`FIT_SIGNIFICANCE`], and no other
    /// minimum in front is explained at [`AMBIGUITY_SIGNIFICANCE`].
    pub fn fit_holds(&self, minima: &[Minimum], sigma: f64) -> bool {
        let n = self.points.len();
        let Some(best) = minima.first() else {
            return false;
        };
        self.objective.all_in_front(&best.pose)
            && explained(best.cost, n, sigma, FIT_SIGNIFICANCE)
            && !minima[1..].iter().any(|m| {
                self.objective.all_in_front(&m.pose)
                    && explained(m.cost, n, sigma, AMBIGUITY_SIGNIFICANCE)
            })
    }
}

/// How many starts a stage refines for `n` points.
pub fn refined_starts(n: usize) -> usize {
    if n <= ALL_TRIPLES_UP_TO {
        REFINED_SMALL
    } else {
        REFINED_LARGE
    }
}

/// The second half of the test: the attitude of the best solution pinned down to [`AMBIGUITY_ANGLE_DEG`] at two
/// standard deviations with the noise `sigma` (false without a precision).
pub fn attitude_pinned(best: &GpnpSolution, sigma: f64) -> bool {
    best.precision.is_some_and(|p| {
        let c = p.with_sigma(sigma).covariance_rotation_translation();
        2.0 * max_rotation_std(&c) <= AMBIGUITY_ANGLE_DEG.to_radians()
    })
}

/// The triangle of three points with a wide spread, found greedily: the point farthest from the centroid, the
/// point farthest from it, and the point farthest from their line; `None` below three distinct points.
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

/// Every triple, as indices in `order`.
fn all_triples(order: &[usize]) -> Vec<[usize; 3]> {
    let n = order.len();
    let mut out = Vec::with_capacity(n * n.saturating_sub(1) * n.saturating_sub(2) / 6);
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                out.push([order[i], order[j], order[k]]);
            }
        }
    }
    out
}

/// `count` seeded random triples drawn by position in `order` (n >= 3), none equal to `skip` or to another.
fn random_triples(order: &[usize], count: usize, skip: Option<[usize; 3]>) -> Vec<[usize; 3]> {
    let n = order.len();
    let sorted = |mut t: [usize; 3]| {
        t.sort_unstable();
        t
    };
    let mut seen: Vec<[usize; 3]> = skip.into_iter().map(sorted).collect();
    let mut out = Vec::with_capacity(count);
    let mut rng = Rng::new(0x9e37_79b9 ^ n as u64);
    // A few draws more than asked for, as some repeat (small n).
    for _ in 0..4 * count {
        if out.len() >= count {
            break;
        }
        let [i, j, k] = rng.distinct_triple(n);
        let t = [order[i], order[j], order[k]];
        if !seen.contains(&sorted(t)) {
            seen.push(sorted(t));
            out.push(t);
        }
    }
    out
}

/// At most [`SCORE_POINTS`] indices evenly strided over `order`.
fn score_subset(order: &[usize]) -> Vec<usize> {
    let n = order.len();
    let m = n.min(SCORE_POINTS);
    (0..m).map(|k| order[k * n / m]).collect()
}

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
