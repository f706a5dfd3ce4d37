//! Version 2 of the robot link: both ends and every frame authenticated with a key that the
//! robot and the gateway share (`docs/robot-link.md`, "Version 2").
//!
//! Frame (all integers little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 2 | magic `0x54 0x52` ("TR") |
//! | 1 | version (2) |
//! | 1 | kind: 1 command, 2 report, 3 challenge (robot → host), 4 response (host → robot) |
//! | 4 | sequence number |
//! | 4 | frame counter (each direction its own, up by one a frame, gaps accepted; 0 in the handshake) |
//! | 2 | payload length (8 command, 12 report, 16 challenge and response: a nonce) |
//! | n | payload |
//! | 32 | HMAC-SHA256 tag of everything after the magic up to the end of the payload |
//!
//! On a new connection the robot sends a challenge with a fresh random nonce `Nr`, tagged with
//! the key `K` under the label `challenge`; the host checks it and answers with its own nonce
//! `Nh`, tagged with `K` over `Nr` too (label `response`). From then on each direction has its
//! own key of the connection, `HMAC(K, "host to robot" ‖ Nr ‖ Nh)` and `HMAC(K, "robot to host" ‖
//! Nr ‖ Nh)`: a command or report is accepted only with a tag of its direction's key and a counter
//! above the last one accepted. The robot's first report (sequence number 0) confirms that it has
//! the key (a challenge can be recorded and replayed; that report cannot), and the host sends no
//! command before it. So a host without the key cannot drive the robot, a robot without it gets
//! no command and cannot feed the gateway readings, and no frame of one connection (or of the
//! same connection, earlier, or of the other direction) can be played again.

use super::{Frame, MAGIC};
use ring::hmac;
use ring::rand::{SecureRandom, SystemRandom};
use std::path::Path;

/// Protocol version of an authenticated frame.
pub const VERSION: u8 = 2;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 14;
/// Bytes after the payload: the HMAC-SHA256 tag.
pub const TAG_LEN: usize = 32;
/// Bytes of a nonce.
pub const NONCE_LEN: usize = 16;
/// Bytes of the shared key.
pub const KEY_LEN: usize = 32;
/// Bytes of a challenge or a response.
pub const HANDSHAKE_LEN: usize = HEADER_LEN + NONCE_LEN + TAG_LEN;

const KIND_CHALLENGE: u8 = 3;
const KIND_RESPONSE: u8 = 4;
const LABEL_CHALLENGE: &[u8] = b"tct robot link v2 challenge";
const LABEL_RESPONSE: &[u8] = b"tct robot link v2 response";
const LABEL_HOST_TO_ROBOT: &[u8] = b"tct robot link v2 host to robot";
const LABEL_ROBOT_TO_HOST: &[u8] = b"tct robot link v2 robot to host";

/// A key or a handshake that could not be used, in words for the user.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct AuthError(pub String);

fn err(s: impl Into<String>) -> AuthError {
    AuthError(s.into())
}

/// The key the robot and the gateway share: 32 random bytes, kept in a file as 64 hexadecimal
/// digits (`tct robot-key FILE`). Its `Debug` shows no byte of it.
#[derive(Clone, PartialEq, Eq)]
pub struct LinkKey([u8; KEY_LEN]);

impl std::fmt::Debug for LinkKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LinkKey(..)")
    }
}

impl LinkKey {
    /// A new key from the operating system's random source.
    pub fn generate() -> Result<LinkKey, AuthError> {
        let mut k = [0u8; KEY_LEN];
        SystemRandom::new().fill(&mut k).map_err(|_| err("the operating system's random source failed"))?;
        Ok(LinkKey(k))
    }

