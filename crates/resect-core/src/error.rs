//! Errors of the public entry points.
//!
//! Minimal solvers never fail (they return zero or more poses); only the public entry points validate their
//! input and return [`Error`](enum@Error). Each variant carries what was wrong as fields (the argument, the index,
//! the counts), and its message, written here once, says what was wrong and what to do about it.

use thiserror::Error;

/// The broad class of an error, mapped one to one onto the Python exceptions
/// (`InputError`, `DegenerateError`, `NoSolutionError`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Wrong shapes, non-finite values, mismatched counts, too few points, bad parameters.
    Input,
    /// Geometry that does not determine a pose (collinear points, parallel rays, ...).
    Degenerate,
    /// The method ran but found no acceptable pose.
    NoSolution,
}

/// An error of a public entry point.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// An argument that needs one entry per object point has another length.
    #[error(
        "{reference} has {expected} points but {argument} has {actual}; give one {} per {}",
        singular(argument).replace('_', " "),
        singular(reference).replace('_', " ")
    )]
    LengthMismatch {
        /// The argument whose length is wrong (`bearings`, `pixels`, `rays`, `scores`, ...).
        argument: &'static str,
        /// Its length.
        actual: usize,
        /// The argument it must match (`object_points`).
        reference: &'static str,
        /// The length of that one.
        expected: usize,
    },
    /// A value of an array argument is NaN or infinite.
    #[error("{argument}[{index}] = {} is not finite", tuple(value))]
    NotFinite {
        /// The argument (`object_points`, `pixels`, ...).
        argument: &'static str,
        /// The row that holds the value.
        index: usize,
        /// The row's values.
        value: Vec<f64>,
    },
    /// A direction (bearing) is not finite or is zero.
    #[error(
        "{argument}[{index}] = {} is not a finite non-zero direction",
        tuple(value)
    )]
    NotADirection {
        /// The argument (`bearings`).
        argument: &'static str,
        /// The row of the direction.
        index: usize,
        /// Its coordinates.
        value: Vec<f64>,
    },
    /// A scalar parameter is outside the values it may take.
    #[error("{parameter} must be {requirement}, got {value}")]
    OutOfRange {
        /// The parameter (`noise_sigma`, `confidence`, ...).
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// What it must be (`finite and > 0 (radians)`, ...).
        requirement: &'static str,
    },
    /// A name (a method, a case) that is not one of the choices.
    #[error("unknown {what} {name:?}; choose one of: {}", choices.join(", "))]
    UnknownName {
        /// What was named (`PnP method`, `generalized PnP method`, `NP3P case`).
        what: &'static str,
        /// The name given.
        name: String,
        /// The names that exist.
        choices: Vec<&'static str>,
    },
    /// Fewer correspondences than the method needs.
    #[error("{method} needs at least {required} points, got {actual}; add correspondences or choose another method")]
    TooFewPoints {
        /// The method that was asked for.
        method: &'static str,
        /// How many points it needs.
        required: usize,
        /// How many were given.
        actual: usize,
    },
    /// A method that takes an exact number of correspondences got another number.
    #[error("{method} solves exactly {required} correspondences, got {actual}; {hint}")]
    WrongCount {
        /// The method.
        method: &'static str,
        /// The number it solves.
        required: usize,
        /// The number given.
        actual: usize,
        /// What to use instead.
        hint: &'static str,
    },
    /// Enough rows but too few distinct object point positions (repeated points are data, but a pose needs
    /// `required` distinct ones).
    #[error(
        "{method} needs at least {required} distinct object points and these {total} rows hold {distinct} \
         distinct positions (repeated points count once toward the minimum)"
    )]
    TooFewDistinctPoints {
        /// The method.
        method: &'static str,
        /// The number of distinct positions it needs.
        required: usize,
        /// The number of distinct positions given.
        distinct: usize,
        /// The number of rows given.
        total: usize,
    },
    /// A method works on coplanar (or on non-coplanar) object points only and was given the other kind.
    #[error(
        "{method} works on {} object points only and these are {}; use method \"auto\" or another method for {} points",
        scene_kind(!coplanar), scene_kind(*coplanar), scene_kind(*coplanar)
    )]
    WrongSceneKind {
        /// The method.
        method: &'static str,
        /// Whether the points given are coplanar.
        coplanar: bool,
    },
    /// A method on normalized image coordinates got too few bearings in front of the image plane.
    #[error(
        "{method} works on normalized image coordinates and needs at least {required} bearings with z > 0, got \
         {in_front}; bearings {} have z <= 0 (use dlt for such wide fields of view)",
        list(behind)
    )]
    BehindImagePlane {
        /// The method.
        method: &'static str,
        /// How many bearings with z > 0 it needs.
        required: usize,
        /// How many there are.
        in_front: usize,
        /// The indices of the others.
        behind: Vec<usize>,
    },
    /// The object points lie on one line (or coincide).
    #[error("{}", configuration.message())]
    DegenerateConfiguration {
        /// Which configuration.
        configuration: Configuration,
    },
    /// Fewer features than a pose from points and lines needs.
    #[error(
        "{method} needs at least {required} features, points and lines together (a pose needs 3: 3 points, 2 \
         points and a line, a point and 2 lines, or 3 lines), got {points} points and {lines} lines; add \
         correspondences"
    )]
    TooFewFeatures {
        /// The method.
        method: &'static str,
        /// How many features it needs.
        required: usize,
        /// How many points were given.
        points: usize,
        /// How many lines were given.
        lines: usize,
    },
    /// A line whose two points coincide: two world points, or the two image points of a segment.
    #[error(
        "{argument}[{index}] has two coincident points; a line needs two distinct points (a segment of non-zero \
         length in the image)"
    )]
    ZeroLengthLine {
        /// The argument (`line_points`, `line_pixels`, `line_bearings`).
        argument: &'static str,
        /// The line.
        index: usize,
    },
    /// The method found no pose.
    #[error("{method} found no pose for these {count} {what}; check the correspondences or try another method")]
    NoPoseFound {
        /// The method.
        method: &'static str,
        /// How many correspondences it had.
        count: usize,
        /// What they are called (`points`, `correspondences`).
        what: &'static str,
    },
    /// Any other malformed input: the message names the argument and what was expected.
    #[error("{0}")]
    InvalidInput(String),
    /// Any other geometry that does not determine the result.
    #[error("{0}")]
    Degenerate(String),
    /// Any other failure to find an acceptable result.
    #[error("{0}")]
    NoSolution(String),
}

