//! The live view's threads: the drain (iceoryx2 → the clients' queues), the acceptor, and one
//! thread per client (its queue → its WebSocket).

use super::protocol::{self, Level, Request, Subscriptions};
use crate::record::channels::{CHANNELS, Payload};
use crate::record::taps::{Tap, tap};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use tct_runtime::Ipc;
use tungstenite::handshake::server::{ErrorResponse, Request as HttpRequest, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// Clients served at once; one more is refused (HTTP 503).
pub const MAX_CLIENTS: u64 = 8;

/// Messages queued for one client; beyond, its messages are dropped (and counted).
pub const CLIENT_QUEUE: usize = 1024;

/// How often the drain polls the services (their subscribers queue 64 messages: a second of
/// the wall clock). In lockstep only each channel's newest message of a poll is served: the
/// view samples a run that goes faster than anyone can watch.
const POLL: Duration = Duration::from_millis(20);

/// How long a client thread waits for its client's next message before it writes what is
/// queued for it.
const CLIENT_POLL: Duration = Duration::from_millis(10);

/// A client has this long for its handshake, and a write this long before the client counts as
/// slow (its queue then fills and drops).
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(2);
const WRITE_TIMEOUT: Duration = Duration::from_millis(100);

/// What a client's WebSocket may hold unsent; beyond, its messages are dropped (and counted).
const MAX_WRITE_BUFFER: usize = 4 << 20;

/// The largest message a client may send (its subscriptions); anything larger ends it.
const MAX_CLIENT_MESSAGE: usize = 64 << 10;

/// The web origins whose pages may open the live view: Foxglove's web app. A handshake without
/// an `Origin` header (a program, such as Foxglove's desktop app, which serves its pages from
/// `file://` and sends none or `file://`) is accepted too; any other origin, `null` included (a
/// sandboxed frame of any page sends it), is refused with HTTP 403, so that a web page open in
/// a browser on this machine cannot read the graph through it.
pub const ALLOWED_ORIGINS: &[&str] = &["https://app.foxglove.dev", "file://"];

/// Refused origins logged, one line each; beyond, they are only counted
/// (`live.refused_origins`).
const LOGGED_ORIGINS: u64 = 5;

/// Where and what the live view serves.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// The address it listens on (checked by [`super::resolve`]).
    pub addr: SocketAddr,
    /// iceoryx2 prefix of the graph.
    pub prefix: String,
    /// The graph runs on the lockstep clock.
    pub lockstep: bool,
    /// The server's name in its server info.
    pub name: String,
    /// What the server info's metadata says of the run.
    pub metadata: BTreeMap<String, String>,
}

/// What the live view served (the report's `live`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct LiveReport {
    /// The address it listened on.
    pub address: String,
    /// Clients that connected (completed the handshake).
    pub clients: u64,
    /// Connections refused: no `foxglove.websocket.v1` subprotocol, too many clients, or a
    /// failed handshake.
    pub refused_connections: u64,
    /// Of those, handshakes from a web origin not in [`ALLOWED_ORIGINS`] (HTTP 403).
    pub refused_origins: u64,
    /// Messages sent to clients (over all clients).
    pub messages_sent: u64,
    /// Messages dropped because a client was behind (its queue full).
    pub dropped_slow_clients: u64,
    /// Client requests refused: every attempt to publish, set a parameter or call a service,
    /// and malformed or impossible subscriptions.
    pub refused_requests: u64,
    /// In lockstep, messages not served because a newer one of the channel came in the same
    /// poll.
    pub skipped_lockstep: u64,
}

#[derive(Default)]
struct Counters {
    clients: AtomicU64,
    active: AtomicU64,
    refused_connections: AtomicU64,
    refused_origins: AtomicU64,
    sent: AtomicU64,
    dropped: AtomicU64,
    refused_requests: AtomicU64,
    skipped: AtomicU64,
}

/// One message for one client: its subscription id, timestamp, JSON.
type Outgoing = (u32, u64, Arc<Vec<u8>>);

struct Slot {
    subs: Mutex<Subscriptions>,
    tx: SyncSender<Outgoing>,
}

/// What every thread shares.
struct Hub {
    slots: Mutex<Vec<Arc<Slot>>>,
    counts: Counters,
    stop: AtomicBool,
    /// The server info and the advertisement, sent to each client first.
    hello: [String; 2],
}

impl Hub {
    fn subscription(slot: &Slot, ch: usize) -> Option<u32> {
        slot.subs.lock().map_or(None, |s| s.by_channel[ch])
    }

