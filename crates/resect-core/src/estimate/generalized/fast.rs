//! The fast path of the generalized `auto`: a few exact three-point starts (the solutions of NP3P, C.-S. Chen,
//! W.-Y. Chang, "On pose recovery for generalized visual sensors", IEEE TPAMI 26(7), 2004, Section 3.1, found by
//! the faster three-quadric formulation [`crate::gpnp::gp3p`] of Kukelova, Heller & Fitzgibbon) ranked on the
//! data, the best of them refined on the angular error ([`AngularRays::refine`], the steps of
//! [`crate::refine::rays::refine_angular`]), and a cheap test of whether the answer can be trusted. The central
//! `auto` has the same shape and parameters ([`crate::estimate::central::fast`], [`crate::estimate::auto`]).
//!
//! Starts, in two stages ([`FastPath::first_minima`], [`FastPath::more_minima`]): gP3P on every triple of up to
//! [`FAST_ALL_TRIPLES_UP_TO`] points; above, on the widest triple first, and when its answer fails the test on
//! [`GENERALIZED_RANDOM_TRIPLES`] seeded random ones (drawn in the canonical order of Algorithm 1's sampler, so that the order
//! of the correspondences does not matter). Each pose is scored by the angular cost on at most [`SCORE_POINTS`]
//! points spread over that order, and the best [`REFINED_SMALL`] (small n) or [`REFINED_LARGE`] distinct starts
//! of a stage are refined.
//!
//! The answer stands only when the problem is easy ([`FastPath::fit_holds`], [`attitude_pinned`]): every point in
//! front along its ray, a cost the noise explains (the chi-square test of [`is_explained_by_noise`] at
//! [`FIT_SIGNIFICANCE`], with the caller's sigma or [`DEFAULT_SIGMA_RAD`]), no other refined minimum the noise
//! explains at [`AMBIGUITY_SIGNIFICANCE`] and an attitude the noise pins down to [`AMBIGUITY_ANGLE_DEG`].
//! Otherwise `auto` runs its full search (Algorithm 1, the NP3P triples, multi-start Algorithm 2 and the angular
//! refinement of the best starts), so the hard problems get the same answer as before.

use super::{rank_and_report, Found, GpnpMethod, GpnpOptions, GpnpSolution, NormalizedProblem};
use crate::camera::Rays;
use crate::estimate::auto::{
    all_triples, refined_starts, AMBIGUITY_ANGLE_DEG, AMBIGUITY_SIGNIFICANCE, DEFAULT_SIGMA_RAD,
    DISTINCT_START_ANGLE, FAST_ALL_TRIPLES_UP_TO, FIT_SIGNIFICANCE, GENERALIZED_RANDOM_TRIPLES,
    SCORE_POINTS, SCORE_RATIO,
};
use crate::estimate::rank::SAME_MINIMUM;
use crate::estimate::verdict::{attitude_pinned, is_explained_by_noise};
use crate::geometry::shape::widest_triple;
use crate::gpnp::chen_chang_init::canonical_order;
use crate::gpnp::gp3p::gp3p;
use crate::pose::{rotation_angle, Pose};
use crate::refine::rays::{AngularMinimum, AngularRays};
use crate::refine::LmOptions;
use crate::report::{Stat, Stats};
use crate::rng::Rng;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// A refined minimum of the normalized problem.
pub type Minimum = AngularMinimum;

