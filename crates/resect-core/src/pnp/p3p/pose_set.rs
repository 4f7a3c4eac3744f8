//! The fixed-capacity set of poses a P3P solve returns (no allocation).

use crate::pose::Pose;

/// The most poses a P3P problem has.
pub const MAX_P3P_SOLUTIONS: usize = 4;

/// A set of at most [`MAX_P3P_SOLUTIONS`] poses on the stack (the minimal solver's output).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSet {
    poses: [Pose; MAX_P3P_SOLUTIONS],
    len: usize,
}

impl Default for PoseSet {
    fn default() -> Self {
        Self {
            poses: [Pose::identity(); MAX_P3P_SOLUTIONS],
            len: 0,
        }
    }
}

impl PoseSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a pose; `false` (and nothing added) when the set is full.
    pub fn push(&mut self, pose: Pose) -> bool {
        if self.len == MAX_P3P_SOLUTIONS {
            return false;
        }
        self.poses[self.len] = pose;
        self.len += 1;
        true
    }

    /// The poses.
    pub fn as_slice(&self) -> &[Pose] {
        &self.poses[..self.len]
    }
}

impl std::ops::Deref for PoseSet {
    type Target = [Pose];
    fn deref(&self) -> &[Pose] {
        self.as_slice()
    }
}

impl IntoIterator for PoseSet {
    type Item = Pose;
    type IntoIter = std::iter::Take<std::array::IntoIter<Pose, MAX_P3P_SOLUTIONS>>;
    fn into_iter(self) -> Self::IntoIter {
        self.poses.into_iter().take(self.len)
    }
}

impl<'a> IntoIterator for &'a PoseSet {
    type Item = &'a Pose;
    type IntoIter = std::slice::Iter<'a, Pose>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}
