//! Generalized (non-central) PnP after C.-S. Chen, W.-Y. Chang, "On pose recovery for generalized visual
//! sensors", IEEE TPAMI 26(7), 2004: world points seen along rays `(c_i, v_i)` of a device whose rays need not
//! meet in one point (a multi-camera rig, a catadioptric or pushbroom sensor). Pose convention: world -> device,
//! `X_dev = R X_w + t`; a world point `X` observes ray `i` when `R X + t = c_i + s v_i` with `s > 0`.
//!
//! The solvers, one per file: [`np3p`] (Section 3.1, exact, three points), [`special_cases`] (Section 3.2 and the
//! singular cases), [`chen_chang_init`](mod@chen_chang_init) (Algorithm 1), [`icp`](mod@icp) (Algorithm 2 and its multi-start), and
//! [`point_to_ray`] (the Gauss-Newton and Levenberg-Marquardt baselines on eq. (18) and the angular refinement).
//! [`solve_gpnp`] is the validated entry point: it checks the input, normalizes the world and the device
//! coordinates (centre and scale, so results do not depend on units), runs a [`GpnpMethod`] and reports
//! [`GpnpSolution`]s with both objectives. `auto` first tries the fast path of [`auto_fast`] (a few NP3P starts,
//! one or two refinements, a test of the answer; stats `path: fast`) and runs its full search when the test
//! fails (`path: full`). [`stereo`] triangulates points and draws matching curves with two posed
//! devices (Section 6.2).

pub mod auto_fast;
pub mod chen_chang_init;
pub mod icp;
pub mod np3p;
pub mod point_to_ray;
pub mod special_cases;
pub mod stereo;

use crate::camera::Rays;
use crate::error::{Error, Result};
use crate::pnp::{Stat, Stats};
use crate::pose::{rotation_angle, Pose};
use crate::refine::{LmOptions, LmResult};
use chen_chang_init::{chen_chang_init, point_to_ray_error, InitOptions};
use icp::{icp, icp_multi_start, IcpOptions};
use nalgebra::Vector3;
use point_to_ray::{angular_errors, gauss_newton, levenberg_marquardt, refine_angular};

type V3 = Vector3<f64>;

/// The normalization of a generalized problem: world points centred on their centroid, device frame centred on
/// the mean ray origin, both scaled by the same factor (a rigid motion is preserved only by a common scale) so
/// that the world points have mean distance `sqrt 3` from their centroid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// World centroid.
    pub world_centre: V3,
    /// Mean ray origin (device frame).
    pub device_centre: V3,
    /// The common scale factor.
    pub scale: f64,
}

impl Frame {
    /// The frame of these points and rays; `None` when the points coincide or values are not finite.
    pub fn new(points: &[V3], rays: &Rays) -> Option<Self> {
        if points.is_empty() || rays.is_empty() {
            return None;
        }
        let world_centre = points.iter().sum::<V3>() / points.len() as f64;
        let device_centre = rays.origins.iter().sum::<V3>() / rays.len() as f64;
        let mean = points
            .iter()
            .map(|p| (p - world_centre).norm())
            .sum::<f64>()
            / points.len() as f64;
        let scale = 3f64.sqrt() / mean;
        (mean > 0.0
            && scale.is_finite()
            && world_centre
                .iter()
                .chain(device_centre.iter())
                .all(|v| v.is_finite()))
        .then_some(Self {
            world_centre,
            device_centre,
            scale,
        })
    }

    /// The normalized world points.
    pub fn points(&self, points: &[V3]) -> Vec<V3> {
        points
            .iter()
            .map(|p| (p - self.world_centre) * self.scale)
            .collect()
    }

    /// The normalized rays (origins moved and scaled, directions unchanged).
    pub fn rays(&self, rays: &Rays) -> Rays {
        Rays {
            origins: rays
                .origins
                .iter()
                .map(|c| (c - self.device_centre) * self.scale)
                .collect(),
            directions: rays.directions.clone(),
        }
    }

