//! The central PnP methods by name: what each needs and how it is run on a normalized problem.

use super::full::auto_starts;
use super::SolveOptions;
use crate::estimate::methods::Method;
use crate::pnp::{ansar, dlt, epnp, ippe, oi, p3p, p3p_many, posit, rpp, sqpnp, wang_zhao};
use crate::pose::Pose;
use crate::report::{Stat, Stats};
use nalgebra::Vector3;

impl Method {
    /// Run the solver (no validation): candidate poses, best first.
    pub fn solve(self, object_points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
        match self {
            Method::Auto => auto_starts(object_points, bearings, &SolveOptions::default()),
            Method::Dlt => dlt::dlt(object_points, bearings),
            Method::Epnp => epnp::epnp(object_points, bearings),
            Method::Oi => oi::oi(object_points, bearings),
            Method::Rpp => rpp::rpp(object_points, bearings),
            Method::Posit => posit::posit(object_points, bearings),
            Method::Ansar => ansar::ansar(object_points, bearings),
            Method::Sqpnp => sqpnp_all(object_points, bearings),
            Method::WangZhao => {
                wang_zhao::wang_zhao(object_points, bearings, &Default::default()).0
            }
            Method::P3p => p3p_many::p3p_many(object_points, bearings),
            Method::Ippe => ippe::ippe(object_points, bearings),
        }
    }

    /// Run the solver with its options and the quantities it reports beside its poses (which path it took,
    /// iterations, ...); methods without such a report give an empty list.
    pub fn solve_reporting(
        self,
        object_points: &[Vector3<f64>],
        bearings: &[Vector3<f64>],
        options: &SolveOptions,
    ) -> (Vec<Pose>, Stats) {
        match self {
            Method::Auto => {
                let starts = auto_starts(object_points, bearings, options);
                let count = starts.len();
                (starts, vec![("starts", Stat::Count(count))])
            }
            Method::Oi => oi::solve_reporting(object_points, bearings),
            Method::Rpp => rpp::solve_reporting(object_points, bearings),
            Method::Posit => posit::solve_reporting(object_points, bearings),
            Method::WangZhao => {
                let (poses, report) =
                    wang_zhao::wang_zhao(object_points, bearings, &options.wang_zhao);
                (poses, report.stats())
            }
            _ => (self.solve(object_points, bearings), Vec::new()),
        }
    }
}

/// SQPnP's minima, and on exactly three points also every P3P pose: three points have up to four exact poses,
/// and SQPnP's search over the rotations can miss one of them.
fn sqpnp_all(object_points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    let mut poses = sqpnp::sqpnp(object_points, bearings);
    if let ([a, b, c], [u, v, w]) = (object_points, bearings) {
        let unit = [u.normalize(), v.normalize(), w.normalize()];
        poses.extend(p3p::p3p(&[*a, *b, *c], &unit).iter().copied());
    }
    poses
}
