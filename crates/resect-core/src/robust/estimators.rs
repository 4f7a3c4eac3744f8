//! The absolute-pose estimators of the RANSAC loop ([`super::ransac::Estimator`]).
//!
//! - [`CentralPose`]: Lambda Twist P3P ([`crate::pnp::p3p::p3p`], up to four poses, no heap) on three bearings;
//!   the residual is the pixel reprojection error through a [`CameraModel`] (threshold in pixels) or the angle
//!   between the bearing and the transformed point (threshold in radians); the local optimization is
//!   Levenberg-Marquardt on the inliers ([`refine_reprojection`] with a camera, [`refine_bearings`] without). With a
//!   plain pinhole camera ([`CameraModel::as_pinhole`]) the reprojection is written out on matches laid out for
//!   it, four a step ([`PinholeMatches`]), rather than called through the camera model for every match.
//! - [`GeneralizedPose`]: the generalized P3P by three quadrics ([`crate::gpnp::gp3p::gp3p`], up to eight poses,
//!   the solutions of Chen & Chang's NP3P at a fifth of its time) on three rays; the
//!   residual is the angle between the ray and the direction from its origin to the transformed point (radians);
//!   the local optimization is the angular Levenberg-Marquardt ([`refine_angular`]) on the inliers.
//!
//! Degenerate samples (coincident or nearly collinear world points, coincident bearings) give no model.

use super::pinhole_score::PinholeMatches;
use super::ransac::{residual_msac_score, Estimator};
use crate::camera::{CameraModel, Rays};
use crate::geometry::frame::{Frame, MEAN_DISTANCE};
use crate::gpnp::gp3p::gp3p;
use crate::pnp::p3p::p3p;
use crate::pnp::p5pfr::{p5pf, p5pfr, FocalRadialPose};
use crate::pnp::up2p::up2p;
use crate::pose::Pose;
use crate::refine::intrinsics::{refine_with_intrinsics, BaseIntrinsics, WithIntrinsics};
use crate::refine::prior::PosePrior;
use crate::refine::rays::refine_angular;
use crate::refine::{refine_with_prior, LmOptions, LmResult, Observations};
use nalgebra::{Vector2, Vector3};

type V3 = Vector3<f64>;

/// A sample triangle whose doubled area is below this fraction of its longest squared side is degenerate
/// (nearly collinear points give poses that are unstable about their line).
pub const SAMPLE_COLLINEAR_RATIO: f64 = 1e-6;
/// Bearings of a sample closer than this angle (radians) are the same direction.
pub const SAMPLE_COINCIDENT_BEARING: f64 = 1e-9;

/// The Levenberg-Marquardt options of a local optimization (fewer steps than a final refinement: the loop refits
/// again on the final inliers).
pub(crate) fn lo_options() -> LmOptions {
    LmOptions {
        max_iterations: 10,
        ..LmOptions::default()
    }
}

/// Whether three world points are coincident or nearly collinear.
pub fn degenerate_points(p: &[V3; 3]) -> bool {
    let (d1, d2, d3) = (p[1] - p[0], p[2] - p[0], p[2] - p[1]);
    let longest = d1
        .norm_squared()
        .max(d2.norm_squared())
        .max(d3.norm_squared());
    let area2 = d1.cross(&d2).norm();
    !(longest > 0.0 && longest.is_finite() && area2 > SAMPLE_COLLINEAR_RATIO * longest)
}

/// Whether two world points are one position (to 1e-12 of their size).
pub(crate) fn same_point(a: &V3, b: &V3) -> bool {
    let tolerance = 1e-12 * a.amax().max(b.amax());
    (a - b).norm_squared() <= tolerance * tolerance
}

/// Whether two bearings are closer than [`SAMPLE_COINCIDENT_BEARING`]: `atan2(|a x b|, a . b)` below it, that is
/// `a . b > 0` and `|a x b| < tan(angle) a . b`, where `tan(angle)` is `angle` to rounding (the next term,
/// `angle^3 / 3`, is 1e-18 of it). No arc tangent.
fn coincident_bearings(a: &V3, b: &V3) -> bool {
    let c = a.dot(b);
    let bound = SAMPLE_COINCIDENT_BEARING * c;
    c > 0.0 && a.cross(b).norm_squared() < bound * bound
}