    /// The key as 64 hexadecimal digits.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// A key from 64 hexadecimal digits (white space around them ignored).
    pub fn from_hex(text: &str) -> Result<LinkKey, AuthError> {
        let t = text.trim();
        if t.len() != 2 * KEY_LEN || !t.bytes().all(|c| c.is_ascii_hexdigit()) {
            return Err(err(format!(
                "not a robot link key: it must be {} hexadecimal digits (`tct robot-key FILE` makes one)",
                2 * KEY_LEN
            )));
        }
        let mut k = [0u8; KEY_LEN];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).map_err(|e| err(e.to_string()))?;
        }
        Ok(LinkKey(k))
    }

    /// Reads a key file. Refused when other users may read it (like ssh's private keys): whoever
    /// has the key can drive the robot.
    pub fn load(path: &Path) -> Result<LinkKey, AuthError> {
        let shown = path.display();
        let meta = std::fs::metadata(path).map_err(|e| err(format!("robot link key {shown}: {e}")))?;
        if !meta.is_file() {
            return Err(err(format!("robot link key {shown}: not a file")));
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = meta.permissions().mode() & 0o777;
            if mode & 0o077 != 0 {
                return Err(err(format!(
                    "robot link key {shown} may be read by other users (mode {mode:03o}): whoever has it can drive \
                     the robot; `chmod 600 {shown}`"
                )));
            }
        }
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("robot link key {shown}: {e}")))?;
        LinkKey::from_hex(&text).map_err(|e| err(format!("robot link key {shown}: {e}")))
    }

    /// Writes the key to a new file that only its owner may read; an existing file is never
    /// overwritten (it may be the key a robot already has).
    pub fn write_new(&self, path: &Path) -> Result<(), AuthError> {
        use std::io::Write;
        let mut o = std::fs::OpenOptions::new();
        o.write(true).create_new(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            o.mode(0o600);
        }
        let shown = path.display();
        let mut f = o.open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                err(format!("{shown} exists: not overwritten (it may be the key a robot has); remove it first"))
            } else {
                err(format!("{shown}: {e}"))
            }
        })?;
        writeln!(f, "{}", self.to_hex()).and_then(|()| f.sync_all()).map_err(|e| err(format!("{shown}: {e}")))
    }

    fn hmac(&self) -> hmac::Key {
        hmac::Key::new(hmac::HMAC_SHA256, &self.0)
    }
}

fn nonce() -> Result<[u8; NONCE_LEN], AuthError> {
    let mut n = [0u8; NONCE_LEN];
    SystemRandom::new().fill(&mut n).map_err(|_| err("the operating system's random source failed"))?;
    Ok(n)
}

/// A version 2 frame: header, payload, tag of `key` over `prefix` then the bytes after the
/// magic.
fn frame(kind: u8, seq: u32, counter: u32, payload: &[u8], key: &hmac::Key, prefix: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + TAG_LEN);
    out.extend(MAGIC);
    out.push(VERSION);
    out.push(kind);
    out.extend(seq.to_le_bytes());
    out.extend(counter.to_le_bytes());
    out.extend((payload.len() as u16).to_le_bytes());
    out.extend(payload);
    let mut tag = hmac::Context::with_key(key);
    tag.update(prefix);
    tag.update(&out[2..]);
    out.extend(tag.sign().as_ref());
    out
}

/// The nonce of a handshake frame of `kind` whose tag is `key`'s over `prefix` and its bytes.
fn handshake_nonce(
    bytes: &[u8],
    kind: u8,
    key: &hmac::Key,
    prefix: &[u8],
    what: &str,
) -> Result<[u8; NONCE_LEN], AuthError> {
    if bytes.len() != HANDSHAKE_LEN || bytes[..2] != MAGIC {
        return Err(err(format!("the {what} is not a robot link frame")));
    }
    if bytes[2] != VERSION {
        return Err(err(format!(
            "the {what} is a version {} frame, not version {VERSION}: the other end has no key",
            bytes[2]
        )));
    }
    let len = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    if bytes[3] != kind || len != NONCE_LEN {
        return Err(err(format!("the {what} is not a {what} frame (kind {}, length {len})", bytes[3])));
    }
    let mut data = prefix.to_vec();
    data.extend(&bytes[2..HEADER_LEN + NONCE_LEN]);
    hmac::verify(key, &data, &bytes[HEADER_LEN + NONCE_LEN..]).map_err(|_| {
        err(format!(
            "the {what} is not signed with this key: the other end has another key (or the {what} was recorded \
                 from another connection)"
        ))
    })?;
    let mut n = [0u8; NONCE_LEN];
    n.copy_from_slice(&bytes[HEADER_LEN..HEADER_LEN + NONCE_LEN]);
    Ok(n)
}

