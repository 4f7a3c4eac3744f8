//! One generic LO-RANSAC loop over an [`Estimator`].
//!
//! - Hypothesize and verify: M. A. Fischler, R. C. Bolles, "Random sample consensus: a paradigm for model fitting
//!   with applications to image analysis and automated cartography", Comm. ACM 24(6), 1981.
//! - Scoring: MSAC, the truncated quadratic `sum_i min(e_i^2, T^2)` of P. H. S. Torr, A. Zisserman, "MLESAC: a new
//!   robust estimator with application to estimating image geometry", CVIU 78(1), 2000. Lower is better; a model
//!   whose partial sum already exceeds the best score is abandoned early (the sum only grows).
//! - Adaptive stopping: after `k` samples of size `m` the probability of never having drawn an all-inlier sample is
//!   `(1 - w^m)^k` for the inlier ratio `w`; the loop stops once
//!   `k >= log(1 - confidence) / log(1 - w^m)` ([`adaptive_iterations`]), with `w` the inlier ratio of the best
//!   model so far, and never before `min_iterations` nor after `max_iterations`.
//! - PROSAC ordering (when the caller gives match scores): O. Chum, J. Matas, "Matching with PROSAC - progressive
//!   sample consensus", CVPR 2005. Samples are drawn from the `n` best-scored matches, `n` growing on the paper's
//!   schedule (`T_n` recursion, eq. 3-4, with `T_N = max_iterations`, so the whole set is in play after at most
//!   `T_N + N` samples); while `U_n` is the newest set, a sample holds the `n`-th match and `m - 1` random ones of
//!   the first `n - 1`; once `n = N` the sampling is uniform. The first sample is the `m` best-scored matches.
//!   Termination follows the paper's Section 2.2: the smallest number of samples that makes a better model
//!   unlikely (the maximality bound) over every prefix `n*` of the ranking whose inlier count passes the
//!   non-randomness test (binomial with `beta` = [`PROSAC_BETA`], significance [`PROSAC_PSI`], normal
//!   approximation of the tail).
//! - Local optimization: K. Lebeda, J. Matas, O. Chum, "Fixing the locally optimized RANSAC", BMVC 2012. Each time
//!   a new best model is found (from the [`LO_START_ITERATION`]-th sample on; a best model found earlier is
//!   optimized then), the estimator's non-linear refit runs on its inliers, the inliers are recomputed and the
//!   refit repeated while the score improves (at most [`LO_ROUNDS`] times).
//!
//! The loop draws its samples from the seeded [`Rng`] of this crate: the same seed gives the same answer on every
//! platform. The loop itself allocates nothing per sample: the candidate models go into a caller-owned `Vec` that
//! is reused.

use crate::rng::Rng;
use std::time::Instant;

/// A model family that RANSAC can fit: a minimal solver, a residual, and refits on inlier sets.
pub trait Estimator {
    /// The model (a pose here).
    type Model: Clone;

    /// The number of data (correspondences).
    fn num_data(&self) -> usize;

    /// The size of a minimal sample.
    fn sample_size(&self) -> usize;

    /// The models of a minimal sample (indices into the data, distinct), pushed onto `models` (cleared by the
    /// caller). A degenerate sample pushes none.
    fn minimal_solve(&self, sample: &[usize], models: &mut Vec<Self::Model>);

    /// Whether data `a` and `b` are at one position (two rows of one world point): a sample holding both is
    /// redrawn. Default: only a datum with itself.
    fn same_position(&self, a: usize, b: usize) -> bool {
        a == b
    }

    /// The squared error of datum `i` under `model`, in the squared units of the threshold (`INFINITY` where the
    /// model cannot explain it at all).
    fn residual(&self, model: &Self::Model, i: usize) -> f64;