/// The fast path on one normalized problem ([`crate::geometry::frame::Frame`]): its angular objective, the canonical order of the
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

    /// The first stage's minima, lowest cost first: every triple up to [`FAST_ALL_TRIPLES_UP_TO`] points, else the
    /// widest one.
    pub fn first_minima(&self, options: &LmOptions) -> Vec<Minimum> {
        let n = self.points.len();
        let triples: Vec<[usize; 3]> = if n <= FAST_ALL_TRIPLES_UP_TO {
            all_triples(&self.order)
        } else {
            widest_triple(self.points).into_iter().collect()
        };
        self.refine_best(&triples, Vec::new(), options)
    }

    /// `minima` and the second stage's (above [`FAST_ALL_TRIPLES_UP_TO`] points: [`GENERALIZED_RANDOM_TRIPLES`] seeded random
    /// triples), lowest cost first; `minima` unchanged for fewer points, whose first stage took every triple.
    pub fn more_minima(&self, minima: Vec<Minimum>, options: &LmOptions) -> Vec<Minimum> {
        let n = self.points.len();
        if n <= FAST_ALL_TRIPLES_UP_TO {
            return minima;
        }
        let first = widest_triple(self.points);
        let triples = random_triples(&self.order, GENERALIZED_RANDOM_TRIPLES, first);
        self.refine_best(&triples, minima, options)
    }

    /// The gP3P poses of `triples` scored on the subset, the best [`refined_starts`] distinct ones that are not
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
            for pose in gp3p(&p, &c, &v) {
                let score = self.objective.cost_on(&pose, &self.subset);
                if score.is_finite() {
                    scored.push((score, pose));
                }
            }
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        let bound = match scored.first() {
            Some((best, _)) if n > FAST_ALL_TRIPLES_UP_TO => best * SCORE_RATIO,
            _ => f64::INFINITY,
        };
        let keep = refined_starts(n);
        let mut starts: Vec<Pose> = Vec::with_capacity(keep);
        for (score, pose) in scored {
            if starts.len() >= keep || score > bound {
                break;
            }
            let near =
                |q: &Pose| rotation_angle(&q.rotation, &pose.rotation) < DISTINCT_START_ANGLE;
            if !starts.iter().any(near) && !minima.iter().any(|m| near(&m.pose)) {
                starts.push(pose);
            }
        }
        for s in &starts {
            if let Some(m) = self.objective.refine(s, options) {
                if m.cost.is_finite() && m.pose.is_finite() {
                    minima.push(m);
                }
            }
        }
        minima.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        let mut distinct: Vec<Minimum> = Vec::with_capacity(minima.len());
        for m in minima {
            if !distinct
                .iter()
                .any(|d| rotation_angle(&d.pose.rotation, &m.pose.rotation) < SAME_MINIMUM)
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

/// The chi-square test of a minimum's cost against the noise `sigma` with `n` points at `significance`.
fn explained(cost: f64, n: usize, sigma: f64, significance: f64) -> bool {
    (cost / (sigma * sigma)).is_finite() && is_explained_by_noise(cost, n, sigma, significance)
}

/// `auto`'s fast path: its solutions when the test of its answer passes after the first stage or
/// the second (stats `minima`, `stage`, `path: fast`), else `None` (the full search follows).
pub(crate) fn solve(
    problem: &NormalizedProblem<'_>,
    options: &GpnpOptions,
) -> Option<Vec<GpnpSolution>> {
    let fast = FastPath::new(problem.xs, problem.nr);
    let sigma = options.noise_sigma.unwrap_or(DEFAULT_SIGMA_RAD);
    let mut minima = fast.first_minima(&options.lm);
    let mut stage = 1;
    if !fast.fit_holds(&minima, sigma) {
        if problem.xs.len() <= FAST_ALL_TRIPLES_UP_TO {
            return None;
        }
        minima = fast.more_minima(minima, &options.lm);
        stage = 2;
        if !fast.fit_holds(&minima, sigma) {
            return None;
        }
    }
    let stats: Stats = vec![
        ("minima", Stat::Count(minima.len())),
        ("stage", Stat::Count(stage)),
        ("path", Stat::Text("fast".into())),
    ];
    let found: Vec<Found> = minima
        .iter()
        .map(|m| Found {
            pose: m.pose,
            iterations: m.iterations,
            converged: m.converged,
            information: m.information.map(|a| (m.cost, a)),
        })
        .collect();
    let solutions = rank_and_report(
        problem,
        GpnpMethod::Auto,
        true,
        found,
        &stats,
        options,
        Some(fast.objective()),
    )
    .ok()?;
    attitude_pinned(solutions[0].precision.as_ref(), sigma, AMBIGUITY_ANGLE_DEG)
        .then_some(solutions)
}