/// Reads exactly `buf.len()` bytes within `limit` in all (not a limit a read: a peer that
/// trickles its bytes cannot hold the connection longer); `TimedOut` otherwise.
pub fn read_exact_within(
    stream: &mut std::net::TcpStream,
    buf: &mut [u8],
    limit: std::time::Duration,
) -> std::io::Result<()> {
    use std::io::Read;
    let deadline = std::time::Instant::now() + limit;
    let mut got = 0;
    while got < buf.len() {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Err(std::io::ErrorKind::TimedOut.into());
        }
        stream.set_read_timeout(Some(left))?;
        match stream.read(&mut buf[got..]) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// The two halves of an authenticated connection: what it sends with and what it accepts.
#[derive(Debug)]
pub struct Keys {
    /// Seals the frames this end sends.
    pub sealer: Sealer,
    /// Checks the frames it receives (give it to [`super::Decoder::keyed`]).
    pub opener: Opener,
}

/// The connection's keys, one a direction: `HMAC(K, label ‖ Nr ‖ Nh)`, so a frame sent one way
/// is no frame the other way.
fn connection(key: &LinkKey, nr: &[u8; NONCE_LEN], nh: &[u8; NONCE_LEN], host: bool) -> Keys {
    let derive = |label: &[u8]| {
        let mut data = label.to_vec();
        data.extend(nr);
        data.extend(nh);
        hmac::Key::new(hmac::HMAC_SHA256, hmac::sign(&key.hmac(), &data).as_ref())
    };
    let (to_robot, to_host) = (derive(LABEL_HOST_TO_ROBOT), derive(LABEL_ROBOT_TO_HOST));
    let (send, receive) = if host { (to_robot, to_host) } else { (to_host, to_robot) };
    Keys { sealer: Sealer { key: send, counter: 0 }, opener: Opener { key: receive, last: 0 } }
}

/// The robot's side of a handshake under way: the challenge it sent.
#[derive(Debug)]
pub struct Challenge {
    nonce: [u8; NONCE_LEN],
}

impl Challenge {
    /// The robot, on a new connection: the challenge to send first (a fresh nonce).
    pub fn new(key: &LinkKey) -> Result<(Challenge, Vec<u8>), AuthError> {
        let nonce = nonce()?;
        Ok((Challenge { nonce }, frame(KIND_CHALLENGE, 0, 0, &nonce, &key.hmac(), LABEL_CHALLENGE)))
    }

    /// The robot: checks the host's response (the first [`HANDSHAKE_LEN`] bytes it sent) and
    /// gives the connection's keys; refused unless the host has the key and answered this
    /// challenge.
    pub fn check_response(&self, key: &LinkKey, bytes: &[u8]) -> Result<Keys, AuthError> {
        let mut prefix = LABEL_RESPONSE.to_vec();
        prefix.extend(self.nonce);
        let nh = handshake_nonce(bytes, KIND_RESPONSE, &key.hmac(), &prefix, "response")?;
        Ok(connection(key, &self.nonce, &nh, false))
    }
}

/// The host: checks the robot's challenge (the first [`HANDSHAKE_LEN`] bytes it sent) and gives
/// the response to send and the connection's keys; refused unless the robot has the key.
pub fn respond(key: &LinkKey, challenge: &[u8]) -> Result<(Vec<u8>, Keys), AuthError> {
    let nr = handshake_nonce(challenge, KIND_CHALLENGE, &key.hmac(), LABEL_CHALLENGE, "challenge")?;
    let nh = nonce()?;
    let mut prefix = LABEL_RESPONSE.to_vec();
    prefix.extend(nr);
    let response = frame(KIND_RESPONSE, 0, 0, &nh, &key.hmac(), &prefix);
    Ok((response, connection(key, &nr, &nh, true)))
}

/// Seals the frames one end of a connection sends: each with the next frame counter.
#[derive(Debug)]
pub struct Sealer {
    key: hmac::Key,
    counter: u32,
}

impl Sealer {
    /// The frame's bytes, version 2.
    pub fn seal(&mut self, f: &Frame) -> Vec<u8> {
        // A connection would need 13 years at 10 Hz to run out. Then every frame repeats the
        // last counter, which the other end refuses: the link goes quiet and the robot stops
        // (its watchdog, the gateway's stale reading), rather than a counter used twice.
        self.counter = self.counter.saturating_add(1);
        let (kind, seq, payload) = f.parts();
        frame(kind, seq, self.counter, &payload, &self.key, &[])
    }
}

/// Checks the frames one end of a connection receives.
#[derive(Debug, Clone)]
pub struct Opener {
    key: hmac::Key,
    last: u32,
}

impl Opener {
    /// Whether `body` (the frame after the magic, up to the end of the payload) with frame
    /// counter `counter` carries `tag` of this connection, with a counter past the last one
    /// accepted; if so, the counter is the last one now.
    pub fn open(&mut self, body: &[u8], counter: u32, tag: &[u8]) -> bool {
        if counter <= self.last || hmac::verify(&self.key, body, tag).is_err() {
            return false;
        }
        self.last = counter;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Command, Decoder, Encoder, Mode, Report};
    use super::*;

    fn command(seq: u32) -> Frame {
        Frame::Command(Command { seq, mode: Mode::Linear, velocity_mm_s: 120, left_mm_s: 0, right_mm_s: 0 })
    }

    fn report(seq: u32) -> Frame {
        Frame::Report(Report { seq, right_mm: 300, left_mm: 800, status: 1, robot_ms: 42 })
    }

    /// A handshake between a robot and a host with these keys: (host keys, robot keys).
    fn handshake(robot: &LinkKey, host: &LinkKey) -> Result<(Keys, Keys), AuthError> {
        let (challenge, bytes) = Challenge::new(robot)?;
        let (response, host_keys) = respond(host, &bytes)?;
        let robot_keys = challenge.check_response(robot, &response)?;
        Ok((host_keys, robot_keys))
    }

    fn decode_all(d: &mut Decoder, bytes: &[u8]) -> Vec<Frame> {
        d.push(bytes);
        std::iter::from_fn(|| d.next_frame()).collect()
    }

    #[test]
    fn both_ends_with_the_key_talk_and_their_frames_are_version_2() {
        let key = LinkKey::generate().expect("key");
        let (host, robot) = handshake(&key, &key).expect("handshake");
        let (mut host_tx, mut robot_rx) = (Encoder::Sealed(host.sealer), Decoder::keyed(robot.opener));
        let (mut robot_tx, mut host_rx) = (Encoder::Sealed(robot.sealer), Decoder::keyed(host.opener));
        for seq in 1..50 {
            let b = host_tx.encode(&command(seq));
            assert_eq!((b[2], b.len()), (2, HEADER_LEN + 8 + TAG_LEN));
            assert_eq!(decode_all(&mut robot_rx, &b), [command(seq)]);
            assert_eq!(decode_all(&mut host_rx, &robot_tx.encode(&report(seq))), [report(seq)]);
        }
        assert_eq!(robot_rx.stats.rejected() + host_rx.stats.rejected(), 0);
    }

    #[test]
    fn a_host_or_robot_with_another_key_is_refused_at_the_handshake() {
        let (a, b) = (LinkKey::generate().expect("key"), LinkKey::generate().expect("key"));
        // The host checks the robot's challenge: a robot with another key (or a host that
        // answers on the robot's address) is found before any command goes out.
        let e = handshake(&a, &b).expect_err("another key");
        assert!(e.0.contains("challenge is not signed with this key"), "{e}");
        // A host that answers the challenge with another key (or none) is refused by the robot.
        let (challenge, _) = Challenge::new(&a).expect("challenge");
        let (forged, _) = respond(&b, &Challenge::new(&b).expect("challenge").1).expect("respond");
        let e = challenge.check_response(&a, &forged).expect_err("forged");
        assert!(e.0.contains("response is not signed with this key"), "{e}");
        // A version 1 command where the response should be: the host has no key.
        let mut v1 = command(1).encode();
        v1.resize(HANDSHAKE_LEN, 0);
        let e = challenge.check_response(&a, &v1).expect_err("version 1");
        assert!(e.0.contains("version 1") && e.0.contains("no key"), "{e}");
    }

    #[test]
    fn a_response_to_another_challenge_is_refused() {
        // A response recorded from an earlier connection (another robot nonce) is worthless.
        let key = LinkKey::generate().expect("key");
        let (_, earlier) = Challenge::new(&key).expect("challenge");
        let (recorded, _) = respond(&key, &earlier).expect("respond");
        let (now, _) = Challenge::new(&key).expect("challenge");
        assert!(now.check_response(&key, &recorded).is_err());
    }

    #[test]
    fn forged_tampered_and_replayed_frames_are_refused() {
        let key = LinkKey::generate().expect("key");
        let (host, robot) = handshake(&key, &key).expect("handshake");
        let mut tx = Encoder::Sealed(host.sealer);
        let mut rx = Decoder::keyed(robot.opener);
        let first = tx.encode(&command(1));
        assert_eq!(decode_all(&mut rx, &first), [command(1)]);
        // Played again: its counter is not past the last one accepted.
        assert!(decode_all(&mut rx, &first).is_empty());
        assert_eq!(rx.stats.bad_tag, 1);
        // Every single flipped bit after the magic is refused (the tag covers the header, the
        // counter and the payload; a flipped tag bit does not match).
        let b = tx.encode(&command(2));
        for i in 2..b.len() {
            for bit in 0..8 {
                let mut t = b.clone();
                t[i] ^= 1 << bit;
                let got = decode_all(&mut rx, &t);
                assert!(got.is_empty(), "byte {i} bit {bit}: {got:?}");
                // A flipped length leaves the decoder waiting for bytes that never come.
                rx.buf.clear();
            }
        }
        // The intact frame still goes through: nothing of the damaged ones was accepted.
        assert_eq!(decode_all(&mut rx, &b), [command(2)]);
        // A frame of another connection with the same key (its own nonces) is refused.
        let (other, _) = handshake(&key, &key).expect("handshake");
        let mut other_tx = Encoder::Sealed(other.sealer);
        for _ in 0..5 {
            other_tx.encode(&command(0));
        }
        assert!(decode_all(&mut rx, &other_tx.encode(&command(3))).is_empty());
        // A frame sent back to its sender (the other direction's key) is refused.
        let (host2, _) = handshake(&key, &key).expect("handshake");
        let (mut sent, mut back) = (Encoder::Sealed(host2.sealer), Decoder::keyed(host2.opener));
        assert!(decode_all(&mut back, &sent.encode(&command(1))).is_empty());
        assert_eq!(back.stats.bad_tag, 1);
        // A version 1 frame is not taken by a keyed decoder, nor a version 2 one by a plain one.
        assert!(decode_all(&mut rx, &command(4).encode()).is_empty());
        assert!(rx.stats.bad_version > 0);
        let mut plain = Decoder::default();
        assert!(decode_all(&mut plain, &tx.encode(&command(5))).is_empty());
        assert!(plain.stats.bad_version > 0);
    }

    #[test]
    fn a_lost_or_damaged_frame_does_not_stop_the_ones_after_it() {
        // Counters may skip (a frame lost or corrupted on the way), never go back.
        let key = LinkKey::generate().expect("key");
        let (host, robot) = handshake(&key, &key).expect("handshake");
        let mut tx = Encoder::Sealed(robot.sealer);
        let mut rx = Decoder::keyed(host.opener);
        let _lost = tx.encode(&report(1));
        let mut damaged = tx.encode(&report(2));
        damaged[20] ^= 4;
        let mut stream = damaged;
        stream.extend([0x54, 0x52, 0x02]);
        stream.extend(tx.encode(&report(3)));
        assert_eq!(decode_all(&mut rx, &stream), [report(3)]);
        assert!(rx.stats.bad_tag >= 1, "{:?}", rx.stats);
    }

    #[test]
    fn a_key_file_round_trips_and_is_refused_when_others_may_read_it() {
        let dir = std::env::temp_dir().join(format!("tct-link-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("robot.key");
        let _ = std::fs::remove_file(&path);
        let key = LinkKey::generate().expect("key");
        key.write_new(&path).expect("write");
        assert_eq!(LinkKey::load(&path).expect("load"), key);
        // Never overwritten.
        let e = LinkKey::generate().expect("key").write_new(&path).expect_err("exists");
        assert!(e.0.contains("not overwritten"), "{e}");
        assert_eq!(LinkKey::load(&path).expect("load"), key);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).expect("chmod");
            let e = LinkKey::load(&path).expect_err("readable by others");
            assert!(e.0.contains("mode 644") && e.0.contains("chmod 600"), "{e}");
        }
        std::fs::remove_dir_all(&dir).expect("clean");
        // Not a key: wrong length, not hexadecimal; the Debug form shows no byte.
        assert!(LinkKey::from_hex("abcd").is_err());
        assert!(LinkKey::from_hex(&"g".repeat(64)).is_err());
        assert_eq!(LinkKey::from_hex(&format!("  {}\n", key.to_hex())).expect("hex"), key);
        assert_eq!(format!("{key:?}"), "LinkKey(..)");
    }

    #[test]
    fn wire_format_is_pinned() {
        let key = LinkKey::from_hex(&"01".repeat(32)).expect("key");
        let (challenge, bytes) = Challenge::new(&key).expect("challenge");
        assert_eq!(&bytes[..14], &[0x54, 0x52, 2, 3, 0, 0, 0, 0, 0, 0, 0, 0, 16, 0]);
        assert_eq!(bytes.len(), HANDSHAKE_LEN);
        let (response, host) = respond(&key, &bytes).expect("respond");
        assert_eq!(&response[..4], &[0x54, 0x52, 2, 4]);
        let _ = challenge.check_response(&key, &response).expect("check");
        let mut sealer = host.sealer;
        let b = sealer.seal(&command(7));
        assert_eq!(&b[..14], &[0x54, 0x52, 2, 1, 7, 0, 0, 0, 1, 0, 0, 0, 8, 0]);
        assert_eq!(&b[14..18], &[1, 0, 120, 0]);
        let b = sealer.seal(&command(8));
        assert_eq!(&b[8..12], &[2, 0, 0, 0], "the counter goes up by one a frame");
        // The tag is HMAC-SHA256 (RFC 4231 test case 2).
        let k = hmac::Key::new(hmac::HMAC_SHA256, b"Jefe");
        let tag = hmac::sign(&k, b"what do ya want for nothing?");
        assert_eq!(&tag.as_ref()[..4], &[0x5b, 0xdc, 0xc1, 0x46]);
    }
}
