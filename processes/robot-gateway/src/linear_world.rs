//! The linear world: a 1-DOF robot and a target on a track (paper Fig. 4).
//!
//! The robot carries a distance sensor on each side. Placement draws the target's side first
//! (right or left with equal probability, so both sensors are trained equally often), then the
//! robot's position uniformly among the positions that leave room on that side, then the target
//! uniformly in that room. The robot moves with the commanded velocity and stops at the ends.
//! A catch is [`tct_interfaces::caught`], the contract's catch test, so world and reward agree.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use tct_interfaces::{CYCLE_S, MotorCommand, SensorReading, Side, caught};

/// Parameters of the linear world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldConfig {
    /// Track length, cm.
    pub track_cm: f32,
    /// Sensor range, cm.
    pub sensor_range_cm: f32,
    /// Smallest initial robot-target distance, cm.
    pub min_distance_cm: f32,
    /// Catch radius, cm.
    pub catch_radius_cm: f32,
}

impl WorldConfig {
    /// The paper's simulation: 100 cm track, 100 cm sensors, δ = 0.7 cm.
    pub const PAPER: WorldConfig =
        WorldConfig { track_cm: 100.0, sensor_range_cm: 100.0, min_distance_cm: 2.0, catch_radius_cm: 0.7 };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        use tct_interfaces::ranges::{above, above_other};
        above("[world] catch_radius_cm", self.catch_radius_cm, 0.0)?;
        above_other("[world] min_distance_cm", self.min_distance_cm, "catch_radius_cm", self.catch_radius_cm)?;
        above_other("[world] track_cm", self.track_cm, "twice min_distance_cm", 2.0 * self.min_distance_cm)?;
        above("[world] sensor_range_cm", self.sensor_range_cm, 0.0)
    }
}

/// Where robot and target start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Robot position, cm from the left end.
    pub robot_cm: f32,
    /// Target position, cm from the left end.
    pub target_cm: f32,
}

impl Placement {
    /// A random placement (side first, so left and right detections are equally likely).
    pub fn random(cfg: &WorldConfig, rng: &mut impl Rng) -> Placement {
        let side = if rng.random::<bool>() { Side::Right } else { Side::Left };
        let gap = cfg.min_distance_cm;
        let robot = rng.random_range(0.0..cfg.track_cm - gap);
        let target = rng.random_range(robot + gap..=cfg.track_cm);
        match side {
            Side::Right => Placement { robot_cm: robot, target_cm: target },
            // Mirror image: target on the left.
            Side::Left => Placement { robot_cm: cfg.track_cm - robot, target_cm: cfg.track_cm - target },
        }
    }

    /// A target for a robot already at `robot_cm`: a side with equal probability (the other one
    /// if there is no room), then uniformly in the room on that side.
    pub fn respawn(cfg: &WorldConfig, robot_cm: f32, rng: &mut impl Rng) -> Placement {
        let gap = cfg.min_distance_cm;
        let room_r = cfg.track_cm - robot_cm - gap;
        let room_l = robot_cm - gap;
        let mut side = if rng.random::<bool>() { Side::Right } else { Side::Left };
        if side == Side::Right && room_r <= 0.0 {
            side = Side::Left;
        } else if side == Side::Left && room_l <= 0.0 {
            side = Side::Right;
        }
        let target = match side {
            Side::Right => rng.random_range(robot_cm + gap..=cfg.track_cm),
            Side::Left => rng.random_range(0.0..=robot_cm - gap),
        };
        Placement { robot_cm, target_cm: target }
    }

    /// Which side the target is on.
    pub fn side(&self) -> Side {
        if self.target_cm >= self.robot_cm { Side::Right } else { Side::Left }
    }
}

/// What one cycle of the world produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// `Some(age in cycles)` when the target was caught this cycle.
    pub caught_after_cycles: Option<u32>,
}

/// The linear world.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LinearWorld {
    cfg: WorldConfig,
    robot_cm: f32,
    target_cm: f32,
    age_cycles: u32,
    rng: Xoshiro256PlusPlus,
}

impl LinearWorld {
    /// A world placed at random from `seed`.
    pub fn new(cfg: WorldConfig, seed: u64) -> LinearWorld {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let p = Placement::random(&cfg, &mut rng);
        LinearWorld { cfg, robot_cm: p.robot_cm, target_cm: p.target_cm, age_cycles: 0, rng }
    }

    /// Puts robot and target at `p`; the target's age restarts.
    pub fn place(&mut self, p: Placement) {
        self.robot_cm = p.robot_cm.clamp(0.0, self.cfg.track_cm);
        self.target_cm = p.target_cm.clamp(0.0, self.cfg.track_cm);
        self.age_cycles = 0;
    }

    /// The configuration.
    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    /// Robot and target now.
    pub fn placement(&self) -> Placement {
        Placement { robot_cm: self.robot_cm, target_cm: self.target_cm }
    }

