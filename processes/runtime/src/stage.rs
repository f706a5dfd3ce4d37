//! The shape of a one-input, one-output stage (sensor-ingest, dopamine, motor-command): take
//! each input as it arrives, compute, forward with the same cycle and sample time, measure.
//! The computation is a [`Stage`], plain code a unit test drives without iceoryx2; [`run_stage`]
//! puts the ports around it. [`count_processed`] is the bookkeeping of one processed cycle,
//! shared with the brain, which joins two inputs and has its own loop.

use crate::args::{Clock, CommonArgs};
use crate::event_loop::{EventLoop, Flow};
use crate::ipc::Ipc;
use crate::metrics::Metrics;
use crate::stats::{Counters, StatsPublisher, summary};
use crate::summary::Summary;
use anyhow::Result;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Episodic, Message, Metric, ProcessKind, RunState, now_ns};
use tct_interfaces::services::ServiceSpec;

/// The 16 ms cycle in ns.
pub const CYCLE_NS: u64 = (tct_interfaces::CYCLE_S * 1e9) as u64;

/// The event loop the common options ask for.
pub fn event_loop(args: &CommonArgs) -> EventLoop {
    EventLoop {
        spin: args.spin,
        prewake: Duration::from_micros(args.prewake_us),
        input_period: (args.clock == Clock::Wall).then_some(Duration::from_nanos(CYCLE_NS)),
        spin_late: Duration::from_micros(if args.rt_priority > 0 { args.prewake_us } else { 4 * args.prewake_us }),
        rt_priority: args.rt_priority,
        ..EventLoop::BLOCKING
    }
}

/// Fails when no input has come for longer than the idle timeout.
#[derive(Debug, Clone, Copy)]
pub struct IdleGuard {
    limit: Option<Duration>,
    last: Instant,
}

impl IdleGuard {
    /// From the common options.
    pub fn new(args: &CommonArgs) -> IdleGuard {
        IdleGuard {
            limit: (args.idle_timeout_s > 0.0).then(|| Duration::from_secs_f64(args.idle_timeout_s)),
            last: Instant::now(),
        }
    }

    /// Notes whether input came; fails after the limit.
    pub fn check(&mut self, got_input: bool, what: &str) -> Result<()> {
        if got_input {
            self.last = Instant::now();
        } else if let Some(limit) = self.limit {
            anyhow::ensure!(self.last.elapsed() <= limit, "no {what} for {:.1} s; giving up", limit.as_secs_f64());
        }
        Ok(())
    }
}

/// What a one-input, one-output stage computes, one output per input, in order, and where it
/// sits in the graph. The stage itself is its state: it is what the stage's checkpoint holds
/// (beside the counters), restored whole.
pub trait Stage: Clone + Send + serde::Serialize + serde::de::DeserializeOwned + 'static {
    /// The process it is.
    const KIND: ProcessKind;
    /// The service it takes its input from.
    const INPUT: ServiceSpec;
    /// The service it publishes on.
    const OUTPUT: ServiceSpec;
    /// The hop its input arrives by, measured from the input's send time.
    const HOP: Metric;
    /// What it takes each cycle.
    type Input: Episodic;
    /// What it forwards each cycle (its header is set to the input's, forwarded).
    type Output: Message;
    /// The output for one input; the stop message, last, is computed too and forwarded.
    fn compute(&mut self, input: &Self::Input) -> Self::Output;
    /// The summary's `result` at the end.
    fn result(&self) -> serde_json::Result<serde_json::Value> {
        Ok(serde_json::json!({}))
    }
}

/// Checks a stage's place in the graph against the services table: it subscribes to its input,
/// publishes its output, and both carry its message types.
pub fn check_wiring<S: Stage>() -> Result<()> {
    let kind = S::KIND.name();
    let (input, output) = (&S::INPUT, &S::OUTPUT);
    anyhow::ensure!(input.subscribers.contains(&S::KIND), "{kind} does not subscribe to {}", input.key);
    anyhow::ensure!(output.publisher == Some(S::KIND), "{kind} does not publish {}", output.key);
    anyhow::ensure!(
        input.type_name == S::Input::TYPE_NAME && output.type_name == S::Output::TYPE_NAME,
        "{kind}: {} carries {} and {} carries {}, not {} and {}",
        input.key,
        input.type_name,
        output.key,
        output.type_name,
        S::Input::TYPE_NAME,
        S::Output::TYPE_NAME
    );
    Ok(())
}

/// Counts one processed cycle of `input`, whose processing ran from `t0_ns` to `t1_ns`: the
/// processing histogram, a 16 ms deadline miss when it took longer than a cycle, the cycle and
/// its header and phase.
pub fn count_processed(c: &mut Counters, metrics: &mut Metrics, input: &impl Episodic, t0_ns: u64, t1_ns: u64) {
    metrics.record_span(Metric::Processing, t0_ns, t1_ns);
    if t1_ns.saturating_sub(t0_ns) > CYCLE_NS {
        c.cycle_misses += 1;
    }
    c.cycles += 1;
    c.last = *input.header();
    c.phase = input.episode().phase;
}

