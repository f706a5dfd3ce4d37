//! The event loop of a process: block on the inputs' events through a WaitSet, wake for timed
//! work, stop on SIGINT/SIGTERM. Opt-in alternatives for latency: spin on the inputs, or wake
//! shortly before an input is due and spin until it arrives.

use crate::ipc::{Input, Ipc};
use anyhow::Result;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::time::{Duration, Instant};

/// What one step of the loop decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep going; run the step again at `wake_at` even if nothing arrives. `got_input` says
    /// whether this step consumed an input (for the pre-wake).
    Continue {
        /// When to run again at the latest.
        wake_at: Option<Instant>,
        /// Whether an input was consumed.
        got_input: bool,
    },
    /// The work is done.
    Stop,
}

/// How the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The step returned [`Flow::Stop`].
    Finished,
    /// SIGINT or SIGTERM.
    Interrupted,
}

impl Ended {
    /// Name for summaries.
    pub fn name(self) -> &'static str {
        match self {
            Ended::Finished => "finished",
            Ended::Interrupted => "interrupted",
        }
    }
}

/// How to wait.
#[derive(Debug, Clone, Copy)]
pub struct EventLoop {
    /// Spin instead of blocking.
    pub spin: bool,
    /// Wake this long before an expected input or a timed wake and spin (0: never).
    pub prewake: Duration,
    /// Expected period of the inputs (wall clock), for the pre-wake.
    pub input_period: Option<Duration>,
    /// How long past the expected time the pre-wake keeps spinning before it blocks again
    /// (at a real-time priority, no longer than the pre-wake itself: the spin starves the
    /// normal-priority processes of that core while it lasts).
    pub spin_late: Duration,
    /// The SCHED_FIFO priority the process runs at (0: not real time). A real-time process's
    /// pre-wake spins at [`SPIN_PRIORITY`] instead, and goes back to this priority as soon as
    /// an input's message or the timed wake is due, before the step handles it.
    pub rt_priority: u8,
    /// The longest the loop blocks with nothing due (it then looks at the signals and runs
    /// the step again): 200 ms.
    pub max_block: Duration,
}

/// The SCHED_FIFO priority a real-time process's pre-wake spins at: the lowest, so that a
/// spinning process never keeps a stage that has work from a core (every stage runs above
/// it), while normal-priority work (a CPU hog) still cannot take the core from it. Measured on
/// 2 cores with every stage spinning at its own priority: the higher stages' spins held the
/// brain's core through its own pre-wake, so it started each cycle with cold caches (README,
/// "Waiting at real-time priority").
pub const SPIN_PRIORITY: u8 = 1;

impl EventLoop {
    /// Blocks on the inputs, never spins.
    pub const BLOCKING: EventLoop = EventLoop {
        spin: false,
        prewake: Duration::ZERO,
        input_period: None,
        spin_late: Duration::ZERO,
        rt_priority: 0,
        max_block: Duration::from_millis(200),
    };

    /// Runs `step` whenever a message comes on one of `inputs`, at the wake time it asks for,
    /// or (spin) continuously, until it returns [`Flow::Stop`] or a termination signal arrives.
    pub fn run(&self, ipc: &Ipc, inputs: &[&dyn Input], step: impl FnMut() -> Result<Flow>) -> Result<Ended> {
        self.run_with_prewake(ipc, inputs, step, || {})
    }

    /// As [`EventLoop::run`], calling `on_prewake` each time the loop starts to spin for an
    /// expected input (the stages rehearse there).
    pub fn run_with_prewake(
        &self,
        ipc: &Ipc,
        inputs: &[&dyn Input],
        step: impl FnMut() -> Result<Flow>,
        on_prewake: impl FnMut(),
    ) -> Result<Ended> {
        self.run_with_spin(ipc, inputs, step, on_prewake, || {})
    }