/// A configuration of the input that determines no pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Configuration {
    /// The object points coincide.
    CoincidentPoints,
    /// The object points lie on one line: the rotation about it is undetermined.
    CollinearPoints,
    /// The object points of a generalized problem lie on one line (Chen & Chang's colinear singular case).
    CollinearGeneralized,
    /// Every ray is parallel (Chen & Chang's orthographic singular case).
    ParallelRays,
    /// Every ray leaves one point, with the world's scale unknown: the scale is undetermined.
    CentralRays,
    /// Lines without points, all parallel: the translation along them is undetermined.
    ParallelLines,
    /// Lines through one point, and every point at it: the distance to that point is undetermined.
    ConcurrentLines,
}

impl Configuration {
    /// The message of [`Error::DegenerateConfiguration`].
    pub fn message(self) -> &'static str {
        match self {
            Configuration::CoincidentPoints => {
                "object points coincide; a pose needs at least 3 distinct points"
            }
            Configuration::CollinearPoints => {
                "object points are collinear; a pose needs at least 3 non-collinear points (the rotation about their \
                 line is undetermined)"
            }
            Configuration::CollinearGeneralized => {
                "object points are collinear (the colinear singular case of Chen & Chang, Section 3.1): the rotation \
                 about their line is undetermined; add a point off the line"
            }
            Configuration::ParallelRays => {
                "all rays are parallel (the orthographic singular case of Chen & Chang, Section 3.2 Case 5): the \
                 translation along the rays is undetermined; a generalized pose needs rays in two directions at least"
            }
            Configuration::CentralRays => {
                "every ray leaves the same point: with the world's scale unknown, the scale is undetermined (a central \
                 camera sees a scaled world alike); an unknown scale needs rays from two origins at least"
            }
            Configuration::ParallelLines => {
                "the lines are all parallel and there are no points: the translation along the lines is \
                 undetermined; add a point or a line of another direction"
            }
            Configuration::ConcurrentLines => {
                "the lines all pass through one point (and every point is at it): the camera's distance to that \
                 point is undetermined; add a point or a line elsewhere"
            }
        }
    }

    /// The configuration's stable snake_case name (the `configuration` field of [`Error::fields`], the
    /// `configuration` attribute of Python's `DegenerateError`).
    pub fn name(self) -> &'static str {
        match self {
            Configuration::CoincidentPoints => "coincident_points",
            Configuration::CollinearPoints => "collinear_points",
            Configuration::CollinearGeneralized => "collinear_generalized",
            Configuration::ParallelRays => "parallel_rays",
            Configuration::CentralRays => "central_rays",
            Configuration::ParallelLines => "parallel_lines",
            Configuration::ConcurrentLines => "concurrent_lines",
        }
    }
}

