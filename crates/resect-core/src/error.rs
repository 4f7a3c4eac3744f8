//! Errors of the public entry points.
//!
//! Minimal solvers never fail (they return zero or more poses); only the public entry points validate their
//! input and return [`Error`](enum@Error). Every message says what was wrong and what to do about it.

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
    /// The input is malformed: the message names the argument and what was expected.
    #[error("{0}")]
    InvalidInput(String),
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
    /// The geometry does not determine a pose.
    #[error("{0}")]
    Degenerate(String),
    /// No acceptable pose was found.
    #[error("{0}")]
    NoSolution(String),
}

impl Error {
    /// The class of this error.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::InvalidInput(_) | Error::TooFewPoints { .. } => ErrorKind::Input,
            Error::Degenerate(_) => ErrorKind::Degenerate,
            Error::NoSolution(_) => ErrorKind::NoSolution,
        }
    }
}

/// Result of a public entry point.
pub type Result<T> = std::result::Result<T, Error>;