    /// A pose of the original problem in the normalized frame: `t' = s (t + R cw - cd)`.
    pub fn to_normalized(&self, pose: &Pose) -> Pose {
        let r = pose.rotation;
        Pose::new(
            r,
            (pose.translation + r * self.world_centre - self.device_centre) * self.scale,
        )
    }

    /// A pose of the normalized frame in the original problem: `t = t' / s - R cw + cd`.
    pub fn to_original(&self, pose: &Pose) -> Pose {
        let r = pose.rotation;
        Pose::new(
            r,
            pose.translation / self.scale - r * self.world_centre + self.device_centre,
        )
    }
}

/// A generalized PnP method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GpnpMethod {
    /// Algorithm 1 with exact NP3P on a few well-spread triples, multi-start Algorithm 2, then the angular-error
    /// refinement of the best starts; the lowest angular error wins (3+ points; with 3, every NP3P solution).
    Auto,
    /// The exact NP3P solutions (Section 3.1-3.2): exactly 3 points, every solution.
    Np3p,
    /// Algorithm 1 alone: every candidate, ranked by eq. (18) (4+ points).
    ChenChangInit,
    /// Algorithm 2 from Algorithm 1's best candidate (4+ points).
    Icp,
    /// Algorithm 1 followed by the multi-start Algorithm 2, as the paper runs them (4+ points).
    ChenChang,
    /// The paper's Gauss-Newton baseline on eq. (18), from Algorithm 1's best candidate (4+ points).
    GaussNewton,
    /// The paper's Levenberg-Marquardt baseline on eq. (18), from Algorithm 1's best candidate (4+ points).
    LevenbergMarquardt,
}

impl GpnpMethod {
    /// Every method, in the order they are documented.
    pub const ALL: &'static [GpnpMethod] = &[
        GpnpMethod::Auto,
        GpnpMethod::Np3p,
        GpnpMethod::ChenChangInit,
        GpnpMethod::Icp,
        GpnpMethod::ChenChang,
        GpnpMethod::GaussNewton,
        GpnpMethod::LevenbergMarquardt,
    ];

    /// The name the API and the Python bindings use.
    pub fn name(self) -> &'static str {
        match self {
            GpnpMethod::Auto => "auto",
            GpnpMethod::Np3p => "np3p",
            GpnpMethod::ChenChangInit => "chen-chang-init",
            GpnpMethod::Icp => "icp",
            GpnpMethod::ChenChang => "chen-chang",
            GpnpMethod::GaussNewton => "gauss-newton",
            GpnpMethod::LevenbergMarquardt => "levenberg-marquardt",
        }
    }

    /// The method of a name (case-insensitive).
    pub fn from_name(name: &str) -> Result<GpnpMethod> {
        let wanted = name.trim().to_ascii_lowercase();
        GpnpMethod::ALL
            .iter()
            .copied()
            .find(|m| m.name() == wanted)
            .ok_or_else(|| {
                let names: Vec<&str> = GpnpMethod::ALL.iter().map(|m| m.name()).collect();
                Error::InvalidInput(format!(
                    "unknown generalized PnP method {name:?}; choose one of: {}",
                    names.join(", ")
                ))
            })
    }

    /// The fewest points the method accepts.
    pub fn min_points(self) -> usize {
        match self {
            // Three points have up to 8 exact solutions that fit equally: only np3p, which returns them all.
            GpnpMethod::Np3p => 3,
            _ => 4,
        }
    }
}