/// The angle between two non-zero vectors (robust near 0 and pi).
pub(crate) fn angle(a: &V3, b: &V3) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

fn usable(r: &LmResult) -> Option<&LmResult> {
    let finite = r
        .pose
        .rotation
        .iter()
        .chain(r.pose.translation.iter())
        .all(|v| v.is_finite());
    (finite && r.cost.is_finite()).then_some(r)
}

/// How a central estimator measures a correspondence's error.
#[derive(Clone, Copy)]
pub enum CentralResidual<'a> {
    /// The pixel reprojection error through `camera` against `pixels` (threshold in pixels).
    Reprojection {
        /// The camera model.
        camera: &'a dyn CameraModel,
        /// The observed pixel of every correspondence.
        pixels: &'a [Vector2<f64>],
    },
    /// The angle between the bearing and the transformed point (threshold in radians).
    Angular,
}

/// Central absolute pose: world points and unit bearings; with a known gravity direction, samples of two
/// points through the upright solver and refinements with the gravity prior.
pub struct CentralPose<'a> {
    points: &'a [V3],
    bearings: &'a [V3],
    residual: CentralResidual<'a>,
    /// The gravity prior (only its gravity part is read) and the image sigma that weighs it.
    gravity: Option<(PosePrior, f64)>,
    /// The matches laid out for the written-out reprojection, when the camera is a plain pinhole.
    pinhole: Option<PinholeMatches>,
}

impl<'a> CentralPose<'a> {
    /// An estimator on `points[i]` seen along `bearings[i]` (unit vectors, same length as `points`, and the same
    /// length for the pixels of a reprojection residual).
    pub fn new(points: &'a [V3], bearings: &'a [V3], residual: CentralResidual<'a>) -> Self {
        let pinhole = match residual {
            CentralResidual::Reprojection { camera, pixels } => camera
                .as_pinhole()
                .map(|k| PinholeMatches::new(&k, points, pixels)),
            CentralResidual::Angular => None,
        };
        Self {
            points,
            bearings,
            residual,
            gravity: None,
            pinhole,
        }
    }

    /// The estimator with a known gravity (`prior.gravity`; sigma 0 for exact), its prior rows weighted by the
    /// image sigma `sigma` in the refinements.
    pub fn with_gravity(self, prior: PosePrior, sigma: f64) -> Self {
        let gravity = prior.gravity.map(|g| {
            let only = PosePrior {
                gravity: Some(g),
                ..PosePrior::default()
            };
            (only, sigma)
        });
        Self { gravity, ..self }
    }

    fn refine(&self, model: &Pose, inliers: &[usize], lm: &LmOptions) -> Option<LmResult> {
        let pts: Vec<V3> = inliers.iter().map(|&i| self.points[i]).collect();
        let prior = self.gravity.as_ref().map(|(p, s)| (p, *s));
        let r = match self.residual {
            CentralResidual::Reprojection { camera, pixels } => {
                let px: Vec<Vector2<f64>> = inliers.iter().map(|&i| pixels[i]).collect();
                refine_with_prior(model, &pts, Observations::Pixels(&px, camera), prior, lm)
            }
            CentralResidual::Angular => {
                let b: Vec<V3> = inliers.iter().map(|&i| self.bearings[i]).collect();
                refine_with_prior(model, &pts, Observations::Bearings(&b), prior, lm)
            }
        };
        usable(&r).cloned()
    }

    /// The upright two-point poses of a sample of two.
    fn upright_solve(&self, s: &[usize], prior: &PosePrior, models: &mut Vec<Pose>) {
        let Some(g) = prior.gravity else {
            return;
        };
        let p = [self.points[s[0]], self.points[s[1]]];
        let b = [self.bearings[s[0]], self.bearings[s[1]]];
        if same_point(&p[0], &p[1]) || coincident_bearings(&b[0], &b[1]) {
            return;
        }
        models.extend(up2p(&p, &b, &g.in_camera, &g.in_world));
    }
}

