//! The differential-drive world: the Tabrizbot's body (Table IV: two wheels 15 cm apart, two
//! ultrasonic sensors looking to its right and left, 80 cm range) on an open plane with one
//! target. PY_R drives the right wheel and PY_L the left one (SPEC section 2), so turning
//! towards a target on the right takes the left wheel faster: the crossed pathways
//! (TCR_R→PY_L, TCR_L→PY_R) have to win.
//!
//! A target appears on the right or the left with equal probability, at a random distance within
//! the sensor range and a random bearing on that side. It is caught when the robot's centre
//! passes within the catch radius of it during a cycle; a new one then appears around the robot.
//! A target the robot has not sensed for `lost_after_s` is replaced (training only), so a robot
//! that wandered off keeps meeting targets.

use crate::Placement;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use tct_interfaces::{CYCLE_S, MotorCommand, SensorReading};

/// Parameters of the differential-drive world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiffDriveConfig {
    /// Distance between the wheels, cm (Table IV: 15).
    pub wheel_base_cm: f32,
    /// Ultrasonic range, cm (Table IV: 80).
    pub sensor_range_cm: f32,
    /// The robot catches a target whose centre comes this close to its own, cm.
    pub catch_radius_cm: f32,
    /// Nearest a new target appears, cm.
    pub min_distance_cm: f32,
    /// Farthest a new target appears, cm (at most the sensor range).
    #[serde(default = "default_max_distance")]
    pub max_distance_cm: f32,
    /// A target not sensed for this long is replaced during training, s (0: never).
    pub lost_after_s: f32,
}

impl DiffDriveConfig {
    /// The Tabrizbot: Table IV's wheel base and sensor range; a target within 10 cm of the
    /// centre touches its 15 cm wide body (with 5 cm: 5 catches in 3000 s of training against 13
    /// with 10 cm, seed 1).
    pub const TABRIZBOT: DiffDriveConfig = DiffDriveConfig {
        wheel_base_cm: 15.0,
        sensor_range_cm: 80.0,
        catch_radius_cm: 10.0,
        min_distance_cm: 15.0,
        max_distance_cm: 43.0,
        lost_after_s: 10.0,
    };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        use tct_interfaces::ranges::{above, above_other, at_least};
        above("[diff_drive] wheel_base_cm", self.wheel_base_cm, 0.0)?;
        above("[diff_drive] catch_radius_cm", self.catch_radius_cm, 0.0)?;
        above_other("[diff_drive] min_distance_cm", self.min_distance_cm, "catch_radius_cm", self.catch_radius_cm)?;
        above_other("[diff_drive] max_distance_cm", self.max_distance_cm, "min_distance_cm", self.min_distance_cm)?;
        above_other("[diff_drive] sensor_range_cm", self.sensor_range_cm, "min_distance_cm", self.min_distance_cm)?;
        at_least("[diff_drive] lost_after_s", self.lost_after_s, 0.0)
    }
}

fn default_max_distance() -> f32 {
    DiffDriveConfig::TABRIZBOT.max_distance_cm
}

impl Default for DiffDriveConfig {
    fn default() -> Self {
        DiffDriveConfig::TABRIZBOT
    }
}

/// The differential-drive world.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DiffWorld {
    cfg: DiffDriveConfig,
    x: f32,
    y: f32,
    heading: f32,
    tx: f32,
    ty: f32,
    age_cycles: u32,
    unseen_cycles: u32,
    respawn_lost: bool,
    rng: Xoshiro256PlusPlus,
}

impl DiffWorld {
    /// A world with a random target, from `seed`; `respawn_lost` replaces targets lost from
    /// sight (training).
    pub fn new(cfg: DiffDriveConfig, seed: u64, respawn_lost: bool) -> DiffWorld {
        let rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut w = DiffWorld {
            cfg,
            x: 0.0,
            y: 0.0,
            heading: std::f32::consts::FRAC_PI_2,
            tx: 0.0,
            ty: 0.0,
            age_cycles: 0,
            unseen_cycles: 0,
            respawn_lost,
            rng,
        };
        w.respawn();
        w
    }

