//! The verdicts on a pose that every entry point shares: the chi-square test of whether the noise explains a
//! minimum's cost (its fit, and whether a second minimum makes the problem ambiguous), whether the noise pins the
//! attitude down, and the stats that say where the precision's sigma came from.

use super::precision::{
    a_posteriori_widening_2_sigma, max_rotation_std, PosePrecision, SigmaSource,
};
use crate::camera::ImageSize;
use crate::report::{Stat, Stats};
use crate::stats::chi_square_cdf;
use nalgebra::Vector2;

/// The stats of a pose with the source of its precision: `sigma_source` ("given" or "a-posteriori"), `sigma`,
/// `sigma_a_posteriori` and `redundancy`.
pub fn with_precision_stats(mut stats: Stats, precision: Option<&PosePrecision>) -> Stats {
    if let Some(p) = precision {
        stats.push(("sigma_source", Stat::Text(p.source.name().into())));
        stats.push(("sigma", Stat::Value(p.sigma)));
        stats.push(("sigma_a_posteriori", Stat::Value(p.sigma_a_posteriori)));
        stats.push(("redundancy", Stat::Count(p.redundancy)));
    }
    stats
}

/// A residual norm beyond this many sigma is not noise (a 2D Gaussian residual reaches it with probability
/// exp(-50)): the fit verdict counts such residuals as outliers.
pub const OUTLIER_SIGMAS: f64 = 10.0;

/// The units a pose's residuals are in, for the fit verdict's words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResidualUnits {
    /// Pixels of a central camera (the noise is `sigma_px`; the robust entry point `ransac_pnp`).
    Pixels,
    /// Tangent-plane units of bearings (the noise is `sigma_rad`; `ransac_pnp`).
    Bearings,
    /// Angles between rays and points of a generalized device (the noise is `sigma_rad`; `ransac_gpnp`).
    Rays,
}

impl ResidualUnits {
    fn words(self) -> (&'static str, &'static str, &'static str) {
        match self {
            ResidualUnits::Pixels => ("px", "sigma_px", "ransac_pnp"),
            ResidualUnits::Bearings => ("rad", "sigma_rad", "ransac_pnp"),
            ResidualUnits::Rays => ("rad", "sigma_rad", "ransac_gpnp"),
        }
    }
}

/// The fit verdict of a pose: whether its residuals are consistent with the noise `sigma`, and one-line reasons
/// when they are not.
///
/// `norms` are the residual norms of every row (NaN for a point the camera cannot image). The fit is ok when
/// every point is imaged, no residual exceeds [`OUTLIER_SIGMAS`] sigma, and the chi-square test of the sum of
/// squares at [`FIT_SIGNIFICANCE`](crate::estimate::auto::FIT_SIGNIFICANCE) passes with `2 n - 6` degrees of
/// freedom (`extra_dof` added: a prior's rows).
pub fn fit_verdict(
    norms: &[f64],
    sigma: f64,
    extra_dof: i64,
    units: ResidualUnits,
) -> (bool, Vec<String>) {
    let (unit, sigma_name, robust) = units.words();
    let n = norms.len();
    let mut warnings = Vec::new();
    // one pass: the points not imaged, those beyond the outlier bound, the largest residual and the sum of squares
    let bound = OUTLIER_SIGMAS * sigma;
    let (mut not_imaged, mut outliers, mut worst, mut sq) = (0usize, 0usize, 0.0_f64, 0.0);
    for &r in norms {
        if r.is_nan() {
            not_imaged += 1;
            continue;
        }
        outliers += usize::from(r > bound);
        worst = worst.max(r);
        sq += r * r;
    }
    let count = n - not_imaged;
    if not_imaged > 0 {
        warnings.push(format!(
            "{not_imaged} of {n} points are behind the camera (or outside its valid domain) at this pose"
        ));
    }
    if outliers > 0 {
        warnings.push(format!(
            "{outliers} residuals above {OUTLIER_SIGMAS} sigma (up to {} {unit}, {sigma_name} = {sigma}): \
             outliers? use {robust}",
            readable(worst)
        ));
    }
    let explained = is_explained_with_dof(
        0.5 * sq,
        2 * count as i64 - 6 + extra_dof,
        sigma,
        crate::estimate::auto::FIT_SIGNIFICANCE,
    );
    if !explained {
        let rms = (sq / count.max(1) as f64).sqrt();
        warnings.push(format!(
            "residual rms {} {unit} is more than {sigma_name} = {sigma} explains (chi-square at 0.1 %): \
             outliers, a wrong minimum or camera, or give the real noise as {sigma_name}",
            readable(rms)
        ));
    }
    (warnings.is_empty(), warnings)
}

