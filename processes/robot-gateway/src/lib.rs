//! Robot gateway: the worlds a brain can drive. For now the linear 1-DOF world of the paper's
//! simulation (Fig. 4).
//!
//! # Layout
//! - [`linear_world`]: robot and target on a 100 cm line.

#![warn(missing_docs)]

pub mod linear_world;

pub use linear_world::{LinearWorld, Placement, WorldConfig};