    /// Queues `p` for every client subscribed to its channel (made JSON once, and only when one
    /// is); a full queue drops it.
    fn publish(&self, p: &Payload) {
        let ch = p.channel();
        let Ok(slots) = self.slots.lock() else { return };
        if !slots.iter().any(|slot| Self::subscription(slot, ch).is_some()) {
            return;
        }
        let Ok(json) = p.json() else { return };
        let h = p.header();
        let (json, ts) = (Arc::new(json), if h.sample_ns > 0 { h.sample_ns } else { h.sent_ns });
        for slot in slots.iter() {
            if let Some(sub) = Self::subscription(slot, ch) {
                match slot.tx.try_send((sub, ts, json.clone())) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        self.counts.dropped.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Disconnected(_)) => {}
                }
            }
        }
    }
}

/// A running drain thread.
struct Drain {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Result<()>>,
}

fn start_drain(prefix: &str, lockstep: bool, hub: Arc<Hub>) -> Result<Drain> {
    let stop = Arc::new(AtomicBool::new(false));
    let (flag, prefix) = (stop.clone(), prefix.to_string());
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<()>>();
    let thread = std::thread::Builder::new()
        .name("tct-live-drain".into())
        .spawn(move || {
            let ports = (|| -> Result<(Ipc, Vec<Box<dyn Tap>>)> {
                let ipc = Ipc::new(&prefix, "tct-foxglove")?;
                let taps = (0..CHANNELS.len()).map(|c| tap(&ipc, c)).collect::<Result<Vec<_>>>()?;
                Ok((ipc, taps))
            })();
            let (ipc, taps) = match ports {
                Ok(p) => {
                    let _ = ready_tx.send(Ok(()));
                    p
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return Ok(());
                }
            };
            let r = drain(&taps, lockstep, &hub, &flag);
            drop(taps);
            drop(ipc);
            r
        })
        .context("starting the live view's thread")?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(Drain { stop, thread }),
        Ok(Err(e)) => {
            let _ = thread.join();
            Err(e.context("the live view's iceoryx2 ports"))
        }
        Err(_) => bail!("the live view's thread ended before its ports were made"),
    }
}

fn drain(taps: &[Box<dyn Tap>], lockstep: bool, hub: &Hub, stop: &AtomicBool) -> Result<()> {
    while !stop.load(Ordering::Acquire) {
        for t in taps {
            let mut newest = None;
            while let Some(p) = t.next()? {
                if lockstep {
                    if newest.replace(p).is_some() {
                        hub.counts.skipped.fetch_add(1, Ordering::Relaxed);
                    }
                } else {
                    hub.publish(&p);
                }
            }
            if let Some(p) = newest {
                hub.publish(&p);
            }
        }
        std::thread::sleep(POLL);
    }
    Ok(())
}

/// The live view under way.
pub struct LiveView {
    options: LiveOptions,
    addr: SocketAddr,
    hub: Arc<Hub>,
    accept: Option<JoinHandle<()>>,
    drain: Option<Drain>,
}