/// Runs a stage until the schedule's stop message or a termination signal; writes its summary.
pub fn run_stage<S: Stage>(args: &CommonArgs, mut stage: S) -> Result<()> {
    let (kind, input, output, hop) = (S::KIND, &S::INPUT, &S::OUTPUT, S::HOP);
    check_wiring::<S>()?;
    args.pin()?;
    let ipc = Ipc::new(&args.prefix, kind.name())?;
    let rx = ipc.receiver::<S::Input>(input)?;
    let tx = ipc.sender::<S::Output>(output)?;
    let mut stats = StatsPublisher::new(&ipc, kind, args.stats_every_ms)?;
    let mut metrics = Metrics::default();
    let mut c = Counters::default();
    let mut ck = args.checkpoint.writer(kind)?;
    if let Some((_, (counters, restored))) = args.checkpoint.restore::<(Counters, S)>(kind)? {
        (c, stage) = (counters, restored);
    }
    let mut idle = IdleGuard::new(args);
    args.enter_realtime()?;
    crate::handshake::announce_ready(kind);
    // The last input, for the pre-wake's rehearsal: a copy of the stage computes its output
    // again and the sender loans and hands back a sample, so that the next input finds the
    // step's code and data warm after the 16 ms sleep (changing nothing: the copy is dropped,
    // nothing is sent).
    let last = std::cell::Cell::new(None::<S::Input>);
    let stage = std::cell::RefCell::new(stage);
    let tx = std::cell::RefCell::new(tx);
    let ended = event_loop(args).run_with_prewake(
        &ipc,
        &[&rx],
        || {
            let (mut stage, mut tx) = (stage.borrow_mut(), tx.borrow_mut());
            let mut got_input = false;
            let mut stop = false;
            while let Some(msg) = rx.try_recv()? {
                got_input = true;
                let t0 = now_ns();
                metrics.record_span(hop, msg.header().sent_ns, t0);
                // (A checkpoint's write is not the cycle's processing time.)
                let t0 = if ck.due(msg.header().cycle) {
                    ck.write(msg.header().cycle, || Ok((c, stage.clone())))?;
                    now_ns()
                } else {
                    t0
                };
                let mut out = stage.compute(&msg);
                *out.header_mut() = msg.header().forward();
                tx.send(out)?;
                count_processed(&mut c, &mut metrics, &msg, t0, now_ns());
                last.set(Some(msg));
                if msg.episode().stops() {
                    stop = true;
                    break;
                }
            }
            idle.check(got_input, input.name)?;
            stats.tick(&c, &metrics)?;
            Ok(if stop { Flow::Stop } else { Flow::Continue { wake_at: Some(stats.due()), got_input } })
        },
        || {
            if let Some(msg) = last.get() {
                std::hint::black_box(stage.borrow().clone().compute(&msg));
            }
            tx.borrow_mut().rehearse();
        },
    )?;
    let stage = stage.into_inner();
    let checkpoints = ck.finish()?;
    stats.publish(&c, &metrics, RunState::Finished)?;
    if let Some(path) = &args.summary {
        Summary { checkpoints, ..summary(kind, ended.name(), &c, &metrics, stage.result()?) }.write(path)?;
    }
    Ok(())
}

/// `main` of a process: installs the SIGINT/SIGTERM handlers ([`crate::signals`]), asks for
/// SIGTERM when its parent dies ([`die_with_parent`]), then runs `f` (which parses the
/// arguments too, so that nothing runs before the handlers exist), prints an error chain and
/// exits 1 on failure.
pub fn main_of(kind: ProcessKind, f: impl FnOnce() -> Result<()>) -> std::process::ExitCode {
    match crate::signals::install().and_then(|()| die_with_parent()).and_then(|()| f()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}: error: {e:#}", kind.name());
            std::process::ExitCode::FAILURE
        }
    }
}

/// Asks the kernel for SIGTERM when this process's parent (the thread that started it) ends,
/// which the handlers turn into a clean stop (the gateway stops the robot first). `tct launch`
/// asks the same for each process it starts; this covers one started through a graph `binary`
/// script that does not `exec`: when the launcher is killed, the script gets its death signal
/// and dies, and the process it started would otherwise go on, re-parented, with nobody
/// watching it (a gateway driving a robot). A launcher that died before the request was made
/// (named by [`LAUNCHER_PID_ENV`]) is caught too: the process does not start. Where the kernel
/// refuses the request (a sandbox), it warns and runs on.
pub fn die_with_parent() -> Result<()> {
    if let Err(e) = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM) {
        eprintln!("warning: PR_SET_PDEATHSIG refused ({e}): this process will not stop by itself if its launcher dies");
    }
    if let Some(pid) = std::env::var(LAUNCHER_PID_ENV).ok().and_then(|p| p.parse::<u32>().ok())
        && !std::path::Path::new(&format!("/proc/{pid}")).exists()
    {
        anyhow::bail!("its launcher (pid {pid}, {LAUNCHER_PID_ENV}) is gone");
    }
    Ok(())
}

/// The environment variable in which `tct launch` names itself (its pid) to every process it
/// starts, for [`die_with_parent`].
pub const LAUNCHER_PID_ENV: &str = "TCT_LAUNCHER_PID";

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::{MotorFrame, RobotState};
    use tct_interfaces::services;

    /// A dopamine stage that claims to publish the motor commands.
    #[derive(Clone, serde::Serialize, serde::Deserialize)]
    struct Miswired;

    impl Stage for Miswired {
        const KIND: ProcessKind = ProcessKind::Dopamine;
        const INPUT: ServiceSpec = services::ROBOT_STATE;
        const OUTPUT: ServiceSpec = services::MOTOR;
        const HOP: Metric = Metric::HopGatewayDopamine;
        type Input = RobotState;
        type Output = MotorFrame;

        fn compute(&mut self, _: &RobotState) -> MotorFrame {
            MotorFrame::default()
        }
    }

    #[test]
    fn a_stage_that_publishes_another_processs_service_is_refused() {
        let e = check_wiring::<Miswired>().expect_err("motor-command publishes tct/motor");
        assert!(e.to_string().contains("does not publish motor"), "{e}");
    }
}