/// Image points that span less than this (px) cannot be pixels of a real image: normalized coordinates, or
/// millimetres on the sensor, passed as pixels.
pub const SMALLEST_PIXEL_SPAN: f64 = 4.0;

/// The share of image points that may lie outside the image (by more than a tenth of its size) before the input
/// is suspect.
pub const OUTSIDE_SHARE: f64 = 0.5;

/// Warnings on pixels whose spread is implausible for the camera: all within [`SMALLEST_PIXEL_SPAN`] px of each
/// other (at 4 points or more), or more than [`OUTSIDE_SHARE`] of them well outside an image of known size.
pub fn pixel_warnings(pixels: &[Vector2<f64>], image_size: Option<ImageSize>) -> Vec<String> {
    let mut warnings = Vec::new();
    let (low, high) = pixels.iter().fold(
        (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let span = (high - low).norm();
    if pixels.len() >= 4 && span < SMALLEST_PIXEL_SPAN {
        warnings.push(format!(
            "the {} image points span only {span:.3} px: normalized coordinates (or sensor millimetres) passed \
             as pixels? give pixels, or a camera with fx = fy = 1, cx = cy = 0",
            pixels.len()
        ));
    }
    if let Some(ImageSize { width, height }) = image_size {
        let (w, h) = (f64::from(width), f64::from(height));
        let (mx, my) = (0.1 * w, 0.1 * h);
        let outside = pixels
            .iter()
            .filter(|p| p.x < -mx || p.x > w + mx || p.y < -my || p.y > h + my)
            .count();
        if outside as f64 > OUTSIDE_SHARE * pixels.len() as f64 {
            warnings.push(format!(
                "{outside} of {} image points lie outside the {width} x {height} image: the wrong camera, pixels \
                 of another image size, or x and y swapped?",
                pixels.len()
            ));
        }
    }
    warnings
}

/// The warning of a pose that another minimum, `angle_deg` away, fits clearly better (`rms_better` against this
/// pose's `rms`): the method stopped in a wrong minimum that its own fit test cannot tell.
pub fn better_minimum_warning(
    angle_deg: f64,
    rms_better: f64,
    rms: f64,
    units: ResidualUnits,
) -> String {
    let unit = units.words().0;
    format!(
        "a pose {angle_deg:.1} deg away fits better (rms {} {unit} against {}): method 'auto' returns the best \
         minimum",
        readable(rms_better),
        readable(rms)
    )
}

/// A residual for a message: four decimals, or four significant digits in scientific notation from a million on
/// (a residual of a point far off the image would print as a hundred digits).
fn readable(value: f64) -> String {
    if value.abs() >= 1e6 {
        format!("{value:.3e}")
    } else {
        format!("{value:.4}")
    }
}

/// The warnings of a pose beside its fit: a refinement that did not converge (with why), an ambiguous pose.
pub fn state_warnings(not_converged_because: Option<&str>, ambiguous: bool) -> Vec<String> {
    let mut warnings = Vec::new();
    if let Some(why) = not_converged_because {
        warnings.push(format!("the refinement did not converge: {why}"));
    }
    if ambiguous {
        warnings.push(
            "ambiguous: another pose explains the data about as well, or the noise does not pin the attitude down"
                .into(),
        );
    }
    warnings
}

/// How many standard deviations of the attitude must stay within `ambiguity_angle_deg`.
pub const AMBIGUITY_STD_FACTOR: f64 = 2.0;

/// The chi-square goodness-of-fit test of a local minimum: `2 cost / sigma^2 <= chi2_{1 - alpha}(2n - 6)`.
/// With no redundancy (n = 3) any exact second solution is explained by the noise.
pub fn is_explained_by_noise(cost: f64, n: usize, sigma: f64, significance: f64) -> bool {
    is_explained_with_dof(cost, 2 * n as i64 - 6, sigma, significance)
}

/// The goodness-of-fit test with `dof` degrees of freedom (residual components minus 6; prior rows included).
pub(crate) fn is_explained_with_dof(cost: f64, dof: i64, sigma: f64, significance: f64) -> bool {
    if dof <= 0 {
        return true;
    }
    let statistic = 2.0 * cost / (sigma * sigma);
    // F at the mean, F(dof; dof), falls from 0.683 at one degree of freedom towards 1/2, and F one standard
    // deviation above it, F(dof + sqrt(2 dof); dof), from 0.880 towards Phi(1) = 0.841: a statistic up to there
    // passes a test at a significance up to 0.3 (at the mean) or 0.1 without an evaluation of F
    let k = dof as f64;
    if (statistic <= k && significance <= MEAN_PASSES_UP_TO)
        || (statistic <= k + (2.0 * k).sqrt() && significance <= ONE_SIGMA_PASSES_UP_TO)
    {
        return true;
    }
    // F(x) <= 1 - alpha is x <= chi2_{1 - alpha}: one evaluation of the CDF instead of a quantile search
    chi_square_cdf(statistic, k) <= 1.0 - significance
}

/// The largest significance at which a chi-square statistic equal to its mean passes (`1 - F(1; 1) = 0.317`,
/// rounded down).
const MEAN_PASSES_UP_TO: f64 = 0.3;

/// The largest significance at which a chi-square statistic one standard deviation above its mean passes
/// (`1 - F(1 + sqrt 2; 1) = 0.120`, rounded down).
const ONE_SIGMA_PASSES_UP_TO: f64 = 0.1;

/// Whether the noise pins the attitude down: [`AMBIGUITY_STD_FACTOR`] (2) standard deviations of the rotation
/// within `angle_deg`, both at the noise `sigma` the verdicts assume and, when `precision` estimated its noise,
/// at the a-posteriori `s0` widened for its own uncertainty at a 2-sigma level
/// ([`a_posteriori_widening_2_sigma`]), so that no pose reports a precision its verdict contradicts. False
/// without a precision: a cost valley too flat to invert.
pub fn attitude_pinned(precision: Option<&PosePrecision>, sigma: f64, angle_deg: f64) -> bool {
    precision.is_some_and(|p| {
        let estimated = (p.source == SigmaSource::APosteriori)
            .then(|| p.sigma_a_posteriori * a_posteriori_widening_2_sigma(p.redundancy));
        std::iter::once(sigma).chain(estimated).all(|s| {
            let c = p.with_sigma(s).covariance_rotation_translation();
            AMBIGUITY_STD_FACTOR * max_rotation_std(&c) <= angle_deg.to_radians()
        })
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn huge_residuals_read_in_scientific_notation() {
        assert_eq!(super::readable(1.3834), "1.3834");
        assert_eq!(super::readable(0.0), "0.0000");
        assert_eq!(super::readable(1.19e104), "1.190e104");
        let (_, warnings) = super::fit_verdict(
            &[1e104, 1.0, 1.0, 1.0],
            1.0,
            0,
            super::ResidualUnits::Pixels,
        );
        assert!(warnings.iter().all(|w| w.len() < 200), "{warnings:?}");
    }

    use super::*;

    #[test]
    fn the_shortcut_of_the_fit_test_agrees_with_the_cdf() {
        // the bounds behind the shortcuts, over small and large degrees of freedom
        for dof in (1..=3000).chain([10_000, 100_000, 1_000_000]) {
            let k = dof as f64;
            assert!(chi_square_cdf(k, k) <= 1.0 - MEAN_PASSES_UP_TO, "{dof}");
            let one_sigma = k + (2.0 * k).sqrt();
            assert!(
                chi_square_cdf(one_sigma, k) <= 1.0 - ONE_SIGMA_PASSES_UP_TO,
                "{dof}"
            );
        }
        // and the test with them against the CDF alone, on both sides of the bounds
        for dof in [1i64, 2, 3, 7, 30, 394, 20_000] {
            let k = dof as f64;
            for alpha in [1e-3, 0.05, 0.1, 0.3, 0.5] {
                for x in [
                    0.0,
                    0.5 * k,
                    k,
                    k + 0.5 * (2.0 * k).sqrt(),
                    k + (2.0 * k).sqrt(),
                    2.0 * k + 9.0,
                ] {
                    let exact = chi_square_cdf(x, k) <= 1.0 - alpha;
                    assert_eq!(
                        is_explained_with_dof(0.5 * x, dof, 1.0, alpha),
                        exact,
                        "{dof} {alpha} {x}"
                    );
                }
            }
        }
    }
}