    /// Puts the robot at the origin facing +y and the target on its right (positive) or left
    /// at the distance of the linear placement `p`, capped to the sensor range: evaluations use
    /// the same trial set as the linear world.
    pub fn place(&mut self, p: Placement) {
        let d = p.target_cm - p.robot_cm;
        let reach = self.cfg.max_distance_cm.min(self.cfg.sensor_range_cm * 0.95);
        let d = d.signum() * d.abs().clamp(self.cfg.min_distance_cm, reach);
        self.x = 0.0;
        self.y = 0.0;
        self.heading = std::f32::consts::FRAC_PI_2;
        self.tx = d;
        self.ty = 0.0;
        self.age_cycles = 0;
        self.unseen_cycles = 0;
    }

    /// A new target around the robot: side first, then distance and bearing on that side.
    fn respawn(&mut self) {
        let right = self.rng.random::<bool>();
        let far = self.cfg.max_distance_cm.min(self.cfg.sensor_range_cm * 0.95);
        let d = self.rng.random_range(self.cfg.min_distance_cm..far);
        // Bearing from straight ahead, 10°..170° towards the chosen side.
        let off = self.rng.random_range(10f32.to_radians()..170f32.to_radians());
        let a = if right { self.heading - off } else { self.heading + off };
        self.tx = self.x + d * a.cos();
        self.ty = self.y + d * a.sin();
        self.age_cycles = 0;
        self.unseen_cycles = 0;
    }

    /// Robot x, y (cm) and heading (rad); target x, y.
    pub fn pose(&self) -> (f32, f32, f32, f32, f32) {
        (self.x, self.y, self.heading, self.tx, self.ty)
    }

    /// What the two sensors read now: the target's distance on the side it is on, within range.
    pub fn sense(&self) -> SensorReading {
        let (dx, dy) = (self.tx - self.x, self.ty - self.y);
        let d = (dx * dx + dy * dy).sqrt();
        // The right side of a robot heading (cos h, sin h) is (sin h, −cos h).
        let lateral = dx * self.heading.sin() - dy * self.heading.cos();
        let seen = (d <= self.cfg.sensor_range_cm).then_some(d);
        if lateral > 0.0 {
            SensorReading { right_cm: seen, left_cm: None }
        } else if lateral < 0.0 {
            SensorReading { right_cm: None, left_cm: seen }
        } else {
            SensorReading { right_cm: seen, left_cm: seen }
        }
    }