    /// The MSAC score `sum_i min(e_i^2, t2)` of `model` over all data, or `INFINITY` once a partial sum exceeds
    /// `bound` (the sum only grows). Default: the residuals one by one.
    fn msac_score(&self, model: &Self::Model, t2: f64, bound: f64) -> f64 {
        residual_msac_score(self, model, t2, bound)
    }

    /// A non-linear refit of `model` on the data `inliers`; `None` when it fails.
    fn local_optimize(&self, model: &Self::Model, inliers: &[usize]) -> Option<Self::Model>;

    /// The final refit of the best model on its inliers and whether it converged; the local optimization by
    /// default.
    fn final_refit(&self, model: &Self::Model, inliers: &[usize]) -> Option<(Self::Model, bool)> {
        self.local_optimize(model, inliers).map(|m| (m, true))
    }
}

/// [`Estimator::msac_score`] from the residuals one by one.
pub fn residual_msac_score<E: Estimator + ?Sized>(
    est: &E,
    model: &E::Model,
    t2: f64,
    bound: f64,
) -> f64 {
    let mut score = 0.0;
    for i in 0..est.num_data() {
        let r = est.residual(model, i);
        score += if r < t2 { r } else { t2 };
        if score > bound {
            return f64::INFINITY;
        }
    }
    score
}

/// Options of the RANSAC loop.
#[derive(Debug, Clone, PartialEq)]
pub struct RansacOptions {
    /// The inlier threshold on the residual (not squared), in the residual's units (pixels for reprojection,
    /// radians for angles). Must be finite and positive. Default 2.0.
    pub threshold: f64,
    /// The probability of having drawn at least one all-inlier sample when the loop stops, in (0, 1).
    /// Default 0.9999.
    pub confidence: f64,
    /// The most samples drawn. Default 10000.
    pub max_iterations: usize,
    /// The fewest samples drawn (clamped to `max_iterations`). Default 20.
    pub min_iterations: usize,
    /// The seed of the sampler. Default 0.
    pub seed: u64,
    /// Run the local optimization (LO-RANSAC). Default true.
    pub lo: bool,
    /// Match scores (higher is better, one per datum): when given, PROSAC sampling from the best-scored matches.
    pub scores: Option<Vec<f64>>,
}

impl Default for RansacOptions {
    fn default() -> Self {
        Self {
            threshold: 2.0,
            confidence: 0.9999,
            max_iterations: 10_000,
            min_iterations: 20,
            seed: 0,
            lo: true,
            scores: None,
        }
    }
}

/// What the RANSAC loop did.
#[derive(Debug, Clone, PartialEq)]
pub struct RansacStats {
    /// Minimal samples drawn (degenerate ones included).
    pub iterations: usize,
    /// Inliers of the returned model.
    pub inliers: usize,
    /// Local optimizations run (refits on inlier sets, the final one excluded).
    pub refinements: usize,
    /// The MSAC score of the returned model, `sum_i min(e_i^2, T^2)` (squared threshold units).
    pub best_score: f64,
    /// Wall time of the loop and the final refit (seconds).
    pub time_seconds: f64,
}

/// The outcome of [`ransac`].
#[derive(Debug, Clone)]
pub struct RansacResult<M> {
    /// The best model, refit on its inliers.
    pub model: M,
    /// Which data are inliers of `model` (residual within the threshold).
    pub inliers: Vec<bool>,
    /// What the loop did.
    pub stats: RansacStats,
    /// Whether the stopping criterion was met before `max_iterations` and the final refit converged.
    pub converged: bool,
}

/// Samples before which a new best model is not optimized at once (it is optimized at this sample if still best).
pub const LO_START_ITERATION: usize = 3;
/// The most refit-and-reclassify rounds of one local optimization.
pub const LO_ROUNDS: usize = 4;
/// PROSAC's probability that an outlier is consistent with a wrong model (non-randomness test).
pub const PROSAC_BETA: f64 = 0.01;
/// PROSAC's significance of the non-randomness test.
pub const PROSAC_PSI: f64 = 0.05;
/// The one-sided standard normal quantile of `1 - PROSAC_PSI`.
const PROSAC_Z: f64 = 1.644_853_626_951_472_2;

