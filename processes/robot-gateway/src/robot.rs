//! What the gateway's cycle clock drives: a [`Robot`], the simulated world or a robot over the
//! TCP link. The clock ([`crate::cycle_clock`]) decides when a cycle starts and which motor
//! command belongs to it; the robot says what its sensors read and what a command does.

use crate::result::GatewayResult;
use tct_interfaces::MotorCommand;
use tct_interfaces::msg::{Header, RobotState};
use tct_runtime::{Counters, Metrics};

/// A robot the cycle clock drives. The clock keeps the counters the robot does not know about
/// (cycles, misses, drops, the phase); the robot adds its own (catches, simulated time, link
/// misses).
pub trait Robot {
    /// Whether the gateway itself moves this robot, once per cycle: the simulated world. Then
    /// every cycle runs (on a missed deadline with the last command) and counts, and a command
    /// that comes back more than one cycle after its sample is a deadline miss even though it
    /// is applied. A robot over the link moves on its own between the link's sends: a cycle
    /// counts as handled when its command was handed over in time and as a miss when not,
    /// never both.
    const SIMULATED: bool;

    /// The state that starts the cycle of `header` (stamped now): what the sensors read, or,
    /// once the run is over, the stop message (`episode.stop`), after which the clock starts no
    /// other cycle.
    fn next_state(&mut self, header: Header, c: &mut Counters) -> RobotState;

    /// The motor command of the cycle in flight, come back in time (or late, in lockstep).
    fn command(&mut self, cmd: MotorCommand, c: &mut Counters);

    /// The next cycle is due and the command of the one in flight has not come back (wall
    /// clock only).
    fn missed(&mut self, c: &mut Counters);

    /// Ends the run (`complete`: the schedule ran to its end and every stage saw the stop) and
    /// gives the gateway's result; a robot with histograms of its own adds them to `metrics`.
    fn finish(self, complete: bool, c: &mut Counters, metrics: &mut Metrics) -> GatewayResult;

    /// Its whole state, for a checkpoint (`tct_runtime::checkpoint`).
    fn state(&self) -> anyhow::Result<Vec<u8>> {
        anyhow::bail!("this robot cannot be checkpointed")
    }

    /// Back to a state [`Robot::state`] gave.
    fn restore(&mut self, _state: &[u8]) -> anyhow::Result<()> {
        anyhow::bail!("this robot cannot be restored from a checkpoint")
    }
}