    /// As [`EventLoop::run_with_prewake`], calling `on_spin` at every further turn of the spin
    /// (the brain rehearses again there when its last rehearsal is old).
    pub fn run_with_spin(
        &self,
        ipc: &Ipc,
        inputs: &[&dyn Input],
        mut step: impl FnMut() -> Result<Flow>,
        mut on_prewake: impl FnMut(),
        mut on_spin: impl FnMut(),
    ) -> Result<Ended> {
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .map_err(|e| anyhow::anyhow!("creating the WaitSet: {e:?}"))?;
        let mut guards = Vec::with_capacity(inputs.len());
        for i in inputs {
            guards.push(
                waitset
                    .attach_notification(i.listener())
                    .map_err(|e| anyhow::anyhow!("attaching a listener: {e:?}"))?,
            );
        }
        let mut last_input: Option<Instant> = None;
        let mut spins = 0u32;
        let mut spinning = false;
        let mut priority = SpinPriority { own: self.rt_priority, lowered: false };
        let mut wake_at: Option<Instant> = None;
        // The pre-wake's spin holds the inputs' wake-ups (`Input::hold_wakeups`): their senders
        // skip the wake-up's system call while it polls. Released before the loop blocks.
        let mut held = false;
        loop {
            // Our own flag first: iceoryx2's record of the signal may have been cleared while
            // the process created its ports (see `crate::signals`).
            if crate::signals::requested() {
                return Ok(Ended::Interrupted);
            }
            if priority.lowered {
                // A message waiting (from shared memory: the held wake-ups stay untaken), or
                // the timed wake due: back to the process's own priority for the step.
                if inputs.iter().any(|i| i.has_pending()) || wake_at.is_some_and(|t| Instant::now() >= t) {
                    priority.restore()?;
                }
            }
            let got_input;
            (wake_at, got_input) = match step()? {
                Flow::Stop => return Ok(Ended::Finished),
                Flow::Continue { wake_at, got_input } => (wake_at, got_input),
            };
            let now = Instant::now();
            if got_input {
                last_input = Some(now);
            }
            let mut timeout = self.max_block;
            if let Some(t) = wake_at {
                timeout = timeout.min(t.saturating_duration_since(now));
            }
            let mut spin_now = self.spin;
            if !self.prewake.is_zero() {
                let expected = match (self.input_period, last_input) {
                    (Some(p), Some(t)) => Some(t + p),
                    _ => None,
                };
                for target in [wake_at, expected].into_iter().flatten() {
                    let from = target.checked_sub(self.prewake).unwrap_or(target);
                    if now >= from && now < target + self.spin_late {
                        spin_now = true;
                    } else if now < from {
                        timeout = timeout.min(from - now);
                    }
                }
            }
            if spin_now && !self.spin {
                // At every turn of the spin: an input it handled raised the priority again.
                priority.lower();
                if spinning {
                    on_spin();
                } else {
                    // (One refused changes nothing but its senders' cost: they wake it as before.)
                    for i in inputs {
                        let _ = i.hold_wakeups();
                    }
                    held = true;
                    on_prewake();
                }
            }
            spinning = spin_now;
            if spin_now {
                spins += 1;
                if spins.is_multiple_of(256) && self.poll_signals(ipc, &waitset)? {
                    return Ok(Ended::Interrupted);
                }
                // Yield rather than burn: on a machine with fewer cores than processes a pure
                // spin starves the process that has the work (measured: most cycles missed).
                std::thread::yield_now();
                continue;
            }
            // Blocked, the process waits at its own priority: an event then wakes it there.
            priority.restore()?;
            if held {
                // From here on every sender wakes us; a message sent before had no wake-up.
                // (A refused take leaves a notification: the WaitSet returns at once, and the
                // drain after it takes it, as after any wake-up.)
                for i in inputs {
                    let _ = i.release_wakeups();
                }
                held = false;
                std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
                if inputs.iter().any(|i| i.has_pending()) {
                    continue;
                }
            }
            if inputs.is_empty() {
                // Nothing to wait on (a WaitSet refuses to wait without attachments): the timer.
                if ipc.node.wait(timeout).is_err() {
                    return Ok(Ended::Interrupted);
                }
                continue;
            }
            let r = waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
                .map_err(|e| anyhow::anyhow!("waiting for events: {e:?}"))?;
            match r {
                WaitSetRunResult::TerminationRequest => return Ok(Ended::Interrupted),
                WaitSetRunResult::Interrupt if ipc.node.wait(Duration::ZERO).is_err() => return Ok(Ended::Interrupted),
                _ => {}
            }
            for i in inputs {
                let _ = i.listener().try_wait(|_| {});
            }
        }
    }

    fn poll_signals(&self, ipc: &Ipc, waitset: &WaitSet<ipc::Service>) -> Result<bool> {
        if waitset.is_empty() {
            return Ok(crate::signals::requested() || ipc.node.wait(Duration::ZERO).is_err());
        }
        let r = waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::ZERO)
            .map_err(|e| anyhow::anyhow!("polling events: {e:?}"))?;
        Ok(crate::signals::requested()
            || matches!(r, WaitSetRunResult::TerminationRequest)
            || ipc.node.wait(Duration::ZERO).is_err())
    }
}

/// The priority of a real-time process's loop thread: its own, or [`SPIN_PRIORITY`] while its
/// pre-wake spins. Dropped lowered (the loop ended while spinning), it goes back to its own,
/// so that what the process reports afterwards is what it ran at.
struct SpinPriority {
    /// The process's SCHED_FIFO priority; 0: not real time, nothing changes.
    own: u8,
    lowered: bool,
}

impl SpinPriority {
    /// To [`SPIN_PRIORITY`] for the spin. Refused (it should not be: lowering needs no
    /// permission), the spin runs at the process's own priority, as before this existed.
    fn lower(&mut self) {
        if self.own > SPIN_PRIORITY && !self.lowered {
            self.lowered = crate::realtime::set_fifo_priority(SPIN_PRIORITY).is_ok();
        }
    }