impl Estimator for CentralPose<'_> {
    type Model = Pose;

    fn num_data(&self) -> usize {
        self.points.len()
    }

    fn sample_size(&self) -> usize {
        if self.gravity.is_some() {
            2
        } else {
            3
        }
    }

    fn minimal_solve(&self, s: &[usize], models: &mut Vec<Pose>) {
        if let Some((prior, _)) = &self.gravity {
            return self.upright_solve(s, prior, models);
        }
        let p = [self.points[s[0]], self.points[s[1]], self.points[s[2]]];
        let b = [
            self.bearings[s[0]],
            self.bearings[s[1]],
            self.bearings[s[2]],
        ];
        if degenerate_points(&p)
            || coincident_bearings(&b[0], &b[1])
            || coincident_bearings(&b[0], &b[2])
            || coincident_bearings(&b[1], &b[2])
        {
            return;
        }
        models.extend(p3p(&p, &b));
    }

    fn same_position(&self, a: usize, b: usize) -> bool {
        same_point(&self.points[a], &self.points[b])
    }

    fn residual(&self, model: &Pose, i: usize) -> f64 {
        if let Some(m) = &self.pinhole {
            return m.residual(model, i);
        }
        let p = model.transform(&self.points[i]);
        match self.residual {
            CentralResidual::Reprojection { camera, pixels } => match camera.project(&p) {
                Some(px) => (px - pixels[i]).norm_squared(),
                None => f64::INFINITY,
            },
            CentralResidual::Angular => angle(&p, &self.bearings[i]).powi(2),
        }
    }

    fn msac_score(&self, model: &Pose, t2: f64, bound: f64) -> f64 {
        match &self.pinhole {
            Some(m) => m.msac_score(model, t2, bound),
            None => residual_msac_score(self, model, t2, bound),
        }
    }

    fn local_optimize(&self, model: &Pose, inliers: &[usize]) -> Option<Pose> {
        self.refine(model, inliers, &lo_options()).map(|r| r.pose)
    }

    fn final_refit(&self, model: &Pose, inliers: &[usize]) -> Option<(Pose, bool)> {
        self.refine(model, inliers, &LmOptions::default())
            .map(|r| (r.pose, r.converged))
    }
}

/// Generalized absolute pose: world points and rays of a generalized device (unit directions).
pub struct GeneralizedPose<'a> {
    points: &'a [V3],
    rays: &'a Rays,
}

impl<'a> GeneralizedPose<'a> {
    /// An estimator on `points[i]` seen along ray `i` of `rays` (same length, unit directions).
    pub fn new(points: &'a [V3], rays: &'a Rays) -> Self {
        Self { points, rays }
    }

    fn refine(&self, model: &Pose, inliers: &[usize], lm: &LmOptions) -> Option<LmResult> {
        let pts: Vec<V3> = inliers.iter().map(|&i| self.points[i]).collect();
        let sub = Rays {
            origins: inliers.iter().map(|&i| self.rays.origins[i]).collect(),
            directions: inliers.iter().map(|&i| self.rays.directions[i]).collect(),
        };
        usable(&refine_angular(model, &pts, &sub, lm)).cloned()
    }
}

impl Estimator for GeneralizedPose<'_> {
    type Model = Pose;

    fn num_data(&self) -> usize {
        self.points.len()
    }

    fn sample_size(&self) -> usize {
        3
    }

    fn minimal_solve(&self, s: &[usize], models: &mut Vec<Pose>) {
        let p = [self.points[s[0]], self.points[s[1]], self.points[s[2]]];
        if degenerate_points(&p) {
            return;
        }
        let c = [
            self.rays.origins[s[0]],
            self.rays.origins[s[1]],
            self.rays.origins[s[2]],
        ];
        let v = [
            self.rays.directions[s[0]],
            self.rays.directions[s[1]],
            self.rays.directions[s[2]],
        ];
        models.extend(gp3p(&p, &c, &v));
    }

    fn same_position(&self, a: usize, b: usize) -> bool {
        same_point(&self.points[a], &self.points[b])
    }

    fn residual(&self, model: &Pose, i: usize) -> f64 {
        let d = model.transform(&self.points[i]) - self.rays.origins[i];
        angle(&d, &self.rays.directions[i]).powi(2)
    }

    fn local_optimize(&self, model: &Pose, inliers: &[usize]) -> Option<Pose> {
        self.refine(model, inliers, &lo_options()).map(|r| r.pose)
    }

    fn final_refit(&self, model: &Pose, inliers: &[usize]) -> Option<(Pose, bool)> {
        self.refine(model, inliers, &LmOptions::default())
            .map(|r| (r.pose, r.converged))
    }
}

