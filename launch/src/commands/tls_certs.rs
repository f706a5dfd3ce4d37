//! `tct tls-certs`: the certificates for mutual TLS between bridges and monitors
//! (`zenoh_bridge::security`, docs/zenoh-security.md).

use clap::Args;
use std::path::PathBuf;

/// The options of `tct tls-certs`.
#[derive(Debug, Args)]
pub struct TlsCertsArgs {
    /// Directory to write them to (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Host names and addresses the bridges are reached at (repeatable); localhost and
    /// 127.0.0.1 are always included.
    #[arg(long = "san", value_name = "NAME|IP")]
    sans: Vec<String>,
    /// Also a bridge certificate of this graph host's own (repeatable): `bridge-NAME.pem`, CN
    /// `tct-bridge-NAME`. A bridge started with `--host NAME` uses it, and its links then take
    /// each input only from the certificate of the host that produces it.
    #[arg(long = "host", value_name = "NAME")]
    hosts: Vec<String>,
    /// Replace certificates that are already there.
    #[arg(long)]
    force: bool,
}

/// Runs `tct tls-certs`: prints every file it wrote.
pub fn run(a: TlsCertsArgs) -> anyhow::Result<()> {
    for p in zenoh_bridge::security::generate(&a.out, &a.sans, &a.hosts, a.force)? {
        println!("{}", p.display());
    }
    Ok(())
}