/// The number of samples of size `sample_size` that gives `confidence` of drawing an all-inlier one at inlier
/// ratio `inlier_ratio`: `ceil(log(1 - confidence) / log(1 - w^m))`, `usize::MAX` when `w^m` underflows.
pub fn adaptive_iterations(inlier_ratio: f64, sample_size: usize, confidence: f64) -> usize {
    let w = inlier_ratio.clamp(0.0, 1.0);
    let p_good = w.powi(sample_size as i32);
    if p_good >= 1.0 {
        return 0;
    }
    if p_good <= f64::EPSILON {
        return usize::MAX;
    }
    let k = (1.0 - confidence).ln() / (-p_good).ln_1p();
    if !k.is_finite() || k >= usize::MAX as f64 {
        usize::MAX
    } else {
        k.ceil().max(0.0) as usize
    }
}

/// The PROSAC sampler state (Chum & Matas 2005, Section 2.1).
struct Prosac {
    /// Data indices, best score first.
    order: Vec<usize>,
    /// Current size of the sampling set `U_n`.
    n: usize,
    /// `T_n` (real).
    t_n: f64,
    /// `T'_n` (integer schedule).
    t_prime: usize,
}

impl Prosac {
    fn new(scores: &[f64], m: usize, t_big: usize) -> Self {
        let big_n = scores.len();
        let mut order: Vec<usize> = (0..big_n).collect();
        order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
        // T_m = T_N prod_{i=0}^{m-1} (m - i) / (N - i).
        let mut t_n = t_big.max(1) as f64;
        for i in 0..m {
            t_n *= (m - i) as f64 / (big_n - i) as f64;
        }
        Self {
            order,
            n: m,
            t_n,
            t_prime: 1,
        }
    }

    /// The sample of the `t`-th draw (1-based) into `sample`.
    fn draw(&mut self, t: usize, m: usize, rng: &mut Rng, sample: &mut [usize]) {
        let big_n = self.order.len();
        while t > self.t_prime && self.n < big_n {
            // T_{n+1} = T_n (n + 1) / (n + 1 - m); T'_{n+1} = T'_n + ceil(T_{n+1} - T_n).
            let t_next = self.t_n * (self.n + 1) as f64 / (self.n + 1 - m) as f64;
            self.t_prime += (t_next - self.t_n).ceil().max(1.0) as usize;
            self.t_n = t_next;
            self.n += 1;
        }
        if self.t_prime < t {
            draw_distinct(rng, self.n, &mut sample[..m]);
        } else {
            draw_distinct(rng, self.n - 1, &mut sample[..m - 1]);
            sample[m - 1] = self.n - 1;
        }
        for s in sample[..m].iter_mut() {
            *s = self.order[*s];
        }
    }

    /// PROSAC's termination bound for a model with these inlier flags: the smallest maximality bound over the
    /// prefixes of the ranking that pass the non-randomness test.
    fn stopping_bound(&self, inlier: &[bool], m: usize, confidence: f64) -> usize {
        let mut count = 0usize;
        let mut best = usize::MAX;
        for (k, &i) in self.order.iter().enumerate() {
            count += inlier[i] as usize;
            let n = k + 1;
            if n <= m {
                continue;
            }
            let trials = (n - m) as f64;
            let mean = PROSAC_BETA * trials;
            let min_inliers =
                m as f64 + mean + PROSAC_Z * (PROSAC_BETA * (1.0 - PROSAC_BETA) * trials).sqrt();
            if (count as f64) < min_inliers.ceil() {
                continue;
            }
            best = best.min(adaptive_iterations(count as f64 / n as f64, m, confidence));
        }
        best
    }
}

