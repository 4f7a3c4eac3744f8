//! The validated generalized entry point [`solve_gpnp`] (Chen & Chang 2004's problem: world points seen along
//! rays of a device whose rays need not meet in one point). It checks the input ([`super::checks`]), normalizes the
//! world and the device coordinates ([`Frame`]: centre and scale, so results do not depend on units), runs a
//! [`GpnpMethod`] and reports [`GpnpSolution`]s with both objectives ([`report`]). `auto` first tries the fast
//! path of [`fast`] (a few NP3P starts, one or two refinements, a test of the answer; stats `path: fast`) and runs
//! its full search ([`full`]) when the test fails (`path: full`).

pub mod fast;
pub mod full;
pub mod report;
pub mod scaled;

use super::checks::check_generalized;
pub use super::methods::GpnpMethod;
use crate::camera::Rays;
use crate::error::{Configuration, Error, Result};
use crate::estimate::precision::PosePrecision;
use crate::geometry::frame::Frame;
use crate::gpnp::chen_chang_init::InitOptions;
use crate::gpnp::icp::IcpOptions;
use crate::gpnp::np3p;
use crate::limits::{check_at_most, check_iterations, MAX_TRIPLES, MAX_TRIPLE_WORK};
use crate::pose::Pose;
use crate::refine::rays::normalized_rays;
use crate::refine::{LmOptions, LmResult};
use crate::report::Stats;
use nalgebra::Vector3;
use report::rank_and_report;

type V3 = Vector3<f64>;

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
    /// answer against it ([`crate::estimate::auto::DEFAULT_SIGMA_RAD`] when none) and the precision uses it (the a-posteriori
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
    /// Whether the angular residuals are consistent with the noise (`noise_sigma`, else
    /// [`DEFAULT_SIGMA_RAD`](crate::estimate::auto::DEFAULT_SIGMA_RAD); see
    /// [`fit_verdict`](crate::estimate::verdict::fit_verdict)).
    pub fit_ok: bool,
    /// One-line reasons not to trust the pose (a bad fit, no convergence); empty for a trusted one.
    pub warnings: Vec<String>,
    /// What the method reports beside the pose.
    pub stats: Stats,
    /// The first-order precision of the pose on the angular residuals, with the a-posteriori variance factor
    /// (rescale with [`PosePrecision::with_sigma`] for a known noise, radians).
    pub precision: Option<PosePrecision>,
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
    check_noise_sigma(options)?;
    check_at_most("triples", options.init.triples, MAX_TRIPLES, "<= 100000")?;
    check_at_most(
        "triples * points",
        options.init.triples.saturating_mul(object_points.len()),
        MAX_TRIPLE_WORK,
        "<= 1e9",
    )?;
    check_at_most("max_starts", options.max_starts, MAX_TRIPLES, "<= 100000")?;
    check_iterations(options.lm.max_iterations)?;
    let rays = check_generalized(object_points, rays, method)?;
    let frame = Frame::of_points_and_origins(object_points, &rays.origins).ok_or(
        Error::DegenerateConfiguration {
            configuration: Configuration::CoincidentPoints,
        },
    )?;
    let (xs, nr) = (
        frame.apply_all(object_points),
        normalized_rays(&frame, &rays),
    );
    let problem = NormalizedProblem {
        object_points,
        rays: &rays,
        frame: &frame,
        xs: &xs,
        nr: &nr,
    };
    if method == GpnpMethod::Auto {
        if let Some(solutions) = fast::solve(&problem, options) {
            return Ok(solutions);
        }
    }
    full::solve(&problem, method, options)
}

/// `options.noise_sigma` finite and positive when given.
pub(crate) fn check_noise_sigma(options: &GpnpOptions) -> Result<()> {
    match options.noise_sigma {
        Some(sigma) if !(sigma.is_finite() && sigma > 0.0) => Err(Error::OutOfRange {
            parameter: "noise_sigma",
            value: sigma,
            requirement: "finite and > 0 (radians)",
        }),
        _ => Ok(()),
    }
}

/// A validated problem in its original and its normalized frame.
pub(crate) struct NormalizedProblem<'a> {
    pub(crate) object_points: &'a [V3],
    pub(crate) rays: &'a Rays,
    pub(crate) frame: &'a Frame,
    pub(crate) xs: &'a [V3],
    pub(crate) nr: &'a Rays,
}

/// One pose and what the stage that produced it reports (normalized frame).
pub(crate) struct Found {
    pub(crate) pose: Pose,
    pub(crate) iterations: usize,
    pub(crate) converged: bool,
    /// The angular cost and its `J^T J` at the pose when the stage computed them (the fast path).
    pub(crate) information: Option<(f64, nalgebra::Matrix6<f64>)>,
}

pub(crate) fn from_lm(r: &LmResult) -> Found {
    Found {
        pose: r.pose,
        iterations: r.iterations,
        converged: r.converged,
        information: None,
    }
}
