//! The central PnP methods by name: what each needs and how it is run on a normalized problem.

use super::full::auto_starts;
use super::SolveOptions;
use crate::error::{Error, Result};
use crate::pnp::{ansar, dlt, epnp, ippe, oi, p3p, posit, rpp, sqpnp, wang_zhao};
use crate::pose::Pose;
use crate::report::{Stat, Stats};
use nalgebra::Vector3;

/// A central PnP method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Every applicable solver's candidates, each refined, the lowest cost kept (4+ points).
    Auto,
    /// The normalized direct linear transform ([`dlt`]): 6+ non-coplanar or 4+ coplanar points.
    Dlt,
    /// EPnP ([`epnp`]): 4+ points, coplanar or not.
    Epnp,
    /// Orthogonal iteration of Lu, Hager & Mjolsness ([`oi`]) from its weak-perspective start: 4+ points.
    Oi,
    /// Robust pose from a planar target of Schweighofer & Pinz ([`rpp`]): both local minima, 4+ coplanar points.
    Rpp,
    /// POSIT ([`posit`]): DeMenthon & Davis for non-coplanar points, Oberkampf et al. (both branches) for
    /// coplanar points; 4+ points.
    Posit,
    /// Ansar & Daniilidis' linear method ([`ansar`]): 4+ points, coplanar or not.
    Ansar,
    /// SQPnP ([`sqpnp`]): globally optimal on the object-space error, 3+ points, coplanar or not.
    Sqpnp,
    /// Wang & Zhao's stable pose method ([`wang_zhao`]): 4+ points, coplanar or not.
    WangZhao,
    /// Lambda Twist P3P ([`p3p`]): every solution of 3 points; with more, the solutions of well-spread triples
    /// ranked over all points.
    P3p,
    /// IPPE ([`ippe`]): 4+ coplanar points, both poses of the planar ambiguity.
    Ippe,
}

impl Method {
    /// Every method, in the order they are documented.
    pub const ALL: &'static [Method] = &[
        Method::Auto,
        Method::Dlt,
        Method::Epnp,
        Method::Oi,
        Method::Rpp,
        Method::Posit,
        Method::Ansar,
        Method::Sqpnp,
        Method::WangZhao,
        Method::P3p,
        Method::Ippe,
    ];

    /// The name the API and the Python bindings use.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Dlt => "dlt",
            Method::Epnp => "epnp",
            Method::Oi => "oi",
            Method::Rpp => "rpp",
            Method::Posit => "posit",
            Method::Ansar => "ansar",
            Method::Sqpnp => "sqpnp",
            Method::WangZhao => "wang-zhao",
            Method::P3p => "p3p",
            Method::Ippe => "ippe",
        }
    }

    /// The method of a name (case-insensitive).
    pub fn from_name(name: &str) -> Result<Method> {
        let wanted = name.trim().to_ascii_lowercase();
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.name() == wanted)
            .ok_or_else(|| Error::UnknownName {
                what: "PnP method",
                name: name.to_string(),
                choices: Method::ALL.iter().map(|m| m.name()).collect(),
            })
    }

    /// The fewest points the method accepts for a scene that is coplanar or not.
    pub fn min_points(self, coplanar: bool) -> usize {
        match (self, coplanar) {
            (Method::Dlt, false) => 6,
            (Method::Dlt, true)
            | (Method::Epnp, _)
            | (Method::Auto, _)
            | (Method::Oi, _)
            | (Method::Rpp, _)
            | (Method::Posit, _)
            | (Method::Ansar, _)
            | (Method::WangZhao, _)
            | (Method::Ippe, _) => 4,
            (Method::Sqpnp, _) | (Method::P3p, _) => 3,
        }
    }

    /// Whether the method applies to coplanar (`true`) or non-coplanar (`false`) object points.
    pub fn supports(self, coplanar: bool) -> bool {
        match self {
            Method::Rpp | Method::Ippe => coplanar,
            _ => true,
        }
    }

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
            Method::Sqpnp => sqpnp::sqpnp(object_points, bearings),
            Method::WangZhao => {
                wang_zhao::wang_zhao(object_points, bearings, &Default::default()).0
            }
            Method::P3p => p3p::p3p_many(object_points, bearings),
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

    /// Whether the method needs bearings in front of the image plane (`z > 0`), i.e. works on normalized image
    /// coordinates; points with other bearings are left out of its linear system.
    pub(crate) fn needs_positive_z(self) -> bool {
        matches!(self, Method::Epnp | Method::Auto | Method::Posit)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for &m in Method::ALL {
            assert_eq!(Method::from_name(m.name()).unwrap(), m);
            assert_eq!(Method::from_name(&m.name().to_uppercase()).unwrap(), m);
        }
        let err = Method::from_name("p4pf").unwrap_err();
        assert!(err.to_string().contains("dlt, epnp"), "{err}");
    }
}