    /// Drives the wheels for one cycle. On a catch the outcome carries the target's age and a
    /// new target appears.
    pub fn advance(&mut self, cmd: MotorCommand) -> crate::linear_world::Outcome {
        let fin = |v: f32| if v.is_finite() { v } else { 0.0 };
        let (vl, vr) = (fin(cmd.left_cm_s), fin(cmd.right_cm_s));
        let h = CYCLE_S as f32;
        let v = (vl + vr) / 2.0;
        let w = (vr - vl) / self.cfg.wheel_base_cm;
        let (x0, y0) = (self.x, self.y);
        let mid = self.heading + w * h / 2.0;
        self.x += v * h * mid.cos();
        self.y += v * h * mid.sin();
        self.heading = (self.heading + w * h).rem_euclid(std::f32::consts::TAU);
        self.age_cycles = self.age_cycles.saturating_add(1);
        // Closest approach of the segment (x0, y0) → (x, y) to the target.
        let (sx, sy) = (self.x - x0, self.y - y0);
        let len2 = sx * sx + sy * sy;
        let t = if len2 > 0.0 { (((self.tx - x0) * sx + (self.ty - y0) * sy) / len2).clamp(0.0, 1.0) } else { 0.0 };
        let (cx, cy) = (x0 + t * sx - self.tx, y0 + t * sy - self.ty);
        if (cx * cx + cy * cy).sqrt() < self.cfg.catch_radius_cm {
            let age = self.age_cycles;
            self.respawn();
            return crate::linear_world::Outcome { caught_after_cycles: Some(age) };
        }
        let r = self.sense();
        if r.right_cm.is_none() && r.left_cm.is_none() {
            self.unseen_cycles += 1;
        } else {
            self.unseen_cycles = 0;
        }
        if self.respawn_lost && self.cfg.lost_after_s > 0.0 && self.unseen_cycles as f32 * h > self.cfg.lost_after_s {
            self.respawn();
        }
        crate::linear_world::Outcome { caught_after_cycles: None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(l: f32, r: f32) -> MotorCommand {
        MotorCommand { velocity_cm_s: 0.0, left_cm_s: l, right_cm_s: r }
    }

    #[test]
    fn sensors_see_the_side_the_target_is_on() {
        let mut w = DiffWorld::new(DiffDriveConfig::TABRIZBOT, 1, false);
        w.place(Placement { robot_cm: 50.0, target_cm: 80.0 });
        assert_eq!(w.sense(), SensorReading { right_cm: Some(30.0), left_cm: None });
        w.place(Placement { robot_cm: 50.0, target_cm: 30.0 });
        let r = w.sense();
        assert!(r.right_cm.is_none() && r.left_cm.is_some_and(|d| (d - 20.0).abs() < 1e-4), "{r:?}");
        // Beyond the range: nothing.
        let mut far = DiffWorld::new(
            DiffDriveConfig { sensor_range_cm: 20.0, min_distance_cm: 10.0, ..DiffDriveConfig::TABRIZBOT },
            1,
            false,
        );
        far.place(Placement { robot_cm: 0.0, target_cm: 19.0 });
        assert!(far.sense().right_cm.is_some());
        far.tx = 25.0;
        assert_eq!(far.sense(), SensorReading::default());
    }

    #[test]
    fn a_faster_left_wheel_turns_right_and_equal_wheels_go_straight() {
        let mut w = DiffWorld::new(DiffDriveConfig::TABRIZBOT, 1, false);
        w.place(Placement { robot_cm: 0.0, target_cm: 60.0 });
        let h0 = w.heading;
        w.advance(cmd(10.0, 5.0));
        assert!(w.heading < h0, "turned left");
        let mut s = DiffWorld::new(DiffDriveConfig::TABRIZBOT, 1, false);
        s.place(Placement { robot_cm: 0.0, target_cm: 60.0 });
        for _ in 0..100 {
            s.advance(cmd(10.0, 10.0));
        }
        // 100 cycles of 16 ms at 10 cm/s straight ahead (+y).
        assert!((s.y - 16.0).abs() < 1e-3 && s.x.abs() < 1e-4, "{:?}", s.pose());
        // Spinning in place: the wheel base sets the turn rate.
        let mut spin = DiffWorld::new(DiffDriveConfig::TABRIZBOT, 1, false);
        spin.place(Placement { robot_cm: 0.0, target_cm: 60.0 });
        spin.advance(cmd(-7.5, 7.5));
        assert!((spin.heading - (std::f32::consts::FRAC_PI_2 + CYCLE_S as f32)).abs() < 1e-5);
    }

    #[test]
    fn turning_towards_a_target_on_the_right_and_driving_catches_it() {
        let mut w = DiffWorld::new(DiffDriveConfig::TABRIZBOT, 3, false);
        w.place(Placement { robot_cm: 0.0, target_cm: 30.0 });
        let mut caught = None;
        for k in 0..2000 {
            // Steer by the sensors: target on the right → left wheel faster.
            let r = w.sense();
            let c = match (r.right_cm, r.left_cm) {
                (Some(_), None) => cmd(12.0, 4.0),
                (None, Some(_)) => cmd(4.0, 12.0),
                _ => cmd(10.0, 10.0),
            };
            if w.advance(c).caught_after_cycles.is_some() {
                caught = Some(k);
                break;
            }
        }
        assert!(caught.is_some(), "never reached the target: {:?}", w.pose());
    }
}
