//! Defaults that more than one program states: the `tct` command line and the processes' own
//! command lines (`default_value_t = defaults::...`), so that each is declared once.

/// The iceoryx2 prefix of a graph unless told otherwise (`tct launch --prefix`, every process's
/// `--prefix`).
pub const PREFIX: &str = "tct_";

/// The robot id of the zenoh keys (`tct/<ID>/...`): `tct launch --robot-id`, `tct monitor
/// --robot`, the bridge's `--robot`.
pub const ROBOT_ID: &str = "tct";

/// The seed of every random draw unless told otherwise (`tct experiment`, `tct launch` and the
/// processes they run).
pub const SEED: u64 = 1;

/// On the wall clock, how long before its next input is due a process wakes up and polls
/// (yielding) until it arrives, µs. Measured against blocking and spinning in the README (this
/// machine's idle cores wake slowly); the processes themselves block unless told (`0`).
pub const WALL_PREWAKE_US: u64 = 1000;

/// The longest `--prewake-us`: one 16 ms cycle (a longer pre-wake would poll through the whole
/// cycle, which is what `--spin` does).
pub const MAX_PREWAKE_US: u64 = 16_000;

/// The name of the one host of a graph without `[[host]]` (the bridge's `--host`).
pub const LOCAL_HOST: &str = "local";

/// Across hosts: how long the gateway's host waits for the other hosts to start, s (`tct launch
/// --host-wait-s`, the bridge's `--await-timeout-s`).
pub const HOST_WAIT_S: f64 = 120.0;

/// How long the gateway waits for the subscribers of the robot state before its first cycle, s
/// (across hosts the launcher adds [`HOST_WAIT_S`]).
pub const SUBSCRIBERS_TIMEOUT_S: f64 = 30.0;

/// Sampling period of the training time series, simulated s (`tct experiment`, `tct launch`,
/// the brain process).
pub const SAMPLE_EVERY_S: f64 = 10.0;

/// Where stderr is not a terminal, `tct experiment` and `tct launch` write a progress line this
/// often, wall-clock s.
pub const PROGRESS_EVERY_S: f64 = 10.0;

/// Range of the robot's ultrasonic sensors (SRF-04), cm: the emulator reports the range when
/// nothing is in range, and the hardware gateway reads a reading at the range as nothing.
pub const ROBOT_RANGE_CM: f32 = 80.0;

/// The longest run `--train-s` and `--duration-s` accept, simulated s (about three years; the
/// paper trains 12 000 s): beyond it a number is a typo, and time estimates overflow.
pub const MAX_RUN_S: f64 = 1.0e8;

/// The most evaluation trials per condition a run takes (`--eval-trials`): each is stored, so
/// a mistyped count fails at once rather than allocating without bound.
pub const MAX_EVAL_TRIALS: usize = 100_000;