/// `(a, b, c)` of a row of values.
fn tuple(values: &[f64]) -> String {
    let parts: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    format!("({})", parts.join(", "))
}

/// `0, 1, 2` of indices.
fn list(indices: &[usize]) -> String {
    let parts: Vec<String> = indices.iter().map(|i| i.to_string()).collect();
    parts.join(", ")
}

/// The name of one entry of an argument: `bearing` of `bearings`, `object_point` of `object_points`.
fn singular(argument: &str) -> &str {
    argument.strip_suffix('s').unwrap_or(argument)
}

fn scene_kind(coplanar: bool) -> &'static str {
    if coplanar {
        "coplanar"
    } else {
        "non-coplanar"
    }
}

/// The value of one field of an [`Error`] (see [`Error::fields`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldValue<'a> {
    /// A name: an argument, a method, a configuration, ...
    Str(&'a str),
    /// A count or an index.
    Int(usize),
    /// A scalar value.
    Float(f64),
    /// A yes or no (`coplanar`).
    Bool(bool),
    /// A row of values (a point, a direction).
    Floats(&'a [f64]),
    /// Indices.
    Ints(&'a [usize]),
    /// Names (the choices of an unknown name).
    Strs(&'a [&'static str]),
}

impl Error {
    /// The stable snake_case name of the variant: `length_mismatch`, `not_finite`, `not_a_direction`,
    /// `out_of_range`, `unknown_name`, `too_few_points`, `wrong_count`, `too_few_distinct_points`, `wrong_scene_kind`,
    /// `behind_image_plane`, `degenerate_configuration`, `too_few_features`, `zero_length_line`, `no_pose_found`, and `invalid_input`, `degenerate`,
    /// `no_solution` for the errors known by their message only (Python's `reason` attribute).
    pub fn reason(&self) -> &'static str {
        match self {
            Error::LengthMismatch { .. } => "length_mismatch",
            Error::NotFinite { .. } => "not_finite",
            Error::NotADirection { .. } => "not_a_direction",
            Error::OutOfRange { .. } => "out_of_range",
            Error::UnknownName { .. } => "unknown_name",
            Error::TooFewPoints { .. } => "too_few_points",
            Error::WrongCount { .. } => "wrong_count",
            Error::TooFewDistinctPoints { .. } => "too_few_distinct_points",
            Error::WrongSceneKind { .. } => "wrong_scene_kind",
            Error::BehindImagePlane { .. } => "behind_image_plane",
            Error::DegenerateConfiguration { .. } => "degenerate_configuration",
            Error::TooFewFeatures { .. } => "too_few_features",
            Error::ZeroLengthLine { .. } => "zero_length_line",
            Error::NoPoseFound { .. } => "no_pose_found",
            Error::InvalidInput(_) => "invalid_input",
            Error::Degenerate(_) => "degenerate",
            Error::NoSolution(_) => "no_solution",
        }
    }

    /// The variant's fields as (name, value) pairs, in the order they are declared (the configuration of
    /// [`Error::DegenerateConfiguration`] by its [`Configuration::name`]); none for the errors known by their
    /// message only. The Python binding sets them as the exception's attributes.
    pub fn fields(&self) -> Vec<(&'static str, FieldValue<'_>)> {
        use FieldValue::{Bool, Float, Floats, Int, Ints, Str, Strs};
        match self {
            Error::LengthMismatch {
                argument,
                actual,
                reference,
                expected,
            } => vec![
                ("argument", Str(argument)),
                ("actual", Int(*actual)),
                ("reference", Str(reference)),
                ("expected", Int(*expected)),
            ],
            Error::NotFinite {
                argument,
                index,
                value,
            }
            | Error::NotADirection {
                argument,
                index,
                value,
            } => vec![
                ("argument", Str(argument)),
                ("index", Int(*index)),
                ("value", Floats(value)),
            ],
            Error::OutOfRange {
                parameter,
                value,
                requirement,
            } => vec![
                ("parameter", Str(parameter)),
                ("value", Float(*value)),
                ("requirement", Str(requirement)),
            ],
            Error::UnknownName {
                what,
                name,
                choices,
            } => vec![
                ("what", Str(what)),
                ("name", Str(name)),
                ("choices", Strs(choices)),
            ],
            Error::TooFewPoints {
                method,
                required,
                actual,
            } => vec![
                ("method", Str(method)),
                ("required", Int(*required)),
                ("actual", Int(*actual)),
            ],
            Error::WrongCount {
                method,
                required,
                actual,
                hint,
            } => vec![
                ("method", Str(method)),
                ("required", Int(*required)),
                ("actual", Int(*actual)),
                ("hint", Str(hint)),
            ],
            Error::TooFewDistinctPoints {
                method,
                required,
                distinct,
                total,
            } => vec![
                ("method", Str(method)),
                ("required", Int(*required)),
                ("distinct", Int(*distinct)),
                ("total", Int(*total)),
            ],
            Error::WrongSceneKind { method, coplanar } => {
                vec![("method", Str(method)), ("coplanar", Bool(*coplanar))]
            }
            Error::BehindImagePlane {
                method,
                required,
                in_front,
                behind,
            } => vec![
                ("method", Str(method)),
                ("required", Int(*required)),
                ("in_front", Int(*in_front)),
                ("behind", Ints(behind)),
            ],
            Error::DegenerateConfiguration { configuration } => {
                vec![("configuration", Str(configuration.name()))]
            }
            Error::TooFewFeatures {
                method,
                required,
                points,
                lines,
            } => vec![
                ("method", Str(method)),
                ("required", Int(*required)),
                ("points", Int(*points)),
                ("lines", Int(*lines)),
            ],
            Error::ZeroLengthLine { argument, index } => {
                vec![("argument", Str(argument)), ("index", Int(*index))]
            }
            Error::NoPoseFound {
                method,
                count,
                what,
            } => vec![
                ("method", Str(method)),
                ("count", Int(*count)),
                ("what", Str(what)),
            ],
            Error::InvalidInput(_) | Error::Degenerate(_) | Error::NoSolution(_) => Vec::new(),
        }
    }

    /// The class of this error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::DegenerateConfiguration { .. }
            | Error::TooFewDistinctPoints { .. }
            | Error::WrongSceneKind { .. }
            | Error::Degenerate(_) => ErrorKind::Degenerate,
            Error::NoPoseFound { .. } | Error::NoSolution(_) => ErrorKind::NoSolution,
            _ => ErrorKind::Input,
        }
    }

    /// The argument at fault, where the error names one.
    pub fn argument(&self) -> Option<&'static str> {
        match self {
            Error::LengthMismatch { argument, .. }
            | Error::NotFinite { argument, .. }
            | Error::NotADirection { argument, .. }
            | Error::ZeroLengthLine { argument, .. } => Some(argument),
            Error::OutOfRange { parameter, .. } => Some(parameter),
            Error::TooFewDistinctPoints { .. } => Some("object_points"),
            _ => None,
        }
    }

    /// The same error with its argument (or parameter) renamed (`from` to `to`): an entry point that passes its
    /// caller's argument on under another name (pixels for image_points, noise_sigma for sigma_rad) reports the
    /// caller's name.
    pub fn renamed(mut self, from: &str, to: &'static str) -> Self {
        match &mut self {
            Error::LengthMismatch { argument, .. }
            | Error::NotFinite { argument, .. }
            | Error::NotADirection { argument, .. }
            | Error::ZeroLengthLine { argument, .. }
            | Error::OutOfRange {
                parameter: argument,
                ..
            } if *argument == from => *argument = to,
            _ => {}
        }
        self
    }
}