/// Draws of one sample before a sample that repeats a position is taken as it is.
const REDRAWS: usize = 16;

/// Whether two data of `sample` are at one position ([`Estimator::same_position`]).
fn repeats_a_position<E: Estimator>(est: &E, sample: &[usize]) -> bool {
    sample
        .iter()
        .enumerate()
        .any(|(k, &a)| sample[k + 1..].iter().any(|&b| est.same_position(a, b)))
}

/// `out.len()` distinct uniform indices below `n` (rejection; `n >= out.len()`).
fn draw_distinct(rng: &mut Rng, n: usize, out: &mut [usize]) {
    for k in 0..out.len() {
        loop {
            let i = rng.below(n);
            if !out[..k].contains(&i) {
                out[k] = i;
                break;
            }
        }
    }
}

/// The indices whose residual is within the threshold.
fn inlier_indices<E: Estimator>(est: &E, model: &E::Model, t2: f64, out: &mut Vec<usize>) {
    out.clear();
    out.extend((0..est.num_data()).filter(|&i| est.residual(model, i) <= t2));
}

/// The best model so far, its score and its inliers.
struct Best<M> {
    model: M,
    score: f64,
    inliers: Vec<usize>,
}

/// Refit-and-reclassify rounds from `best` while the score improves; returns the refits run.
fn local_optimization<E: Estimator>(est: &E, best: &mut Best<E::Model>, t2: f64) -> usize {
    let mut runs = 0;
    let mut inliers = Vec::with_capacity(est.num_data());
    for _ in 0..LO_ROUNDS {
        if best.inliers.len() < est.sample_size() {
            break;
        }
        runs += 1;
        let Some(model) = est.local_optimize(&best.model, &best.inliers) else {
            break;
        };
        let score = est.msac_score(&model, t2, f64::INFINITY);
        if score.partial_cmp(&best.score) != Some(std::cmp::Ordering::Less) {
            break;
        }
        if adopt(est, best, model, score, t2, &mut inliers) {
            break;
        }
    }
    runs
}

/// The stopping bound of the best model (uniform sampling, or PROSAC's with scores).
fn stopping_bound<E: Estimator>(
    est: &E,
    best: &Best<E::Model>,
    prosac: Option<&Prosac>,
    confidence: f64,
    flags: &mut [bool],
) -> usize {
    let n = est.num_data();
    let m = est.sample_size();
    match prosac {
        None => adaptive_iterations(best.inliers.len() as f64 / n as f64, m, confidence),
        Some(p) => {
            flags.fill(false);
            for &i in &best.inliers {
                flags[i] = true;
            }
            p.stopping_bound(flags, m, confidence)
        }
    }
}

/// The models of one sample scored against the best so far (`best`), which the first better one replaces (its
/// inliers found again); whether any did.
fn keep_best<E: Estimator>(
    est: &E,
    models: &mut Vec<E::Model>,
    t2: f64,
    best: &mut Option<Best<E::Model>>,
) -> bool {
    let mut improved = false;
    for model in models.drain(..) {
        let limit = best.as_ref().map_or(f64::INFINITY, |b| b.score);
        let score = est.msac_score(&model, t2, limit);
        if score < limit {
            let mut inliers = best
                .take()
                .map(|b| b.inliers)
                .unwrap_or_else(|| Vec::with_capacity(est.num_data()));
            inlier_indices(est, &model, t2, &mut inliers);
            *best = Some(Best {
                model,
                score,
                inliers,
            });
            improved = true;
        }
    }
    improved
}

/// `best` replaced by `model` (of MSAC score `score`) and its inlier set, found into the spare vector `inliers`
/// (which gets the old set); whether the set stayed the same.
fn adopt<E: Estimator>(
    est: &E,
    best: &mut Best<E::Model>,
    model: E::Model,
    score: f64,
    t2: f64,
    inliers: &mut Vec<usize>,
) -> bool {
    inlier_indices(est, &model, t2, inliers);
    let same = *inliers == best.inliers;
    best.model = model;
    best.score = score;
    std::mem::swap(&mut best.inliers, inliers);
    same
}

