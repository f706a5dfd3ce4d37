//! Options more than one subcommand takes.

use crate::pipeline::LaunchOptions;
use clap::Args;
use std::path::PathBuf;
use tct_experiment::config::{ExperimentConfig, Regime};
use tct_interfaces::defaults;

/// Which configuration: a named regime or a file, and the world (`tct experiment`, `tct
/// launch`).
#[derive(Debug, Clone, Args)]
pub struct ConfigArgs {
    /// Parameter regime to start from.
    #[arg(long, value_enum, default_value_t = Regime::Tuned)]
    pub regime: Regime,
    /// Which world the robot lives in (overrides the configuration's `world_kind`).
    #[arg(long, value_enum)]
    pub world: Option<robot_gateway::WorldKind>,
    /// Read the whole configuration from this TOML file (`tct experiment --print-config` writes
    /// one) instead of a regime; it is taken as written, but for --world.
    #[arg(long, value_name = "PATH", conflicts_with = "regime")]
    pub config: Option<PathBuf>,
}

impl ConfigArgs {
    /// The configuration asked for, checked.
    pub fn load(&self) -> anyhow::Result<ExperimentConfig> {
        ExperimentConfig::choose(self.regime, self.config.as_deref(), self.world)
    }
}

/// The zenoh bridge's options (`tct launch`, `tct bench cross-host`).
#[derive(Debug, Clone, Args)]
pub struct BridgeArgs {
    /// Robot id of the zenoh keys (`tct/<ID>/...`), what `tct monitor --robot` asks for.
    #[arg(long, default_value = defaults::ROBOT_ID, value_parser = robot_id_arg)]
    pub robot_id: String,
    /// Where the zenoh bridge listens (repeatable) [default: the graph's host entry; on one
    /// host tcp/127.0.0.1:7447, this machine only].
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
    /// Whom the zenoh bridge connects to (repeatable) [default: the graph's host entry].
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// The bridge's zenoh configuration (JSON5), e.g. launch/zenoh/bridge.json5 for the
    /// access-control policy [default: the graph's host entry].
    #[arg(long, value_name = "PATH")]
    pub zenoh_config: Option<PathBuf>,
    /// Mutual TLS for the bridge with the certificates in this directory (`tct tls-certs`)
    /// [default: the graph's host entry].
    #[arg(long, value_name = "DIR")]
    pub tls_dir: Option<PathBuf>,
    /// Across hosts: how long the gateway's host waits for the other hosts to start, s.
    #[arg(long, default_value_t = defaults::HOST_WAIT_S)]
    pub host_wait_s: f64,
    /// In a graph across hosts, let this host's bridge use the shared `bridge.pem` when the
    /// certificate directory has none of the host's own (`bridge-HOST.pem`, `tct tls-certs
    /// --host HOST`) instead of refusing: any holder of `bridge-key.pem` can then put every input
    /// (the bridge warns on every start).
    #[arg(long)]
    pub shared_bridge_certificate: bool,
    /// Let the bridge listen on or connect to addresses beyond loopback without mutual TLS and
    /// the access-control policy (it warns on every start): anyone who reaches it can then read
    /// the graph and, across hosts, inject its inputs. The graph file's `zenoh_config` and
    /// `tls_dir` are not used (--zenoh-config and --tls-dir still are). Also lets --foxglove
    /// listen beyond loopback.
    #[arg(long)]
    pub insecure: bool,
}

impl BridgeArgs {
    /// `opts` with these bridge options.
    pub fn apply(self, opts: LaunchOptions) -> LaunchOptions {
        LaunchOptions {
            robot_id: self.robot_id,
            zenoh_listen: self.zenoh_listen,
            zenoh_connect: self.zenoh_connect,
            zenoh_config: self.zenoh_config,
            tls_dir: self.tls_dir,
            host_wait_s: self.host_wait_s,
            insecure: self.insecure,
            shared_bridge_certificate: self.shared_bridge_certificate,
            ..opts
        }
    }
}

/// A robot id's parser (`--robot-id`, `tct monitor --robot`): one key chunk of the zenoh keys
/// (`tct/<ID>/...`), refused as a usage error before anything starts (the bridge used to find it
/// after the other processes had).
pub fn robot_id_arg(s: &str) -> Result<String, String> {
    if tct_interfaces::zenoh_keys::valid_robot(s) {
        Ok(s.to_string())
    } else {
        Err(format!("{s:?}: letters, digits, '-' and '_' only"))
    }
}

/// `--prefix`'s parser: a prefix that can be told apart from every other
/// (`tct_runtime::prefix_files::check_prefix`), refused as a usage error (exit 64) like any
/// other value that does not parse.
pub fn prefix_arg(s: &str) -> Result<String, String> {
    tct_runtime::prefix_files::check_prefix(s).map_err(|e| format!("{e:#}"))?;
    Ok(s.to_string())
}