impl LiveView {
    /// Listens on the options' address and starts taking messages off the services, before the
    /// graph starts.
    pub fn start(o: LiveOptions) -> Result<LiveView> {
        let listener = TcpListener::bind(o.addr).with_context(|| format!("--foxglove {}: cannot listen", o.addr))?;
        let addr = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let session = tct_interfaces::msg::now_ns().to_string();
        let hub = Arc::new(Hub {
            slots: Mutex::new(Vec::new()),
            counts: Counters::default(),
            stop: AtomicBool::new(false),
            hello: [protocol::server_info(&o.name, &o.metadata, &session), protocol::advertise()],
        });
        let h = hub.clone();
        let accept = std::thread::Builder::new()
            .name("tct-live-accept".into())
            .spawn(move || accept_all(&listener, &h))
            .context("starting the live view's acceptor")?;
        let drain = start_drain(&o.prefix, o.lockstep, hub.clone())?;
        Ok(LiveView { options: o, addr, hub, accept: Some(accept), drain: Some(drain) })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    fn stop_drain(&mut self) -> Result<()> {
        if let Some(d) = self.drain.take() {
            d.stop.store(true, Ordering::Release);
            d.thread.join().map_err(|_| anyhow::anyhow!("the live view's thread panicked"))??;
        }
        Ok(())
    }

    /// Stops taking messages (its iceoryx2 node goes): before the prefix is cleaned for a
    /// restart of the whole graph. Clients stay connected.
    pub fn pause(&mut self) -> Result<()> {
        self.stop_drain()
    }

    /// Takes messages again (after a restart of the whole graph).
    pub fn resume(&mut self) -> Result<()> {
        if self.drain.is_none() {
            self.drain = Some(start_drain(&self.options.prefix, self.options.lockstep, self.hub.clone())?);
        }
        Ok(())
    }

    /// Stops: the drain, then every client (closed), then the acceptor. Says what it served.
    pub fn stop(&mut self) -> Result<LiveReport> {
        let drained = self.stop_drain();
        self.hub.stop.store(true, Ordering::Release);
        if let Some(a) = self.accept.take() {
            a.join().map_err(|_| anyhow::anyhow!("the live view's acceptor panicked"))?;
        }
        drained?;
        let c = &self.hub.counts;
        let n = |a: &AtomicU64| a.load(Ordering::Relaxed);
        Ok(LiveReport {
            address: self.addr.to_string(),
            clients: n(&c.clients),
            refused_connections: n(&c.refused_connections),
            refused_origins: n(&c.refused_origins),
            messages_sent: n(&c.sent),
            dropped_slow_clients: n(&c.dropped),
            refused_requests: n(&c.refused_requests),
            skipped_lockstep: n(&c.skipped),
        })
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

/// Accepts connections until the hub stops, each served by a thread of its own; then waits for
/// them (each ends within its poll or its handshake timeout).
fn accept_all(listener: &TcpListener, hub: &Arc<Hub>) {
    let mut clients: Vec<JoinHandle<()>> = Vec::new();
    while !hub.stop.load(Ordering::Acquire) {
        match listener.accept() {
            Ok((stream, _)) => {
                let h = hub.clone();
                match std::thread::Builder::new().name("tct-live-client".into()).spawn(move || serve(stream, &h)) {
                    Ok(t) => clients.push(t),
                    Err(_) => {
                        hub.counts.refused_connections.fetch_add(1, Ordering::Relaxed);
                    }
                }
                clients.retain(|t| !t.is_finished());
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::Interrupted => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(100)),
        }
    }
    for t in clients {
        let _ = t.join();
    }
}

/// Whether the handshake `req` offers the Foxglove subprotocol.
fn offers_subprotocol(req: &HttpRequest) -> bool {
    req.headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == protocol::SUBPROTOCOL)
}

/// The first `Origin` header of `req` that is not in [`ALLOWED_ORIGINS`], if any.
fn foreign_origin(req: &HttpRequest) -> Option<&[u8]> {
    req.headers()
        .get_all("Origin")
        .iter()
        .map(HeaderValue::as_bytes)
        .find(|o| !ALLOWED_ORIGINS.iter().any(|a| a.as_bytes() == *o))
}

/// Logs a refused origin (the first [`LOGGED_ORIGINS`] of them), quoted and cut short: it is
/// what a web page sent.
fn log_refused_origin(origin: &[u8], refused_before: u64) {
    if refused_before < LOGGED_ORIGINS {
        let text: String = String::from_utf8_lossy(origin).chars().take(80).collect();
        let more = if refused_before + 1 == LOGGED_ORIGINS { " (further ones are only counted)" } else { "" };
        eprintln!("live view: refused a WebSocket from origin {text:?} (HTTP 403: not Foxglove's){more}");
    }
}

fn refusal(status: StatusCode, why: &str) -> ErrorResponse {
    let mut r = ErrorResponse::new(Some(format!("{why}\n")));
    *r.status_mut() = status;
    r
}

/// Serves one client: the handshake, the hello, then its requests and its subscriptions'
/// messages until it leaves, fails, or the hub stops.
fn serve(stream: TcpStream, hub: &Hub) {
    let counts = &hub.counts;
    let active = counts.active.fetch_add(1, Ordering::AcqRel) + 1;
    let _ = handshake_and_talk(stream, hub, active);
    counts.active.fetch_sub(1, Ordering::AcqRel);
}

/// The handshake, then [`talk`] until the client leaves; `None` where it ended early.
fn handshake_and_talk(stream: TcpStream, hub: &Hub, active: u64) -> Option<()> {
    let counts = &hub.counts;
    stream.set_nonblocking(false).ok()?;
    stream.set_nodelay(true).ok()?;
    stream.set_read_timeout(Some(HANDSHAKE_TIMEOUT)).ok()?;
    stream.set_write_timeout(Some(HANDSHAKE_TIMEOUT)).ok()?;
    let check = |req: &HttpRequest, mut resp: Response| -> Result<Response, ErrorResponse> {
        if let Some(origin) = foreign_origin(req) {
            log_refused_origin(origin, counts.refused_origins.fetch_add(1, Ordering::Relaxed));
            return Err(refusal(
                StatusCode::FORBIDDEN,
                &format!("a page of this origin may not watch the live view (allowed: {})", ALLOWED_ORIGINS.join(", ")),
            ));
        }
        if !offers_subprotocol(req) {
            return Err(refusal(
                StatusCode::BAD_REQUEST,
                &format!("this server speaks the Foxglove WebSocket protocol only: offer {}", protocol::SUBPROTOCOL),
            ));
        }
        if active > MAX_CLIENTS {
            return Err(refusal(
                StatusCode::SERVICE_UNAVAILABLE,
                &format!("{MAX_CLIENTS} clients are watching already"),
            ));
        }
        resp.headers_mut().insert("Sec-WebSocket-Protocol", HeaderValue::from_static(protocol::SUBPROTOCOL));
        Ok(resp)
    };
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE))
        .max_write_buffer_size(MAX_WRITE_BUFFER);
    let ws = match tungstenite::accept_hdr_with_config(stream, check, Some(config)) {
        Ok(ws) => ws,
        Err(_) => {
            counts.refused_connections.fetch_add(1, Ordering::Relaxed);
            return None;
        }
    };
    counts.clients.fetch_add(1, Ordering::Relaxed);
    ws.get_ref().set_read_timeout(Some(CLIENT_POLL)).ok()?;
    ws.get_ref().set_write_timeout(Some(WRITE_TIMEOUT)).ok()?;
    let (tx, rx) = std::sync::mpsc::sync_channel::<Outgoing>(CLIENT_QUEUE);
    let slot = Arc::new(Slot { subs: Mutex::new(Subscriptions::default()), tx });
    hub.slots.lock().ok()?.push(slot.clone());
    let _ = talk(ws, hub, &slot, &rx);
    if let Ok(mut s) = hub.slots.lock() {
        s.retain(|x| !Arc::ptr_eq(x, &slot));
    }
    Some(())
}

