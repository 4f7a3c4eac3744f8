//! Generalized (non-central) PnP solvers after C.-S. Chen, W.-Y. Chang, "On pose recovery for generalized visual
//! sensors", IEEE TPAMI 26(7), 2004: world points seen along rays `(c_i, v_i)` of a device whose rays need not
//! meet in one point (a multi-camera rig, a catadioptric or pushbroom sensor). Pose convention: world -> device,
//! `X_dev = R X_w + t`; a world point `X` observes ray `i` when `R X + t = c_i + s v_i` with `s > 0`.
//!
//! One solver per file: [`np3p`] (Section 3.1, exact, three points), [`special_cases`] (Section 3.2 and the
//! singular cases), [`chen_chang_init`](mod@chen_chang_init) (Algorithm 1), [`icp`](mod@icp) (Algorithm 2 and
//! its multi-start) and [`point_to_ray`] (the Gauss-Newton and Levenberg-Marquardt baselines on eq. 18);
//! [`ray_geometry`] holds the last step they share (a pose from three points on three rays). By the intersection of
//! three quadrics (Kukelova, Heller & Fitzgibbon, CVPR 2016): [`gp3p`] solves the three-point problem again,
//! faster, and [`gp4ps`] four points with the world's unknown scale ([`ScaledPose`]). With the gravity direction
//! known in both frames (the upright case), [`ugp2p`] solves two points and [`ugp3ps`] three points with an unknown
//! scale. The validated entry point is
//! [`crate::estimate::solve_gpnp`].

pub mod chen_chang_init;
pub mod gp3p;
pub mod gp4ps;
pub mod icp;
pub mod np3p;
pub mod point_to_ray;
pub mod ray_geometry;
pub mod special_cases;
pub mod ugp2p;
pub mod ugp3ps;

use crate::pose::Pose;

/// A pose with the scale of the world, for the solvers with unknown scale: the device sees `scale * R X + t`
/// (`R`, `t` the pose's rotation and translation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledPose {
    /// Rotation and translation world -> device.
    pub pose: Pose,
    /// The factor applied to world coordinates before the rotation (positive).
    pub scale: f64,
}