/// The final refit of `best` on its inliers, then the inlier set of the refit model (a second time if the set
/// changed); whether the last refit accepted converged.
fn final_refit<E: Estimator>(est: &E, best: &mut Best<E::Model>, t2: f64) -> bool {
    let mut refit_converged = false;
    let mut inliers = Vec::with_capacity(est.num_data());
    for _ in 0..2 {
        if best.inliers.len() < est.sample_size() {
            break;
        }
        let Some((model, converged)) = est.final_refit(&best.model, &best.inliers) else {
            break;
        };
        let score = est.msac_score(&model, t2, f64::INFINITY);
        // A least-squares refit on the inliers may raise the truncated score a little; reject only a divergence.
        if !(score.is_finite() && score <= best.score * 1.01 + f64::MIN_POSITIVE) {
            break;
        }
        refit_converged = converged;
        if adopt(est, best, model, score, t2, &mut inliers) {
            break;
        }
    }
    refit_converged
}

/// Run LO-RANSAC on `est`. The options are assumed valid (threshold finite and positive, confidence in (0, 1),
/// scores of the data's length; the public entry points check them). `None` when no sample gave a model or the
/// data are fewer than a sample.
pub fn ransac<E: Estimator>(est: &E, options: &RansacOptions) -> Option<RansacResult<E::Model>> {
    let start = Instant::now();
    let n = est.num_data();
    let m = est.sample_size();
    if n < m || m == 0 {
        return None;
    }
    let t2 = options.threshold * options.threshold;
    let max_iterations = options.max_iterations.max(1);
    let min_iterations = options.min_iterations.min(max_iterations);
    let mut rng = Rng::new(options.seed);
    let mut prosac = options
        .scores
        .as_deref()
        .filter(|s| s.len() == n)
        .map(|s| Prosac::new(s, m, max_iterations));
    let mut sample = vec![0usize; m];
    let mut models: Vec<E::Model> = Vec::with_capacity(8);
    let mut flags = vec![false; n];
    let mut best: Option<Best<E::Model>> = None;
    let mut bound = usize::MAX;
    let mut pending_lo = false;
    let mut refinements = 0;
    let mut iterations = 0;
    while iterations < max_iterations && (iterations < min_iterations || iterations < bound) {
        iterations += 1;
        // a sample that repeats a position is drawn again (a few times: a set with few distinct positions
        // near the top of PROSAC's ranking may have no other)
        for _ in 0..REDRAWS {
            match prosac.as_mut() {
                Some(p) => p.draw(iterations, m, &mut rng, &mut sample),
                None => draw_distinct(&mut rng, n, &mut sample),
            }
            if !repeats_a_position(est, &sample) {
                break;
            }
        }
        models.clear();
        est.minimal_solve(&sample, &mut models);
        let mut improved = keep_best(est, &mut models, t2, &mut best);
        pending_lo |= improved;
        if let Some(b) = best.as_mut() {
            if options.lo && pending_lo && iterations >= LO_START_ITERATION {
                refinements += local_optimization(est, b, t2);
                pending_lo = false;
                improved = true;
            }
            if improved {
                bound = stopping_bound(est, b, prosac.as_ref(), options.confidence, &mut flags);
            }
        }
    }
    let mut best = best?;
    if options.lo && pending_lo {
        refinements += local_optimization(est, &mut best, t2);
        bound = stopping_bound(est, &best, prosac.as_ref(), options.confidence, &mut flags);
    }
    let stopped_by_confidence = bound <= iterations;
    let refit_converged = final_refit(est, &mut best, t2);
    let mut inlier = vec![false; n];
    for &i in &best.inliers {
        inlier[i] = true;
    }
    Some(RansacResult {
        model: best.model,
        inliers: inlier,
        stats: RansacStats {
            iterations,
            inliers: best.inliers.len(),
            refinements,
            best_score: best.score,
            time_seconds: start.elapsed().as_secs_f64(),
        },
        converged: stopped_by_confidence && refit_converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2-D line `y = a x + b` through two points, for testing the loop alone.
    struct Line {
        xy: Vec<(f64, f64)>,
    }

    impl Estimator for Line {
        type Model = (f64, f64);
        fn num_data(&self) -> usize {
            self.xy.len()
        }
        fn sample_size(&self) -> usize {
            2
        }
        fn minimal_solve(&self, s: &[usize], models: &mut Vec<(f64, f64)>) {
            let (p, q) = (self.xy[s[0]], self.xy[s[1]]);
            if (q.0 - p.0).abs() > 1e-12 {
                let a = (q.1 - p.1) / (q.0 - p.0);
                models.push((a, p.1 - a * p.0));
            }
        }
        fn residual(&self, m: &(f64, f64), i: usize) -> f64 {
            let (x, y) = self.xy[i];
            (y - m.0 * x - m.1).powi(2)
        }
        fn local_optimize(&self, _: &(f64, f64), inliers: &[usize]) -> Option<(f64, f64)> {
            let n = inliers.len() as f64;
            let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
            for &i in inliers {
                let (x, y) = self.xy[i];
                sx += x;
                sy += y;
                sxx += x * x;
                sxy += x * y;
            }
            let d = n * sxx - sx * sx;
            (d.abs() > 1e-12).then(|| {
                let a = (n * sxy - sx * sy) / d;
                (a, (sy - a * sx) / n)
            })
        }
    }

    fn line_data(outliers: usize, seed: u64) -> Line {
        let mut rng = Rng::new(seed);
        let mut xy: Vec<(f64, f64)> = (0..100)
            .map(|_| {
                let x = rng.uniform_in(-10.0, 10.0);
                (x, 2.0 * x - 1.0 + 0.01 * rng.normal())
            })
            .collect();
        for p in xy.iter_mut().take(outliers) {
            p.1 = rng.uniform_in(-30.0, 30.0);
        }
        Line { xy }
    }

    #[test]
    fn finds_the_line_and_its_inliers() {
        let est = line_data(60, 3);
        let options = RansacOptions {
            threshold: 0.05,
            ..Default::default()
        };
        let r = ransac(&est, &options).unwrap();
        assert!((r.model.0 - 2.0).abs() < 1e-2 && (r.model.1 + 1.0).abs() < 1e-2);
        assert!(r.inliers[60..].iter().all(|&b| b));
        assert!(r.inliers[..60].iter().filter(|&&b| b).count() <= 2);
        assert!(r.converged);
        assert!(r.stats.refinements >= 1);
    }

    #[test]
    fn adaptive_bound_is_the_standard_formula() {
        assert_eq!(adaptive_iterations(1.0, 3, 0.99), 0);
        assert_eq!(adaptive_iterations(0.0, 3, 0.99), usize::MAX);
        // log(0.01) / log(1 - 0.125) = 34.49
        assert_eq!(adaptive_iterations(0.5, 3, 0.99), 35);
    }

    #[test]
    fn prosac_schedule_samples_the_best_first() {
        let scores: Vec<f64> = (0..50).map(|i| i as f64).collect();
        let mut p = Prosac::new(&scores, 3, 1000);
        let mut rng = Rng::new(1);
        let mut s = [0usize; 3];
        p.draw(1, 3, &mut rng, &mut s);
        // The first sample is the three best-scored data.
        let mut first = s;
        first.sort();
        assert_eq!(first, [47, 48, 49]);
        for t in 2..=1000 + 50 {
            p.draw(t, 3, &mut rng, &mut s);
        }
        assert_eq!(p.n, 50, "the whole set is reached by T_N + N");
    }
}
