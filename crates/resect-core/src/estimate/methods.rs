//! The methods by name and what each needs: the central [`Method`] and the generalized [`GpnpMethod`] (their
//! names, their fewest points, the scenes they accept). The input checks read them; how each is run is in
//! [`super::central::method`] and [`super::generalized`].

use crate::error::{Error, Result};

/// A central PnP method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Every applicable solver's candidates, each refined, the lowest cost kept (4+ points).
    Auto,
    /// The normalized direct linear transform ([`dlt`](crate::pnp::dlt)): 6+ non-coplanar or 4+ coplanar points.
    Dlt,
    /// EPnP ([`epnp`](crate::pnp::epnp)): 4+ points, coplanar or not.
    Epnp,
    /// Orthogonal iteration of Lu, Hager & Mjolsness ([`oi`](crate::pnp::oi)) from its weak-perspective start: 4+ points.
    Oi,
    /// Robust pose from a planar target of Schweighofer & Pinz ([`rpp`](crate::pnp::rpp)): both local minima, 4+ coplanar points.
    Rpp,
    /// POSIT ([`posit`](crate::pnp::posit)): DeMenthon & Davis for non-coplanar points, Oberkampf et al. (both branches) for
    /// coplanar points; 4+ points.
    Posit,
    /// Ansar & Daniilidis' linear method ([`ansar`](crate::pnp::ansar)): 4+ points, coplanar or not.
    Ansar,
    /// SQPnP ([`sqpnp`](crate::pnp::sqpnp)): globally optimal on the object-space error, 3+ points, coplanar or not.
    Sqpnp,
    /// Wang & Zhao's stable pose method ([`wang_zhao`](crate::pnp::wang_zhao)): 4+ points, coplanar or not.
    WangZhao,
    /// Lambda Twist P3P ([`p3p`](crate::pnp::p3p)): every solution of 3 points; with more, the solutions of well-spread triples
    /// ranked over all points.
    P3p,
    /// IPPE ([`ippe`](crate::pnp::ippe)): 4+ coplanar points, both poses of the planar ambiguity.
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
            .ok_or_else(|| Error::UnknownName {
                what: "generalized PnP method",
                name: name.to_string(),
                choices: GpnpMethod::ALL.iter().map(|m| m.name()).collect(),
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
