//! The zenoh session: its configuration (also what `tct monitor` and `tct launch` start from),
//! and the bridge's own, checked before it opens.

use crate::args::Args;
use crate::plan::Plan;
use crate::security;
use anyhow::Result;
use zenoh::Wait;

/// An error of zenoh, with what the bridge was doing.
pub fn zenoh_err(what: &'static str) -> impl Fn(zenoh::Error) -> anyhow::Error {
    move |e| anyhow::anyhow!("zenoh {what}: {}", zenoh_message(&e))
}

/// A zenoh error's text without the source locations zenoh writes into it (`msg at
/// /root/.cargo/registry/src/.../orchestrator.rs:447.`, and one more for each error it wraps,
/// `... - Caused by msg at file.rs:12.`), which say nothing to a user and name the build
/// machine's paths.
pub fn zenoh_message(e: &dyn std::fmt::Display) -> String {
    let text = e.to_string();
    let mut out = String::with_capacity(text.len());
    let mut rest = text.as_str();
    while let Some(i) = rest.find(" at ") {
        let after = &rest[i + 4..];
        // A location: a path ending in `.rs:` and digits, then `.` and the end or a space.
        let location = after.find(".rs:").and_then(|k| {
            let (path, tail) = (&after[..k], &after[k + 4..]);
            let digits = tail.bytes().take_while(u8::is_ascii_digit).count();
            let end = k + 4 + digits;
            let ok = !path.contains(' ')
                && digits > 0
                && after[end..].strip_prefix('.').is_some_and(|t| t.is_empty() || t.starts_with(' '));
            ok.then_some(end + 1)
        });
        match location {
            Some(len) => {
                out.push_str(&rest[..i]);
                rest = &after[len..];
            }
            None => {
                out.push_str(&rest[..i + 4]);
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

/// A zenoh configuration: from a file or the defaults, in `mode` unless the file names one, no
/// multicast scouting, with the given endpoints.
pub fn zenoh_config(
    file: Option<&std::path::Path>,
    mode: &str,
    listen: &[String],
    connect: &[String],
) -> Result<zenoh::Config> {
    let mut cfg = match file {
        Some(p) => zenoh::Config::from_file(p)
            .map_err(|e| anyhow::anyhow!("zenoh config {}: {}", p.display(), crate::session::zenoh_message(&e)))?,
        None => zenoh::Config::default(),
    };
    let set = |cfg: &mut zenoh::Config, k: &str, v: String| {
        cfg.insert_json5(k, &v)
            .map_err(|e| anyhow::anyhow!("zenoh config {k} = {v}: {}", crate::session::zenoh_message(&e)))
    };
    // A file that names its mode (launch/zenoh/monitor.json5: client) keeps it.
    if file.is_none() || cfg.get_json("mode").map_or(true, |m| m == "null") {
        set(&mut cfg, "mode", format!("{mode:?}"))?;
    }
    set(&mut cfg, "scouting/multicast/enabled", "false".into())?;
    // zenoh's admin space (`@/**`: the session's links, peers and configuration) stays off,
    // whatever a file says: nothing in the pipeline reads it.
    set(&mut cfg, "adminspace/enabled", "false".into())?;
    let default_listen = zenoh::Config::default().get_json("listen/endpoints").ok();
    if !listen.is_empty() {
        set(&mut cfg, "listen/endpoints", serde_json::to_string(listen)?)?;
    } else if cfg.get_json("listen/endpoints").ok() == default_listen {
        // zenoh's peer default, tcp/[::]:0, would open a plain-TCP port on every interface:
        // listen only where told.
        set(&mut cfg, "listen/endpoints", "[]".into())?;
    }
    if !connect.is_empty() {
        set(&mut cfg, "connect/endpoints", serde_json::to_string(connect)?)?;
    }
    Ok(cfg)
}

/// From this many hosts on, a bridge keeps zenoh's gossip scouting at zenoh's default (on), so
/// that bridges reach the ones they are not told of. Below, it is off: every link of a graph of
/// one or two hosts is an explicit endpoint, so gossip has nothing to find, and would only let
/// a session with a link (a monitor's certificate is enough: zenoh's access control does not
/// filter gossip) tell the bridge where else to connect.
pub const GOSSIP_FROM_HOSTS: usize = 3;

/// Turns zenoh's gossip scouting off in `cfg` (multicast scouting is off in every
/// [`zenoh_config`]).
pub fn without_gossip(cfg: &mut zenoh::Config) -> Result<()> {
    cfg.insert_json5("scouting/gossip/enabled", "false").map_err(|e| {
        anyhow::anyhow!("zenoh config scouting/gossip/enabled = false: {}", crate::session::zenoh_message(&e))
    })
}

/// The bridge's session configuration, checked before anything else exists: a bridge reachable
/// from other machines needs mutual TLS and the access-control policy, or `--insecure` (then a
/// warning says so). With this host's own certificate, its links take each input only from its
/// producing host; in a graph across hosts a host without one is refused unless
/// `--shared-bridge-certificate` (then a warning says so).
pub fn bridge_config(args: &Args, plan: &Plan) -> Result<zenoh::Config> {
    let mut cfg = zenoh_config(args.zenoh_config.as_deref(), "peer", &args.listen, &args.connect)?;
    let hosts = args.graph_hosts();
    if hosts.len() < GOSSIP_FROM_HOSTS {
        without_gossip(&mut cfg)?;
    }
    if let Some(dir) = &args.tls_dir {
        if let Some(w) = security::ca_key_warning(dir) {
            eprintln!("zenoh-bridge: {w}");
        }
        if security::apply_bridge_tls(&mut cfg, dir, &args.host, &hosts, args.shared_bridge_certificate)? {
            security::bind_hosts(&mut cfg, &args.robot, &hosts, &plan.bound_imports()?)?;
        } else if hosts.iter().any(|h| *h != args.host) {
            eprintln!("zenoh-bridge: {}", security::shared_certificate_warning(&args.host, &hosts));
        }
    }
    if let security::Exposure::Insecure { exposed, missing } = security::check_exposure(&cfg, args.insecure)? {
        eprintln!("zenoh-bridge: {}", security::insecure_warning(&exposed, &missing));
    }
    Ok(cfg)
}

/// Opens a session.
pub fn open(cfg: zenoh::Config) -> Result<zenoh::Session> {
    zenoh::open(cfg)
        .wait()
        .map_err(|e| anyhow::anyhow!("opening the zenoh session: {}", crate::session::zenoh_message(&e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zenoh_error_loses_its_source_location_and_nothing_else() {
        let with = "Unable to connect to any of [Single(tcp/127.0.0.1:1)]!  at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/zenoh-1.10.2/src/net/runtime/orchestrator.rs:447.";
        assert_eq!(zenoh_message(&with), "Unable to connect to any of [Single(tcp/127.0.0.1:1)]!");
        // A chain of errors: every location goes.
        let chained = "outer at /a/b/src/x.rs:10. - Caused by inner at /c/d.rs:7. - Caused by root";
        assert_eq!(zenoh_message(&chained), "outer - Caused by inner - Caused by root");
        // Text that only looks a little like a location is kept whole.
        for keep in ["listen at tcp/0.0.0.0:7447", "no route at all", "bad value at x.rs:12a", "plain"] {
            assert_eq!(zenoh_message(&keep), keep);
        }
        // A real error of zenoh, from a configuration it refuses.
        let e = zenoh::Config::default().insert_json5("mode", "\"no-such-mode\"").expect_err("refused");
        let m = zenoh_message(&e);
        assert!(!m.contains(".rs:") && !m.contains("/.cargo/"), "{m}");
    }
    use clap::Parser;

    fn args(argv: &[&str]) -> Args {
        // The configuration file is the processes' business: never read here.
        let argv = ["zenoh-bridge", "--config", "unread.toml"].into_iter().chain(argv.iter().copied());
        Args::try_parse_from(argv).unwrap_or_else(|e| panic!("{e}"))
    }

    fn config(argv: &[&str]) -> Result<zenoh::Config> {
        let a = args(argv);
        bridge_config(&a, &Plan::of(&a)?)
    }

    fn gossip(cfg: &zenoh::Config) -> String {
        cfg.get_json("scouting/gossip/enabled").unwrap_or_default()
    }

    /// Every link of a graph of one or two hosts is an explicit endpoint: the bridge's gossip is
    /// off, multicast scouting too; a graph of three hosts keeps zenoh's default gossip.
    #[test]
    fn a_bridge_of_one_or_two_hosts_does_not_gossip() {
        let one = config(&[]).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(gossip(&one), "false");
        assert_eq!(one.get_json("scouting/multicast/enabled").unwrap_or_default(), "false");
        let two = ["--host", "pc", "--graph-hosts", "robot,pc", "--processes", "tct-brain"];
        let cfg = config(&two).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(gossip(&cfg), "false");
        // Whatever a configuration file says.
        let policy = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/zenoh/bridge.json5");
        let policy = policy.to_str().unwrap_or_else(|| panic!("not UTF-8"));
        let cfg = config(&[&two[..], &["--zenoh-config", policy]].concat()).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(gossip(&cfg), "false");
        let three = ["--host", "pc", "--graph-hosts", "robot,pc,lab", "--processes", "tct-brain"];
        let cfg = config(&three).unwrap_or_else(|e| panic!("{e:#}"));
        // Unset: zenoh's default, on.
        assert_ne!(gossip(&cfg), "false");
    }

    /// A bridge of a graph across hosts given only the shared certificate refuses to start,
    /// naming the certificate it expected, unless `--shared-bridge-certificate`.
    #[test]
    fn across_hosts_the_bridge_refuses_the_shared_certificate_unless_told() {
        let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        crate::security::generate(tmp.path(), &[], &[], false).unwrap_or_else(|e| panic!("{e:#}"));
        let dir = tmp.path().to_str().unwrap_or_else(|| panic!("not UTF-8"));
        let two = ["--host", "pc", "--graph-hosts", "robot,pc", "--processes", "tct-brain", "--tls-dir", dir];
        let err = config(&two).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(err.contains("bridge-pc.pem is missing") && err.contains("tct tls-certs"), "{err}");
        config(&[&two[..], &["--shared-bridge-certificate"]].concat()).unwrap_or_else(|e| panic!("{e:#}"));
        // One host: the shared certificate, as before.
        config(&["--tls-dir", dir]).unwrap_or_else(|e| panic!("{e:#}"));
    }
}
