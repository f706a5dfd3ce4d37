//! Simulation time base shared by every stage.

/// Integration step of the neuron model, in ms (4 kHz, as in the paper).
pub const DT_MS: f32 = 0.25;
/// Integration steps in one sensor/motor cycle.
pub const STEPS_PER_CYCLE: usize = 64;
/// One sensor/motor cycle, in ms (paper: sensors and motors sampled every 16 ms).
pub const CYCLE_MS: f32 = DT_MS * STEPS_PER_CYCLE as f32;
/// One sensor/motor cycle, in s.
pub const CYCLE_S: f64 = CYCLE_MS as f64 / 1000.0;

const _: () = assert!(STEPS_PER_CYCLE == 64);