/// Result of a public entry point.
pub type Result<T> = std::result::Result<T, Error>;

/// The error for a row of `argument` holding a NaN or an infinity (its first such row).
pub fn not_finite<const D: usize>(
    argument: &'static str,
    rows: &[nalgebra::SVector<f64, D>],
) -> Option<Error> {
    let index = rows.iter().position(|p| !p.iter().all(|v| v.is_finite()))?;
    Some(Error::NotFinite {
        argument,
        index,
        value: rows[index].iter().copied().collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_argument_and_the_counts() {
        let e = Error::LengthMismatch {
            argument: "bearings",
            actual: 3,
            reference: "object_points",
            expected: 4,
        };
        assert_eq!(
            e.to_string(),
            "object_points has 4 points but bearings has 3; give one bearing per object point"
        );
        assert_eq!(e.argument(), Some("bearings"));
        let e = e.renamed("bearings", "image_points");
        assert!(e.to_string().contains("image_points has 3"));
        let e = not_finite(
            "object_points",
            &[nalgebra::Vector3::new(1.0, f64::NAN, 2.0)],
        )
        .unwrap();
        assert_eq!(
            e.to_string(),
            "object_points[0] = (1, NaN, 2) is not finite"
        );
        assert_eq!(e.kind(), ErrorKind::Input);
        let e = Error::WrongSceneKind {
            method: "rpp",
            coplanar: false,
        };
        assert!(e
            .to_string()
            .starts_with("rpp works on coplanar object points only and these are non-coplanar"));
        assert_eq!(e.kind(), ErrorKind::Degenerate);
    }
}
