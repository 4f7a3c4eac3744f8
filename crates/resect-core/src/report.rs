//! What a method reports beside its poses (iterations, the path it took, ...; Python: `pose.stats`).

/// A quantity a method reports beside its poses (Python: `pose.stats`).
#[derive(Debug, Clone, PartialEq)]
pub enum Stat {
    /// A count (iterations, restarts, ...).
    Count(usize),
    /// A real value (an objective, a threshold, ...).
    Value(f64),
    /// A label (the path a method took, ...).
    Text(String),
}

/// Named quantities a method reports.
pub type Stats = Vec<(&'static str, Stat)>;