    /// Cycles since the target appeared.
    pub fn target_age_cycles(&self) -> u32 {
        self.age_cycles
    }

    /// What the two sensors read now.
    pub fn sense(&self) -> SensorReading {
        let d = self.target_cm - self.robot_cm;
        let in_range = |x: f32| (x <= self.cfg.sensor_range_cm).then_some(x);
        if d > 0.0 {
            SensorReading { right_cm: in_range(d), left_cm: None }
        } else if d < 0.0 {
            SensorReading { right_cm: None, left_cm: in_range(-d) }
        } else {
            SensorReading { right_cm: Some(0.0), left_cm: Some(0.0) }
        }
    }

    /// Moves the robot for one cycle. On a catch the outcome carries the target's age and a new
    /// target appears.
    pub fn advance(&mut self, cmd: MotorCommand) -> Outcome {
        let before = self.robot_cm;
        let v = if cmd.velocity_cm_s.is_finite() { cmd.velocity_cm_s } else { 0.0 };
        self.robot_cm = (before + v * CYCLE_S as f32).clamp(0.0, self.cfg.track_cm);
        self.age_cycles = self.age_cycles.saturating_add(1);
        if caught(before, self.robot_cm, self.target_cm, self.cfg.catch_radius_cm) {
            let age = self.age_cycles;
            let p = Placement::respawn(&self.cfg, self.robot_cm, &mut self.rng);
            self.target_cm = p.target_cm;
            self.age_cycles = 0;
            Outcome { caught_after_cycles: Some(age) }
        } else {
            Outcome { caught_after_cycles: None }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placements_are_on_the_track_apart_and_balanced() {
        let cfg = WorldConfig::PAPER;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut right = 0;
        let n = 10_000;
        for _ in 0..n {
            let p = Placement::random(&cfg, &mut rng);
            assert!((0.0..=100.0).contains(&p.robot_cm) && (0.0..=100.0).contains(&p.target_cm));
            assert!((p.robot_cm - p.target_cm).abs() >= cfg.min_distance_cm - 1e-4);
            right += usize::from(p.side() == Side::Right);
        }
        assert!((n / 2 - 200..n / 2 + 200).contains(&right), "{right} of {n} on the right");
    }

    #[test]
    fn sensors_see_the_target_on_its_side_only_within_range() {
        let mut w = LinearWorld::new(WorldConfig { sensor_range_cm: 30.0, ..WorldConfig::PAPER }, 1);
        w.place(Placement { robot_cm: 20.0, target_cm: 45.0 });
        assert_eq!(w.sense(), SensorReading { right_cm: Some(25.0), left_cm: None });
        w.place(Placement { robot_cm: 60.0, target_cm: 45.0 });
        assert_eq!(w.sense(), SensorReading { right_cm: None, left_cm: Some(15.0) });
        w.place(Placement { robot_cm: 90.0, target_cm: 45.0 });
        assert_eq!(w.sense(), SensorReading { right_cm: None, left_cm: None }, "out of range");
    }

    #[test]
    fn robot_moves_stops_at_the_ends_and_catches() {
        let mut w = LinearWorld::new(WorldConfig::PAPER, 2);
        w.place(Placement { robot_cm: 99.9, target_cm: 10.0 });
        w.advance(MotorCommand { velocity_cm_s: 20.0, ..MotorCommand::default() });
        assert_eq!(w.placement().robot_cm, 100.0, "stops at the right end");
        w.place(Placement { robot_cm: 0.1, target_cm: 50.0 });
        w.advance(MotorCommand { velocity_cm_s: -20.0, ..MotorCommand::default() });
        assert_eq!(w.placement().robot_cm, 0.0, "stops at the left end");
        w.place(Placement { robot_cm: 50.0, target_cm: 50.2 });
        let out = w.advance(MotorCommand { velocity_cm_s: 20.0, ..MotorCommand::default() });
        assert_eq!(out.caught_after_cycles, Some(1), "passed over within the cycle");
        let p = w.placement();
        assert!((p.robot_cm - p.target_cm).abs() >= 2.0 - 1e-4, "a new target appeared away from the robot");
        assert_eq!(w.target_age_cycles(), 0);
        // 20 cm/s for one 16 ms cycle is 0.32 cm.
        w.place(Placement { robot_cm: 50.0, target_cm: 80.0 });
        w.advance(MotorCommand { velocity_cm_s: 20.0, ..MotorCommand::default() });
        assert!((w.placement().robot_cm - 50.32).abs() < 1e-4);
    }

    #[test]
    fn respawn_picks_the_side_with_room() {
        let cfg = WorldConfig::PAPER;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for _ in 0..100 {
            assert_eq!(Placement::respawn(&cfg, 100.0, &mut rng).side(), Side::Left);
            assert_eq!(Placement::respawn(&cfg, 0.0, &mut rng).side(), Side::Right);
        }
    }
}