impl std::fmt::Display for GpnpMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Options of [`solve_gpnp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpnpOptions {
    /// Algorithm 1: `K`, the dropping thresholds, exact or approximated triples, the seed.
    pub init: InitOptions,
    /// Algorithm 2: its relative-decrease tolerance and iteration cap.
    pub icp: IcpOptions,
    /// How many of Algorithm 1's candidates (best first) restart Algorithm 2 in `chen-chang` and `auto`;
    /// 0 restarts from every candidate, as the paper describes. Default 20 (the candidates are ranked, and
    /// restarts beyond the best few change nothing on the paper's simulations while costing 20x the time).
    pub max_starts: usize,
    /// The Gauss-Newton, Levenberg-Marquardt and angular refinements' tolerances and iteration cap.
    pub lm: LmOptions,
    /// Refine the result of a non-`auto` method with the angular-error refinement (default false: the paper's
    /// methods as published). `auto` always refines.
    pub refine: bool,
    /// `auto`: exact NP3P triples added to Algorithm 1's candidates (default 4).
    pub auto_np3p_triples: usize,
    /// `auto`: how many of the best distinct starts the angular refinement runs from (default 6).
    pub auto_refine_starts: usize,
    /// `np3p`: the case of Sections 3.1-3.2 to solve with (default: detected).
    pub np3p_case: np3p::Np3pCase,
    /// The noise of the ray directions (radians, per tangent-plane component): the fast path of `auto` tests its
    /// answer against it ([`auto_fast::DEFAULT_SIGMA_RAD`] when none) and the precision uses it (the a-posteriori
    /// variance factor when none). Default none.
    pub noise_sigma: Option<f64>,
}

impl Default for GpnpOptions {
    fn default() -> Self {
        Self {
            init: InitOptions::default(),
            icp: IcpOptions::default(),
            max_starts: 20,
            lm: LmOptions::default(),
            refine: false,
            auto_np3p_triples: 4,
            auto_refine_starts: 6,
            np3p_case: np3p::Np3pCase::Auto,
            noise_sigma: None,
        }
    }
}

/// The result of a generalized PnP method.
#[derive(Debug, Clone, PartialEq)]
pub struct GpnpSolution {
    /// The pose world -> device.
    pub pose: Pose,
    /// Root mean square point-to-ray distance (the square root of eq. 18, device units).
    pub point_to_ray_rms: f64,
    /// Root mean square angle between each ray and the direction from its origin to its point (radians).
    pub angular_rms_rad: f64,
    /// Iterations of the method's last iterative stage (0 for closed forms).
    pub iterations: usize,
    /// Whether that stage converged (true for closed forms).
    pub converged: bool,
    /// The method that produced the pose.
    pub method: GpnpMethod,
    /// What the method reports beside the pose.
    pub stats: Stats,
    /// The first-order precision of the pose on the angular residuals, with the a-posteriori variance factor
    /// (rescale with [`crate::precision::PosePrecision::with_sigma`] for a known noise, radians).
    pub precision: Option<crate::precision::PosePrecision>,
}

/// The tangent-plane angular residual of point `i` against its ray (radians) and its Jacobian in `(w, t)`.
pub fn angular_residual(
    pose: &Pose,
    points: &[V3],
    rays: &Rays,
    i: usize,
) -> (nalgebra::Vector2<f64>, Option<nalgebra::Matrix2x6<f64>>) {
    point_to_ray::ray_residual(
        point_to_ray::Objective::Angular,
        pose,
        &points[i],
        &rays.origins[i],
        &rays.directions[i],
    )
}

fn fmt_point(p: &V3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

/// Shapes, finiteness, counts and degeneracy; the rays with unit directions.
/// Counts, finiteness and the singular cases of a generalized problem for `method`; the rays normalized.
pub(crate) fn validate(points: &[V3], rays: &Rays, method: GpnpMethod) -> Result<Rays> {
    let n = points.len();
    rays.check_count(n)?;
    if let Some(i) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(Error::InvalidInput(format!(
            "object_points[{i}] = {} is not finite",
            fmt_point(&points[i])
        )));
    }
    let rays = Rays::new(rays.origins.clone(), rays.directions.clone())?;
    if method == GpnpMethod::Np3p && n != 3 {
        return Err(Error::InvalidInput(format!(
            "np3p solves exactly 3 correspondences, got {n}; use method \"auto\" or \"chen-chang\" for more"
        )));
    }
    if n < method.min_points() {
        return Err(Error::TooFewPoints {
            method: method.name(),
            required: method.min_points(),
            actual: n,
        });
    }
    check_singular(points, &rays)?;
    Ok(rays)
}

/// `Degenerate` for the two singular cases: collinear points, or every ray parallel.
pub fn check_singular(points: &[V3], rays: &Rays) -> Result<()> {
    if special_cases::points_collinear(points) {
        return Err(Error::Degenerate(
            "object points are collinear (the colinear singular case of Chen & Chang, Section 3.1): the rotation \
             about their line is undetermined; add a point off the line"
                .into(),
        ));
    }
    if special_cases::rays_all_parallel(&rays.directions) {
        return Err(Error::Degenerate(
            "all rays are parallel (the orthographic singular case of Chen & Chang, Section 3.2 Case 5): the \
             translation along the rays is undetermined; a generalized pose needs rays in two directions at least"
                .into(),
        ));
    }
    Ok(())
}

/// Two poses within 1e-7 rad and 1e-7 of the translation's size (normalized frame) count as one.
fn same_pose(a: &Pose, b: &Pose) -> bool {
    let scale = 1.0 + a.translation.norm().max(b.translation.norm());
    rotation_angle(&a.rotation, &b.rotation) < 1e-7
        && (a.translation - b.translation).norm() < 1e-7 * scale
}

/// One pose and what the stage that produced it reports (normalized frame).
struct Found {
    pose: Pose,
    iterations: usize,
    converged: bool,
    /// The angular cost and its `J^T J` at the pose when the stage computed them (the fast path).
    information: Option<(f64, nalgebra::Matrix6<f64>)>,
}

fn from_lm(r: &LmResult) -> Found {
    Found {
        pose: r.pose,
        iterations: r.iterations,
        converged: r.converged,
        information: None,
    }
}

/// Distinct poses (normalized frame) well spread across the data: the widest triangle found greedily, then the
/// first triples of Algorithm 1's sampler (which have passed its dropping rules).
fn np3p_triples(points: &[V3], count: usize, used: &[[usize; 3]]) -> Vec<[usize; 3]> {
    let n = points.len();
    let mut out = Vec::new();
    if count == 0 || n < 3 {
        return out;
    }
    let centroid = points.iter().sum::<V3>() / n as f64;
    let far = |from: &V3| {
        (0..n)
            .max_by(|&a, &b| {
                (points[a] - from)
                    .norm()
                    .total_cmp(&(points[b] - from).norm())
            })
            .unwrap_or(0)
    };
    let i = far(&centroid);
    let j = far(&points[i]);
    let k = (0..n)
        .max_by(|&a, &b| {
            let area = |m: usize| {
                (points[j] - points[i])
                    .cross(&(points[m] - points[i]))
                    .norm()
            };
            area(a).total_cmp(&area(b))
        })
        .unwrap_or(0);
    if i != j && j != k && i != k {
        out.push([i, j, k]);
    }
    for t in used {
        if out.len() >= count {
            break;
        }
        if !out.contains(t) {
            out.push(*t);
        }
    }
    out
}

/// Poses from the perspective approximation of Section 4.1 applied to every point at once: the rays replaced by
/// rays from the virtual `centre` along the same directions, solved by SQPnP ([`crate::pnp::sqpnp::sqpnp`]).
fn whole_set_perspective_starts(points: &[V3], rays: &Rays, centre: &V3) -> Vec<Pose> {
    crate::pnp::sqpnp::sqpnp(points, &rays.directions)
        .into_iter()
        .map(|q| Pose::new(q.rotation, q.translation + centre))
        .filter(|q| {
            q.rotation
                .iter()
                .chain(q.translation.iter())
                .all(|v| v.is_finite())
        })
        .collect()
}

/// Validate, normalize, solve with `method` and report the solutions, best first (never empty).
///
/// Ranking: by the angular error for `auto`, `np3p` and refined results; by eq. (18) otherwise (the objective
/// the paper's methods minimize). Every solution reports both objectives.
pub fn solve_gpnp(
    object_points: &[V3],
    rays: &Rays,
    method: GpnpMethod,
    options: &GpnpOptions,
) -> Result<Vec<GpnpSolution>> {
    if let Some(sigma) = options.noise_sigma {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(Error::InvalidInput(format!(
                "noise_sigma must be finite and > 0 (radians), got {sigma}"
            )));
        }
    }
    let rays = validate(object_points, rays, method)?;
    let frame = Frame::new(object_points, &rays).ok_or_else(|| {
        Error::Degenerate("object points coincide; a pose needs at least 3 distinct points".into())
    })?;
    let (xs, nr) = (frame.points(object_points), frame.rays(&rays));
    let problem = Problem {
        object_points,
        rays: &rays,
        frame: &frame,
        xs: &xs,
        nr: &nr,
    };
    if method == GpnpMethod::Auto {
        if let Some(solutions) = fast_auto(&problem, options) {
            return Ok(solutions);
        }
    }
    let mut stats: Stats = Vec::new();
    let mut angular_ranking = matches!(method, GpnpMethod::Auto | GpnpMethod::Np3p);
    let mut found: Vec<Found> = Vec::new();
    let closed = |pose: Pose| Found {
        pose,
        iterations: 0,
        converged: true,
        information: None,
    };
    if method == GpnpMethod::Np3p {
        let p = [xs[0], xs[1], xs[2]];
        let c = [nr.origins[0], nr.origins[1], nr.origins[2]];
        let v = [nr.directions[0], nr.directions[1], nr.directions[2]];
        let (poses, geometry) = np3p::np3p_with_case(&p, (&c, &v), options.np3p_case)?;
        stats.push(("geometry", Stat::Text(geometry.label().into())));
        stats.push(("solutions", Stat::Count(poses.len())));
        found.extend(poses.into_iter().map(closed));
    } else {
        let init = chen_chang_init(&xs, &nr, &options.init);
        stats.push(("triples_drawn", Stat::Count(init.drawn)));
        stats.push(("triples_dropped", Stat::Count(init.dropped)));
        stats.push(("candidates", Stat::Count(init.candidates.len())));
        let best_start = init.candidates.first().map(|c| c.pose);
        let starts = |extra: Vec<Pose>| {
            let mut ranked: Vec<(f64, Pose)> = init
                .candidates
                .iter()
                .map(|c| (c.error, c.pose))
                .chain(
                    extra
                        .into_iter()
                        .map(|p| (point_to_ray_error(&p, &xs, &nr), p)),
                )
                .filter(|(e, _)| e.is_finite())
                .collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut out: Vec<Pose> = Vec::new();
            for (_, p) in ranked {
                if options.max_starts > 0 && out.len() >= options.max_starts {
                    break;
                }
                if !out.iter().any(|q| same_pose(q, &p)) {
                    out.push(p);
                }
            }
            out
        };
        match method {
            GpnpMethod::ChenChangInit => {
                found.extend(init.candidates.iter().map(|c| closed(c.pose)));
            }
            GpnpMethod::Icp => {
                if let Some(s) = best_start {
                    let r = icp(&xs, &nr, &s, &options.icp);
                    found.push(Found {
                        pose: r.pose,
                        iterations: r.iterations,
                        converged: r.converged,
                        information: None,
                    });
                }
            }
            GpnpMethod::ChenChang => {
                let s = starts(Vec::new());
                stats.push(("starts", Stat::Count(s.len())));
                found.extend(
                    icp_multi_start(&xs, &nr, &s, &options.icp)
                        .iter()
                        .map(|r| Found {
                            pose: r.pose,
                            iterations: r.iterations,
                            converged: r.converged,
                            information: None,
                        }),
                );
            }
            GpnpMethod::GaussNewton => {
                if let Some(s) = best_start {
                    found.push(from_lm(&gauss_newton(&s, &xs, &nr, &options.lm)));
                }
            }
            GpnpMethod::LevenbergMarquardt => {
                if let Some(s) = best_start {
                    found.push(from_lm(&levenberg_marquardt(&s, &xs, &nr, &options.lm)));
                }
            }
            GpnpMethod::Auto | GpnpMethod::Np3p => {
                let used: Vec<[usize; 3]> = init.candidates.iter().map(|c| c.triple).collect();
                let mut extra = Vec::new();
                for t in np3p_triples(&xs, options.auto_np3p_triples, &used) {
                    extra.extend(chen_chang_init::triple_poses(
                        &xs,
                        &nr,
                        t,
                        true,
                        &init.virtual_centre,
                    ));
                }
                stats.push(("np3p_candidates", Stat::Count(extra.len())));
                let s = starts(extra);
                stats.push(("starts", Stat::Count(s.len())));
                let icps = icp_multi_start(&xs, &nr, &s, &options.icp);
                // Angular refinement from the best distinct ICP results and the best raw starts.
                let mut seeds: Vec<Pose> = Vec::new();
                for p in icps.iter().map(|r| r.pose).chain(s.iter().copied()) {
                    if seeds.len() >= options.auto_refine_starts.max(1) {
                        break;
                    }
                    if !seeds.iter().any(|q| same_pose(q, &p)) {
                        seeds.push(p);
                    }
                }
                // The perspective approximation on all the points (eq. 15's virtual centre, SQPnP on the ray
                // directions): a start that needs no solvable triple, so noise that leaves every exact or
                // approximated triple without a solution still gives a pose.
                let central = whole_set_perspective_starts(&xs, &nr, &init.virtual_centre);
                stats.push(("perspective_starts", Stat::Count(central.len())));
                for p in central {
                    if !seeds.iter().any(|q| same_pose(q, &p)) {
                        seeds.push(p);
                    }
                }
                found.extend(
                    seeds
                        .iter()
                        .map(|p| from_lm(&refine_angular(p, &xs, &nr, &options.lm))),
                );
            }
        }
        if options.refine && method != GpnpMethod::Auto {
            angular_ranking = true;
            for f in &mut found {
                *f = from_lm(&refine_angular(&f.pose, &xs, &nr, &options.lm));
            }
        }
    }
    if method == GpnpMethod::Auto {
        stats.push(("path", Stat::Text("full".into())));
    }
    report(
        &problem,
        method,
        angular_ranking,
        found,
        &stats,
        options,
        None,
    )
}

/// `auto`'s fast path ([`auto_fast`]): its solutions when the test of its answer passes after the first stage or
/// the second (stats `minima`, `stage`, `path: fast`), else `None` (the full search follows).
fn fast_auto(problem: &Problem<'_>, options: &GpnpOptions) -> Option<Vec<GpnpSolution>> {
    let fast = auto_fast::FastPath::new(problem.xs, problem.nr);
    let sigma = options.noise_sigma.unwrap_or(auto_fast::DEFAULT_SIGMA_RAD);
    let mut minima = fast.first_minima(&options.lm);
    let mut stage = 1;
    if !fast.fit_holds(&minima, sigma) {
        if problem.xs.len() <= auto_fast::ALL_TRIPLES_UP_TO {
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
    let solutions = report(
        problem,
        GpnpMethod::Auto,
        true,
        found,
        &stats,
        options,
        Some(fast.objective()),
    )
    .ok()?;
    auto_fast::attitude_pinned(&solutions[0], sigma).then_some(solutions)
}

/// A validated problem in its original and its normalized frame.
struct Problem<'a> {
    object_points: &'a [V3],
    rays: &'a Rays,
    frame: &'a Frame,
    xs: &'a [V3],
    nr: &'a Rays,
}

/// The poses found ranked in the normalized frame (by the angular cost when `angular_ranking`, else by eq. 18),
/// duplicates removed, reported in the original frame with both objectives and the precision (never empty).
///
/// With `objective` (the fast path of `auto`), the ranking is by its angular cost and the precision comes from
/// its normal matrix in the normalized frame ([`precision_from_normalized`]); without, from the angular errors
/// and the residuals in the original frame.
fn report(
    problem: &Problem<'_>,
    method: GpnpMethod,
    angular_ranking: bool,
    found: Vec<Found>,
    stats: &Stats,
    options: &GpnpOptions,
    objective: Option<&point_to_ray::AngularRays<'_>>,
) -> Result<Vec<GpnpSolution>> {
    let Problem {
        object_points,
        rays,
        frame,
        xs,
        nr,
    } = *problem;
    let n = xs.len();
    // Rank in the normalized frame, remove duplicates, report in the original one.
    let angular_cost = |p: &Pose| angular_errors(p, xs, nr).iter().map(|a| a * a).sum::<f64>();
    let mut scored: Vec<(f64, Found)> = found
        .into_iter()
        .filter(|f| {
            f.pose
                .rotation
                .iter()
                .chain(f.pose.translation.iter())
                .all(|v| v.is_finite())
        })
        .map(|f| {
            let key = if let Some(o) = objective {
                o.cost(&f.pose)
            } else if angular_ranking {
                angular_cost(&f.pose)
            } else {
                point_to_ray_error(&f.pose, xs, nr)
            };
            (key, f)
        })
        .filter(|(k, _)| k.is_finite())
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut distinct: Vec<Found> = Vec::new();
    for (_, f) in scored {
        if !distinct.iter().any(|d| same_pose(&d.pose, &f.pose)) {
            distinct.push(f);
        }
    }
    if distinct.is_empty() {
        return Err(Error::NoSolution(format!(
            "{method} found no pose for these {n} correspondences; check them or try another method"
        )));
    }
    let solutions: Vec<GpnpSolution> = distinct
        .into_iter()
        .map(|f| {
            let pose = frame.to_original(&f.pose);
            let angles = angular_errors(&pose, object_points, rays);
            let precision = match objective {
                Some(o) => precision_from_normalized(o, frame, &f, options.noise_sigma),
                None => crate::precision::precision_of_residuals(
                    (0..n).map(|i| angular_residual(&pose, object_points, rays, i)),
                    options.noise_sigma,
                ),
            };
            GpnpSolution {
                pose,
                point_to_ray_rms: crate::metrics::point_to_ray_rms(&pose, object_points, rays),
                angular_rms_rad: (angles.iter().map(|a| a * a).sum::<f64>() / n as f64).sqrt(),
                iterations: f.iterations,
                converged: f.converged,
                method,
                stats: crate::pnp::with_precision_stats(stats.clone(), precision.as_ref()),
                precision,
            }
        })
        // Coordinates near the f64 range can overflow on the way back from the normalized frame.
        .filter(|s| is_finite_pose(&s.pose))
        .collect();
    if solutions.is_empty() {
        return Err(Error::NoSolution(format!(
            "{method}: the pose overflows in the input's units (coordinates up to {:.1e}); rescale the \
             points and ray origins",
            object_points
                .iter()
                .chain(rays.origins.iter())
                .map(|p| p.amax())
                .fold(0.0, f64::max)
        )));
    }
    Ok(solutions)
}

/// The precision in the original frame of the pose `normalized` of the normalized frame, from the angular
/// objective's `J^T J` there: with `t_o = t_n / s - R c_w + c_d` the increments map as `(w, dt_o) = T (w, dt_n)`,
/// `T = [[I, 0], [[R c_w]x, I / s]]`, so `J_o = J_n T^-1` and `J_o^T J_o = T^-T J_n^T J_n T^-1` with
/// `T^-1 = [[I, 0], [-s [R c_w]x, s I]]` (the residuals, hence the cost, are the same in both frames). `None` when
/// a point is behind its ray (it has no Jacobian), as [`crate::precision::precision_of_residuals`].
fn precision_from_normalized(
    objective: &point_to_ray::AngularRays<'_>,
    frame: &Frame,
    found: &Found,
    sigma: Option<f64>,
) -> Option<crate::precision::PosePrecision> {
    let normalized = &found.pose;
    let (cost, a) = match found.information {
        Some(known) => known,
        None => {
            let at = objective.linearize(normalized);
            (at.complete.then_some(at.cost)?, at.normal)
        }
    };
    let information = crate::refine::normal_to_original(
        &a,
        &normalized.rotation,
        &frame.world_centre,
        frame.scale,
    );
    crate::precision::PosePrecision::new(&information, cost, 2 * objective.len(), sigma)
}

fn is_finite_pose(p: &Pose) -> bool {
    p.rotation
        .iter()
        .chain(p.translation.iter())
        .all(|v| v.is_finite())
}
