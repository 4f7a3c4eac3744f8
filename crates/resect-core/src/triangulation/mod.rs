//! Points from posed observations: forward intersection of sightings in two or more posed images with its
//! precision ([`intersect`](mod@intersect)), and the stereo of two posed generalized devices: triangulation of
//! rays and matching curves ([`stereo`]).

pub mod intersect;
pub mod stereo;