    /// Back to the process's own priority.
    fn restore(&mut self) -> Result<()> {
        if self.lowered {
            crate::realtime::set_fifo_priority(self.own).map_err(|e| {
                anyhow::anyhow!("returning to real-time priority {} after the pre-wake's spin: {e}", self.own)
            })?;
            self.lowered = false;
        }
        Ok(())
    }
}

impl Drop for SpinPriority {
    fn drop(&mut self) {
        let _ = self.restore();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::realtime::Scheduling;
    use tct_interfaces::msg::{Header, MotorFrame};
    use tct_interfaces::services;

    /// A message sent to a spinning loop is seen in shared memory while the loop holds its
    /// wake-ups (its sender skips the wake-up), so the loop must look once more after
    /// releasing them and before it blocks: here the step itself sends while the loop spins
    /// and then ends the spin; with no look the loop would block, nothing waking it, for
    /// `max_block` (a minute here, against the ten seconds the test waits).
    #[test]
    fn a_message_sent_while_the_spin_holds_the_wake_ups_is_taken_before_the_loop_blocks() {
        let prefix = format!("tct_test_held_loop_{}_", std::process::id());
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        let p = prefix.clone();
        let looper = std::thread::spawn(move || -> Result<(Ended, Vec<u64>)> {
            let ipc = Ipc::new(&p, "held-loop-test")?;
            let rx = ipc.receiver::<MotorFrame>(&services::MOTOR)?;
            let mut tx = ipc.sender::<MotorFrame>(&services::MOTOR)?;
            let el = EventLoop {
                prewake: Duration::from_millis(5),
                max_block: Duration::from_secs(60),
                ..EventLoop::BLOCKING
            };
            let (mut calls, mut got, mut held_at_send) = (0u32, Vec::new(), Vec::new());
            let ended = el.run_with_prewake(
                &ipc,
                &[&rx],
                || {
                    calls += 1;
                    while let Some(m) = rx.try_recv()? {
                        got.push(m.header.cycle);
                    }
                    if got.len() == 3 {
                        return Ok(Flow::Stop);
                    }
                    let now = Instant::now();
                    if calls % 2 == 1 {
                        // A timed wake 1 ms ahead: within the pre-wake, so the loop spins.
                        return Ok(Flow::Continue { wake_at: Some(now + Duration::from_millis(1)), got_input: false });
                    }
                    // Spinning (its wake-ups held): a message, then nothing due for an hour.
                    let cycle = got.len() as u64 + 1;
                    tx.send(MotorFrame { header: Header { cycle, ..Header::default() }, ..MotorFrame::default() })?;
                    held_at_send.push(cycle);
                    Ok(Flow::Continue { wake_at: Some(now + Duration::from_secs(3600)), got_input: false })
                },
                || {},
            )?;
            let _ = done_tx.send(());
            anyhow::ensure!(held_at_send == [1, 2, 3], "sent {held_at_send:?}");
            Ok((ended, got))
        });
        done_rx.recv_timeout(Duration::from_secs(10)).expect("every message taken without a wake-up");
        let (ended, got) = looper.join().expect("thread").expect("the loop");
        assert_eq!((ended, got), (Ended::Finished, vec![1, 2, 3]));
        crate::prefix_files::remove_all(&prefix).expect("removing the test's files");
    }

    /// (policy, priority) of the calling thread.
    fn now() -> (String, u8) {
        let s = Scheduling::of_this_thread();
        (s.policy, s.priority)
    }

    #[test]
    fn the_spin_runs_at_the_lowest_priority_and_returns_to_its_own_also_when_dropped() {
        let r = std::thread::spawn(|| {
            // Not real time: lowering changes nothing.
            let mut normal = SpinPriority { own: 0, lowered: false };
            normal.lower();
            let unchanged = (normal.lowered, now());
            if crate::realtime::set_fifo_priority(10).is_err() {
                return None;
            }
            let mut p = SpinPriority { own: 10, lowered: false };
            p.lower();
            let lowered = now();
            p.lower();
            let twice = now();
            p.restore().expect("restore");
            let restored = now();
            p.lower();
            drop(p);
            Some((unchanged, lowered, twice, restored, now()))
        })
        .join()
        .expect("thread");
        let Some((unchanged, lowered, twice, restored, dropped)) = r else {
            // This machine does not permit real time (the launch refuses it, tested elsewhere).
            assert!(crate::realtime::check_permitted(10).is_err());
            return;
        };
        assert_eq!(unchanged, (false, ("other".to_string(), 0)));
        assert_eq!(lowered, ("fifo".to_string(), SPIN_PRIORITY));
        assert_eq!(twice, lowered);
        assert_eq!(restored, ("fifo".to_string(), 10));
        assert_eq!(dropped, ("fifo".to_string(), 10));
    }
}
