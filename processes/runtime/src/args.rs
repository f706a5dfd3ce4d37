//! Options every process takes.

use std::path::PathBuf;

/// How the pipeline keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Clock {
    /// The gateway advances one cycle only when that cycle's motor command arrives: as fast as
    /// the processes can go, exactly reproducible.
    Lockstep,
    /// The 16 ms cycle runs in real time; nothing waits for a late message, it is counted.
    Wall,
}

impl Clock {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Clock::Lockstep => "lockstep",
            Clock::Wall => "wall",
        }
    }
}

/// Options shared by every process (the launcher passes them).
#[derive(Debug, Clone, clap::Args)]
pub struct CommonArgs {
    /// iceoryx2 resource prefix: processes see each other only under the same prefix.
    #[arg(long, default_value = tct_interfaces::defaults::PREFIX)]
    pub prefix: String,
    /// Clock of the run.
    #[arg(long, value_enum, default_value_t = Clock::Lockstep)]
    pub clock: Clock,
    /// Experiment configuration (TOML, as `tct experiment --print-config` writes it).
    #[arg(long)]
    pub config: PathBuf,
    /// Write the final summary (JSON) here.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Pin the process to this core.
    #[arg(long)]
    pub core: Option<usize>,
    /// Poll the inputs continuously (yielding between polls) instead of blocking on events:
    /// lowest latency, keeps a core busy.
    #[arg(long)]
    pub spin: bool,
    /// Wall clock: wake this long before the next input is due and spin until it arrives
    /// (0 = always block; at most one cycle, `--spin` polls all the time).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=tct_interfaces::defaults::MAX_PREWAKE_US))]
    pub prewake_us: u64,
    /// Period of the statistics this process publishes, ms.
    #[arg(long, default_value_t = 1000)]
    pub stats_every_ms: u64,
    /// Give up when no input has arrived for this long, s (0 = wait forever).
    #[arg(long, default_value_t = 0.0)]
    pub idle_timeout_s: f64,
    /// Run under SCHED_FIFO at this priority, memory locked (0: the normal policy). Refused
    /// where the machine does not permit it, and together with --spin.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=crate::realtime::MAX_PRIORITY as i64))]
    pub rt_priority: u8,
    /// Checkpoints of a lockstep run (written, and restored at the start).
    #[command(flatten)]
    pub checkpoint: crate::checkpoint::CheckpointArgs,
}

impl CommonArgs {
    /// Enters real time when asked to (`--rt-priority`): called once the process has built its
    /// state and ports, right before it announces itself ready. A polling loop at a real-time
    /// priority would starve every process below it, so `--spin` is refused there; the
    /// pre-wake (`--prewake-us`) is a bounded spin that falls back to blocking.
    pub fn enter_realtime(&self) -> anyhow::Result<()> {
        if self.rt_priority == 0 {
            return Ok(());
        }
        anyhow::ensure!(
            !self.spin,
            "--spin with --rt-priority {}: a process polling at a real-time priority starves every process \
             below it; use --prewake-us, a bounded spin that falls back to blocking",
            self.rt_priority
        );
        crate::realtime::enter(self.rt_priority)?;
        Ok(())
    }

    /// Pins the process when asked to; an unknown core is an error.
    pub fn pin(&self) -> anyhow::Result<()> {
        if let Some(core) = self.core {
            let ids = core_affinity::get_core_ids().unwrap_or_default();
            let id = ids
                .into_iter()
                .find(|c| c.id == core)
                .ok_or_else(|| anyhow::anyhow!("--core {core}: no such core on this machine"))?;
            if !core_affinity::set_for_current(id) {
                anyhow::bail!("could not pin to core {core}");
            }
        }
        Ok(())
    }
}
