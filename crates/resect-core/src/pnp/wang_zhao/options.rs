//! The options of the Wang & Zhao (2019) method: the local-minimum test's threshold (step 4) and the re-runs and
//! refinements beyond the paper.

/// The objective threshold of the local-minimum test (step 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// The paper's test: the first pose is a local minimum when `E > value`. `E` has units of squared length of the
    /// points the solver sees (through [`crate::estimate::solve_pnp`], the world points centred and scaled to a mean
    /// distance of sqrt(3) from their centroid, about the size of the paper's simulated scenes) and grows with the
    /// noise and the squared depths, so the value is scene dependent; the paper gives none.
    Paper(f64),
    /// A scale-free test: with `s_i` the sine of the angle between bearing `i` and its point under the pose, the
    /// first pose is a local minimum when `sum_i s_i^2 / sigma_rad^2` exceeds the chi-square quantile of
    /// `1 - significance` for `2n - 6` degrees of freedom (at least 1): the sum is chi-square distributed at the
    /// true minimum when each bearing carries isotropic angular noise of standard deviation `sigma_rad` (pixel noise
    /// over the focal length in pixels). A larger `sigma_rad` accepts more first poses; too small a value only
    /// costs the three re-runs.
    ChiSquare {
        /// The angular standard deviation of a bearing, per tangent direction (radians).
        sigma_rad: f64,
        /// The probability of calling a true minimum a local one.
        significance: f64,
    },
}

/// The paper's threshold used by [`WangZhaoOptions::paper`]: `E` of 3 px noise on a paper scene (f = 800 px,
/// depths of a few units, four points) is of the order 1e-3.
pub const PAPER_THRESHOLD: f64 = 1e-2;

/// Options of [`wang_zhao`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WangZhaoOptions {
    /// The objective threshold of the local-minimum test. Default
    /// `ChiSquare { sigma_rad: 1e-3, significance: 0.01 }` (1 px at a focal length of 1000 px).
    pub objective_threshold: Threshold,
    /// Stop a run when `(E_prev - E) / E_prev` falls below this. Default 1e-12.
    pub tolerance: f64,
    /// The cap on attitude steps of one run. Default 5000.
    pub max_iterations: usize,
    /// Re-run from every column of G when the test fires, instead of stopping at the first re-run that passes the
    /// test. Default true.
    pub try_all_candidates: bool,
    /// Beyond the paper: when a run ends with a point behind the camera, re-run once from the attitude turned by
    /// 180 deg about the normal of the points' best-fit plane (`R' = R (2 n n^T - I)`). `E` only sees lines of
    /// sight, so a pose and its mirror `X_c -> -X_c` through the camera centre have the same objective; for
    /// coplanar points the turned attitude with its optimal position is exactly that mirror, the physical
    /// solution the alternation missed. Default true.
    pub flip_behind: bool,
    /// Beyond the paper: when the test fires, also re-run from the first attitude and the three columns of G with
    /// `gamma + 180 deg` (the attitude turned by 180 deg about the optical axis, `Rz(pi) R`). G keeps `gamma`, so
    /// it cannot leave a minimum whose roll is half a turn off, the usual wrong minimum of non-coplanar scenes.
    /// When the first run ended behind the camera and its [`WangZhaoOptions::flip_behind`] re-run did better, the
    /// turned attitudes of both are tried. Default true.
    pub try_gamma_flip: bool,
    /// Beyond the paper: for coplanar points, make the re-runs even when the first pose passes the test. Coplanar
    /// points have two minima of `E` in general (the planar pose ambiguity, the paper's Fig. 2), and a wrong one
    /// can have a residual below any noise-based threshold; of all runs the one with the smallest `E` is kept.
    /// Default true.
    pub rerun_coplanar: bool,
    /// Beyond the paper: after the first [`GAUSS_NEWTON_AFTER`] attitude steps, each step is followed by a
    /// Gauss-Newton step on the same `E(R, t)` of eq. 11 (then the position of eq. 13), kept when it lowers `E`.
    /// The alternation converges linearly, at times very slowly; Gauss-Newton converges quadratically at a
    /// zero-residual minimum and fast near any other. Default true.
    pub gauss_newton: bool,
    /// Beyond the paper: the local-minimum test also requires the run to have ended at a stationary point of `E`
    /// (the Gauss-Newton step there turns the attitude by at most [`STATIONARY_RAD`]), so a run that stopped on a
    /// plateau or at the iteration cap is not accepted for a small residual. Default true.
    pub require_stationary: bool,
}

/// The attitude steps of a run before [`WangZhaoOptions::gauss_newton`] starts: the first steps of the alternation
/// make its large moves, which decide the basin it ends in.
pub const GAUSS_NEWTON_AFTER: usize = 3;

/// The largest attitude change (radians) of the Gauss-Newton step at a pose called stationary.
pub const STATIONARY_RAD: f64 = 1e-8;

impl Default for WangZhaoOptions {
    fn default() -> Self {
        Self {
            objective_threshold: Threshold::ChiSquare {
                sigma_rad: 1e-3,
                significance: 0.01,
            },
            tolerance: 1e-12,
            max_iterations: 5000,
            try_all_candidates: true,
            flip_behind: true,
            try_gamma_flip: true,
            rerun_coplanar: true,
            gauss_newton: true,
            require_stationary: true,
        }
    }
}

impl WangZhaoOptions {
    /// The paper's method as written: the threshold on `E` ([`PAPER_THRESHOLD`]), the first acceptable re-run,
    /// the plain alternation and none of the re-runs beyond G.
    pub fn paper() -> Self {
        Self {
            objective_threshold: Threshold::Paper(PAPER_THRESHOLD),
            try_all_candidates: false,
            flip_behind: false,
            try_gamma_flip: false,
            rerun_coplanar: false,
            gauss_newton: false,
            require_stationary: false,
            ..Self::default()
        }
    }
}
