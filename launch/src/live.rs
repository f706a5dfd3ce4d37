//! The live view: a Foxglove WebSocket server in the launcher (`tct launch --foxglove ADDR`)
//! that serves the graph's services as they run, the same JSON channels and schemas as a
//! recording, read-only.
//!
//! - [`protocol`]: the `foxglove.websocket.v1` messages this server sends, and what it makes of
//!   a client's (subscriptions; every attempt to publish, set or call is refused).
//! - [`server`]: the threads: one takes the messages off iceoryx2 (polled subscribers, as the
//!   recorder's), one accepts connections, one per client writes its subscriptions' messages.
//!   A slow client loses messages (counted); it never holds up the graph or another client.
//!
//! The access rule is the zenoh monitors': watching is allowed, changing is not. No client can
//! publish into the graph (the server has no publisher and declares no capability), and the
//! server listens on loopback unless `--insecure` lets it listen beyond (anyone who reaches the
//! port can then watch; reach it over `ssh -L` instead).

pub mod protocol;
pub mod server;

pub use server::{LiveOptions, LiveReport, LiveView};

use anyhow::{Result, bail};
use std::net::{SocketAddr, ToSocketAddrs};

/// The default address of `--foxglove` (Foxglove's own default port, on loopback).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Resolves `--foxglove ADDR` and applies the access rule: an address beyond loopback needs
/// `insecure` (and is then warned about on every start).
pub fn resolve(addr: &str, insecure: bool) -> Result<SocketAddr> {
    let a: SocketAddr = match addr.to_socket_addrs().map(|mut a| a.next()) {
        Ok(Some(a)) => a,
        Ok(None) | Err(_) => bail!("--foxglove {addr:?}: not an address (give HOST:PORT, e.g. {DEFAULT_ADDR})"),
    };
    if !a.ip().is_loopback() {
        if !insecure {
            bail!(
                "--foxglove {addr}: beyond loopback anyone who reaches the port can watch the graph (the live view \
                 is plain WebSocket, no TLS); listen on 127.0.0.1 and reach it with `ssh -L 8765:127.0.0.1:8765 \
                 HOST`, or add --insecure"
            );
        }
        eprintln!(
            "warning: --foxglove {a} --insecure: the live view is open to anyone who reaches the port (read-only: \
             no client can publish into the graph)"
        );
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beyond_loopback_needs_insecure() {
        assert!(resolve("127.0.0.1:8765", false).is_ok());
        assert!(resolve("localhost:8765", false).is_ok_and(|a| a.ip().is_loopback()));
        assert!(resolve("[::1]:8765", false).is_ok());
        let e = resolve("0.0.0.0:8765", false).expect_err("refused").to_string();
        assert!(e.contains("--insecure") && e.contains("ssh -L"), "{e}");
        assert!(resolve("0.0.0.0:8765", true).is_ok());
        assert!(resolve("nonsense", false).is_err());
    }
}
