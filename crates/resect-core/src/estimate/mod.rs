//! The validated entry points, central and generalized alike, above the solvers of [`crate::pnp`] and
//! [`crate::gpnp`]: one input check ([`checks`]), one normalization frame ([`crate::geometry::frame`]), one
//! ranking of minima ([`rank`]), one set of verdicts ([`verdict`]: fit, ambiguity, precision), one fast/full
//! `auto` with one set of parameters ([`auto`]), the methods by name ([`methods`]) and the precision of a pose
//! ([`precision`]). [`central`] and [`generalized`] are the PnP entry points, [`lines`] the pose from points and lines, [`robust`](mod@robust) the RANSAC
//! ones.

pub mod auto;
pub mod central;
pub mod checks;
pub mod generalized;
pub mod intrinsics;
pub mod lines;
pub mod methods;
pub mod precision;
pub mod rank;
pub mod robust;
pub mod verdict;

pub use central::{solve_pnp, solve_pnp_all, solve_pnp_weighted, Method, Solution, SolveOptions};
pub use generalized::scaled::{
    ransac_gpnp_scaled, solve_gpnp_scaled, RobustScaled, ScaledGpnpSolution,
};
pub use generalized::{solve_gpnp, GpnpMethod, GpnpOptions, GpnpSolution};
pub use intrinsics::{
    ransac_pnp_intrinsics, solve_pnp_intrinsics, IntrinsicsSolution, RobustIntrinsics, Unknown,
};
pub use lines::robust::{ransac_pnpl, RobustPnplSolution};
pub use lines::{solve_pnpl, PnplPixels};
pub use robust::{ransac_gpnp, ransac_pnp, ransac_pnp_with_gravity, RobustSolution};