/// Central absolute pose with unknown intrinsics: world points and their pixels relative to the principal point
/// (square pixels); samples of five through P5Pf (`D = 7`: the focal length) or P5Pfr (`D = 8`: the focal length
/// and the division coefficient; Kukelova, Bujnak & Pajdla 2013), refits with those intrinsics
/// ([`refine_with_intrinsics`]). The residual is the reprojection through the division model
/// `(u, v) = f 2 (X, Y) / (Z + sqrt(Z^2 - 4 k (X^2 + Y^2)))` (the pinhole for `k = 0`).
pub struct IntrinsicsPose<'a, const D: usize> {
    points: &'a [V3],
    centred: &'a [Vector2<f64>],
}

/// [`IntrinsicsPose`] with the focal length alone.
pub type FocalPose<'a> = IntrinsicsPose<'a, 7>;

impl<'a, const D: usize> IntrinsicsPose<'a, D> {
    /// An estimator on `points[i]` imaged at `centred[i]` (pixels from the principal point).
    pub fn new(points: &'a [V3], centred: &'a [Vector2<f64>]) -> Self {
        Self { points, centred }
    }

    fn refine(
        &self,
        model: &FocalRadialPose,
        inliers: &[usize],
        lm: &LmOptions,
    ) -> Option<(FocalRadialPose, bool)> {
        let pts: Vec<V3> = inliers.iter().map(|&i| self.points[i]).collect();
        let px: Vec<Vector2<f64>> = inliers.iter().map(|&i| self.centred[i]).collect();
        let frame = Frame::normalizing(&pts, MEAN_DISTANCE)?;
        let xs = frame.apply_all(&pts);
        let base = BaseIntrinsics {
            fx: model.focal,
            fy: model.focal,
            cx: 0.0,
            cy: 0.0,
        };
        let start = WithIntrinsics::<D> {
            pose: frame.pose_to_normalized(&model.pose),
            log_scale: 0.0,
            division: model.division,
        };
        let found = refine_with_intrinsics(start, &base, &xs, &px, lm)?;
        let pose = frame.pose_to_original(&found.state.pose);
        let focal = model.focal * found.state.log_scale.exp();
        let division = found.state.division;
        let usable = found.cost.is_finite()
            && focal.is_finite()
            && focal > 0.0
            && division.is_finite()
            && pose.is_finite();
        usable.then_some((
            FocalRadialPose {
                pose,
                focal,
                division,
            },
            found.termination.is_converged(),
        ))
    }
}

impl<const D: usize> Estimator for IntrinsicsPose<'_, D> {
    type Model = FocalRadialPose;

    fn num_data(&self) -> usize {
        self.points.len()
    }

    fn sample_size(&self) -> usize {
        5
    }

    fn minimal_solve(&self, s: &[usize], models: &mut Vec<FocalRadialPose>) {
        let p: [V3; 5] = std::array::from_fn(|k| self.points[s[k]]);
        let u: [Vector2<f64>; 5] = std::array::from_fn(|k| self.centred[s[k]]);
        models.extend(if D > 7 { p5pfr(&p, &u) } else { p5pf(&p, &u) });
    }

    fn same_position(&self, a: usize, b: usize) -> bool {
        same_point(&self.points[a], &self.points[b])
    }

    fn residual(&self, model: &FocalRadialPose, i: usize) -> f64 {
        let p = model.pose.transform(&self.points[i]);
        let root = p.z * p.z - 4.0 * model.division * (p.x * p.x + p.y * p.y);
        let depth = p.z + root.max(0.0).sqrt();
        if p.z <= 0.0 || root < 0.0 || depth <= 0.0 {
            return f64::INFINITY;
        }
        let predicted = Vector2::new(p.x, p.y) * (2.0 * model.focal / depth);
        (predicted - self.centred[i]).norm_squared()
    }

    fn local_optimize(
        &self,
        model: &FocalRadialPose,
        inliers: &[usize],
    ) -> Option<FocalRadialPose> {
        self.refine(model, inliers, &lo_options()).map(|r| r.0)
    }

    fn final_refit(
        &self,
        model: &FocalRadialPose,
        inliers: &[usize],
    ) -> Option<(FocalRadialPose, bool)> {
        self.refine(model, inliers, &LmOptions::default())
    }
}
