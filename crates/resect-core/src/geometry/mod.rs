//! Shared maths below every solver: the normalization frame, the shape of a point cloud, small symmetric
//! eigenproblems, tangent frames, the angular cost of a pose against bearings, polynomial roots, absolute
//! orientation and the small positive-definite systems of the refinement.

pub mod angular;
pub mod eigen;
pub mod frame;
pub mod poly;
pub mod rigid;
pub mod shape;
pub mod spd;
pub mod tangent;