/// Whether a tungstenite error only means "nothing yet" (the read or write timed out).
fn would_block(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if matches!(io.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut))
}

fn talk(mut ws: WebSocket<TcpStream>, hub: &Hub, slot: &Slot, rx: &Receiver<Outgoing>) -> tungstenite::Result<()> {
    let counts = &hub.counts;
    for text in &hub.hello {
        ws.send(Message::text(text.as_str()))?;
    }
    loop {
        if hub.stop.load(Ordering::Acquire) {
            let _ = ws.close(None);
            let _ = ws.flush();
            return Ok(());
        }
        let request = match ws.read() {
            Ok(Message::Text(t)) => Some(protocol::parse_text(t.as_str())),
            Ok(Message::Binary(b)) => Some(protocol::parse_binary(&b)),
            Ok(Message::Close(_)) => {
                // tungstenite answers the close; flushing sends the answer.
                let _ = ws.flush();
                return Ok(());
            }
            Ok(_) => None,
            Err(e) if would_block(&e) => None,
            Err(e) => return Err(e),
        };
        if let Some(r) = request {
            let mut told = match &r {
                Request::Refused(why) => vec![why.clone()],
                _ => Vec::new(),
            };
            if let Ok(mut subs) = slot.subs.lock() {
                told.extend(subs.apply(&r));
            }
            for why in told {
                counts.refused_requests.fetch_add(1, Ordering::Relaxed);
                ws.write(Message::text(protocol::status(Level::Error, &why)))?;
            }
        }
        for (sub, ts, json) in rx.try_iter() {
            match ws.write(Message::binary(protocol::message_data(sub, ts, &json))) {
                Ok(()) => {
                    counts.sent.fetch_add(1, Ordering::Relaxed);
                }
                Err(tungstenite::Error::WriteBufferFull(_)) => {
                    counts.dropped.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) if would_block(&e) => {
                    counts.sent.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => return Err(e),
            }
        }
        match ws.flush() {
            Ok(()) => {}
            Err(e) if would_block(&e) => {}
            Err(e) => return Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(origins: &[&str]) -> HttpRequest {
        let mut b = tungstenite::http::Request::builder().uri("/");
        for o in origins {
            b = b.header("Origin", *o);
        }
        b.body(()).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Foxglove's web app, its desktop app (no origin, or `file://`) and programs may connect;
    /// any other page may not, a sandboxed one (`null`) nor a look-alike either.
    #[test]
    fn only_foxglove_origins_may_open_the_live_view() {
        for ok in [&[][..], &["https://app.foxglove.dev"], &["file://"]] {
            assert_eq!(foreign_origin(&request(ok)), None, "{ok:?}");
        }
        for bad in [
            "http://evil.example",
            "null",
            "http://app.foxglove.dev",
            "https://app.foxglove.dev.evil.example",
            "https://app.foxglove.dev:444",
            "http://127.0.0.1:8080",
            "",
        ] {
            assert_eq!(foreign_origin(&request(&[bad])), Some(bad.as_bytes()), "{bad:?}");
        }
        // One foreign origin among several is enough to refuse.
        let two = request(&["https://app.foxglove.dev", "http://evil.example"]);
        assert_eq!(foreign_origin(&two), Some(&b"http://evil.example"[..]));
    }
}
