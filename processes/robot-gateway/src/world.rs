//! The world a simulation runs: the paper's linear world or the differential-drive one.

use crate::diff_world::{DiffDriveConfig, DiffWorld};
use crate::linear_world::Outcome;
use crate::{LinearWorld, Placement, WorldConfig};
use serde::{Deserialize, Serialize};
use tct_interfaces::{MotorCommand, SensorReading};

/// Which world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum WorldKind {
    /// The paper's simulation: a 1-DOF robot on a 100 cm line (Fig. 4).
    #[default]
    Linear,
    /// The Tabrizbot's two-wheeled body in 2-D (Table IV); the tuned regimes learn there at a
    /// constant rate of 1/4 and reward approach (0.05 per cm)
    DiffDrive,
}

impl WorldKind {
    /// Name.
    pub fn name(self) -> &'static str {
        match self {
            WorldKind::Linear => "linear",
            WorldKind::DiffDrive => "diff-drive",
        }
    }
}

/// One of the worlds.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum World {
    /// Linear.
    Linear(LinearWorld),
    /// Differential drive.
    Diff(DiffWorld),
}

impl World {
    /// A world of `kind` seeded from `seed`; `training` lets the diff-drive world replace lost
    /// targets.
    pub fn new(kind: WorldKind, linear: WorldConfig, diff: DiffDriveConfig, seed: u64, training: bool) -> World {
        match kind {
            WorldKind::Linear => World::Linear(LinearWorld::new(linear, seed)),
            WorldKind::DiffDrive => World::Diff(DiffWorld::new(diff, seed, training)),
        }
    }

    /// Places robot and target (the diff-drive world puts the target at the placement's
    /// distance on its side).
    pub fn place(&mut self, p: Placement) {
        match self {
            World::Linear(w) => w.place(p),
            World::Diff(w) => w.place(p),
        }
    }

    /// The sensors now.
    pub fn sense(&self) -> SensorReading {
        match self {
            World::Linear(w) => w.sense(),
            World::Diff(w) => w.sense(),
        }
    }

    /// One cycle of motion.
    pub fn advance(&mut self, cmd: MotorCommand) -> Outcome {
        match self {
            World::Linear(w) => w.advance(cmd),
            World::Diff(w) => w.advance(cmd),
        }
    }

    /// Robot and target position (x for the diff-drive world).
    pub fn placement(&self) -> Placement {
        match self {
            World::Linear(w) => w.placement(),
            World::Diff(w) => {
                let (x, _, _, tx, _) = w.pose();
                Placement { robot_cm: x, target_cm: tx }
            }
        }
    }
}
