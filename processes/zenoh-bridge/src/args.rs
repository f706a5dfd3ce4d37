//! The bridge's command line.

use tct_interfaces::defaults;
use tct_runtime::CommonArgs;

/// Command line of the process.
#[derive(Debug, clap::Parser)]
#[command(
    name = "zenoh-bridge",
    version,
    args_override_self = true,
    about = "Pipeline bridge: iceoryx2 services to zenoh, liveliness and status"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Robot id: the second chunk of every key (`tct/<robot>/...`).
    #[arg(long, default_value = defaults::ROBOT_ID)]
    pub robot: String,
    /// Where the zenoh session listens (repeatable), e.g. tcp/0.0.0.0:7447.
    #[arg(long = "zenoh-listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Whom the zenoh session connects to (repeatable).
    #[arg(long = "zenoh-connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5: access control, TLS) to start from.
    #[arg(long = "zenoh-config", value_name = "PATH")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Mutual TLS with the certificates in this directory (`tct tls-certs`), as a bridge.
    #[arg(long = "tls-dir", value_name = "DIR")]
    pub tls_dir: Option<std::path::PathBuf>,
    /// This host's name in the graph.
    #[arg(long, default_value = defaults::LOCAL_HOST)]
    pub host: String,
    /// The pipeline processes of this host [default: all five].
    #[arg(long, value_delimiter = ',', value_name = "PROCESS,...")]
    pub processes: Vec<String>,
    /// Services to forward to zenoh [default: what `tct monitor` shows].
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    pub export: Option<Vec<String>>,
    /// Exported services no process of another host takes, only monitors (`tct launch` passes
    /// them): their messages do not wake the bridge one by one but go out together whenever it
    /// wakes: on the wall clock 2 ms after each cycle's last chain export is due (timed from the
    /// last one read), in lockstep when it arrives, and after 20 ms without a wake-up; so the
    /// bridge stays off the chain's wake-ups [default: none, every export wakes the bridge].
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    pub watch_only: Vec<String>,
    /// Services to take from zenoh into iceoryx2, each `SERVICE=N` or `SERVICE=N@HOST`: N
    /// processes of this host subscribe to it (the host is ready once they are), and HOST
    /// produces it (with per-host certificates, only HOST's bridge may put it).
    #[arg(long = "import", value_delimiter = ',', value_name = "SERVICE=N[@HOST],...")]
    pub imports: Vec<String>,
    /// The gateway's host: forward nothing (so the gateway does not start) until these hosts
    /// are ready.
    #[arg(long, value_delimiter = ',', value_name = "HOST,...")]
    pub await_hosts: Vec<String>,
    /// How long to wait for `--await-hosts`, s.
    #[arg(long, default_value_t = defaults::HOST_WAIT_S)]
    pub await_timeout_s: f64,
    /// The run options of this half of the graph (`tct launch` passes them). The gateway's host
    /// refuses to start with a host whose options differ; empty: no check.
    #[arg(long, default_value = "")]
    pub run_options: String,
    /// Every host of the graph. Control messages (ready tokens, refusals, run options) are
    /// taken only from these hosts' bridges; [default: this host alone, so a one-host graph takes
    /// none from the network].
    #[arg(long, value_delimiter = ',', value_name = "HOST,...")]
    pub graph_hosts: Vec<String>,
    /// In a graph across hosts, use the shared `bridge.pem` when `--tls-dir` has no certificate
    /// of this host's own (`bridge-<host>.pem`), instead of refusing to start: any holder of
    /// `bridge-key.pem` can then put every input (a warning says so on every start).
    #[arg(long)]
    pub shared_bridge_certificate: bool,
    /// Open the zenoh session even when an endpoint reaches beyond loopback without mutual TLS
    /// and the access-control policy (a warning says so on every start).
    #[arg(long)]
    pub insecure: bool,
}

impl Args {
    /// The hosts whose bridges may send this bridge control messages: `--graph-hosts` but this
    /// host.
    pub fn other_hosts(&self) -> Vec<String> {
        self.graph_hosts.iter().filter(|h| **h != self.host).cloned().collect()
    }

    /// Every host of the graph: `--graph-hosts`, or this host alone.
    pub fn graph_hosts(&self) -> Vec<String> {
        if self.graph_hosts.is_empty() { vec![self.host.clone()] } else { self.graph_hosts.clone() }
    }
}
