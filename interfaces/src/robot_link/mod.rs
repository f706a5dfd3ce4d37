//! The robot link: the framed, versioned, checksummed binary protocol between the host (the
//! robot-gateway's hardware backend) and the robot (the Tabrizbot, or `tct robot-emulator`)
//! over TCP. The host drives it at 10 Hz: it sends a [`Command`], the robot answers at once with
//! a [`Report`] echoing the command's sequence number. `docs/robot-link.md` is the reference.
//!
//! Frame (all integers little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 2 | magic `0x54 0x52` ("TR") |
//! | 1 | version (1) |
//! | 1 | kind: 1 command (host → robot), 2 report (robot → host) |
//! | 4 | sequence number |
//! | 2 | payload length (8 for a command, 12 for a report) |
//! | n | payload |
//! | 4 | CRC-32 (IEEE) of everything after the magic up to the end of the payload |
//!
//! That is version 1, which authenticates nothing: loopback only, unless both ends are told
//! otherwise. Version 2 ([`auth`]) authenticates both ends and every frame with a key the robot
//! and the gateway share: a handshake over a nonce of each, then an HMAC-SHA256 tag instead of
//! the CRC, over a frame counter that only goes up.

/// First two bytes of every frame.
pub const MAGIC: [u8; 2] = [0x54, 0x52];
/// Protocol version.
pub const VERSION: u8 = 1;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 10;
/// Bytes after the payload.
pub const TRAILER_LEN: usize = 4;
/// Payload of a command.
pub const COMMAND_LEN: usize = 8;
/// Payload of a report.
pub const REPORT_LEN: usize = 12;
/// The link's period, ms (the paper's 10 Hz).
pub const LINK_PERIOD_MS: u64 = 100;

/// What the host asks the motors to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Mode {
    /// Motors off.
    Stop = 0,
    /// Both wheels at `velocity_mm_s` (the linear robot; Algorithm A1 drives both motors alike).
    Linear = 1,
    /// Each wheel at its own speed (differential drive).
    Wheels = 2,
}

/// Host → robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Command {
    /// Sequence number (the report echoes it).
    pub seq: u32,
    /// Mode.
    pub mode: Mode,
    /// Linear velocity, mm/s, positive right/forward.
    pub velocity_mm_s: i16,
    /// Left wheel, mm/s.
    pub left_mm_s: i16,
    /// Right wheel, mm/s.
    pub right_mm_s: i16,
}

/// Status bits of a report.
pub mod status {
    /// The motors are driving.
    pub const MOVING: u8 = 1;
    /// The robot's watchdog stopped the motors (no command in time).
    pub const WATCHDOG: u8 = 2;
    /// The robot is at its target (the emulator knows where the target is; the real robot
    /// leaves it 0).
    pub const AT_TARGET: u8 = 4;
}

/// Robot → host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Report {
    /// The sequence number of the command this answers.
    pub seq: u32,
    /// Right ultrasonic distance, mm (out of range reads as the maximum range).
    pub right_mm: u16,
    /// Left ultrasonic distance, mm.
    pub left_mm: u16,
    /// [`status`] bits.
    pub status: u8,
    /// Robot clock, ms.
    pub robot_ms: u32,
}

/// A decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// A command.
    Command(Command),
    /// A report.
    Report(Report),
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), the frame's checksum.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

impl Frame {
    /// The frame's kind byte, sequence number and payload.
    fn parts(&self) -> (u8, u32, Vec<u8>) {
        match *self {
            Frame::Command(c) => {
                let mut p = vec![c.mode as u8, 0];
                p.extend(c.velocity_mm_s.to_le_bytes());
                p.extend(c.left_mm_s.to_le_bytes());
                p.extend(c.right_mm_s.to_le_bytes());
                (1, c.seq, p)
            }
            Frame::Report(r) => {
                let mut p = Vec::with_capacity(REPORT_LEN);
                p.extend(r.right_mm.to_le_bytes());
                p.extend(r.left_mm.to_le_bytes());
                p.extend([r.status, 0, 0, 0]);
                p.extend(r.robot_ms.to_le_bytes());
                (2, r.seq, p)
            }
        }
    }

    /// The frame's bytes (version 1).
    pub fn encode(&self) -> Vec<u8> {
        let (kind, seq, payload) = self.parts();
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + TRAILER_LEN);
        out.extend(MAGIC);
        out.push(VERSION);
        out.push(kind);
        out.extend(seq.to_le_bytes());
        out.extend((payload.len() as u16).to_le_bytes());
        out.extend(&payload);
        let crc = crc32(&out[2..]);
        out.extend(crc.to_le_bytes());
        out
    }
}

/// Why bytes were thrown away.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct DecodeStats {
    /// Frames decoded.
    pub frames: u64,
    /// Bytes skipped while looking for a frame start.
    pub skipped_bytes: u64,
    /// Frames of another protocol version.
    pub bad_version: u64,
    /// Frames of an unknown kind or a payload length that does not fit the kind.
    pub bad_header: u64,
    /// Frames whose checksum did not match.
    pub bad_checksum: u64,
    /// Version 2: frames whose tag did not match the connection's key, or whose frame counter
    /// did not go past the last one accepted (a replay).
    #[serde(default)]
    pub bad_tag: u64,
}

impl DecodeStats {
    /// The sum of two counts: the decoder of each connection starts from zero, and the link
    /// reports the whole run.
    pub fn plus(&self, o: &DecodeStats) -> DecodeStats {
        DecodeStats {
            frames: self.frames + o.frames,
            skipped_bytes: self.skipped_bytes + o.skipped_bytes,
            bad_version: self.bad_version + o.bad_version,
            bad_header: self.bad_header + o.bad_header,
            bad_checksum: self.bad_checksum + o.bad_checksum,
            bad_tag: self.bad_tag + o.bad_tag,
        }
    }

    /// Frames refused for any reason.
    pub fn rejected(&self) -> u64 {
        self.bad_version + self.bad_header + self.bad_checksum + self.bad_tag
    }
}

/// A streaming decoder: feed it the bytes as they come, take frames out. Anything that is not a
/// valid frame is counted and skipped one byte at a time until the next valid frame, so a
/// truncated, corrupted or foreign frame never hides the frames after it.
///
/// A decoder made with [`Decoder::keyed`] takes version 2 frames only, each with a tag of the
/// connection's key and a frame counter past the last one accepted; `default()` takes version 1.
#[derive(Debug, Clone, Default)]
pub struct Decoder {
    buf: Vec<u8>,
    /// What was decoded and thrown away so far.
    pub stats: DecodeStats,
    opener: Option<auth::Opener>,
}

impl Decoder {
    /// A decoder of version 2 frames, authenticated by `opener` (from the handshake).
    pub fn keyed(opener: auth::Opener) -> Decoder {
        Decoder { opener: Some(opener), ..Decoder::default() }
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes waiting for the rest of their frame.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    fn skip(&mut self) {
        self.buf.drain(..1);
    }

    /// The next complete frame, if any.
    pub fn next_frame(&mut self) -> Option<Frame> {
        let (version, header, trailer) = match self.opener {
            Some(_) => (auth::VERSION, auth::HEADER_LEN, auth::TAG_LEN),
            None => (VERSION, HEADER_LEN, TRAILER_LEN),
        };
        loop {
            if self.buf.len() < 2 {
                return None;
            }
            if self.buf[..2] != MAGIC {
                self.stats.skipped_bytes += 1;
                self.skip();
                continue;
            }
            if self.buf.len() < header {
                return None;
            }
            let kind = self.buf[3];
            let len = u16::from_le_bytes([self.buf[header - 2], self.buf[header - 1]]) as usize;
            if self.buf[2] != version {
                self.stats.bad_version += 1;
                self.skip();
                continue;
            }
            let expected = match kind {
                1 => COMMAND_LEN,
                2 => REPORT_LEN,
                _ => 0,
            };
            if expected == 0 || len != expected {
                self.stats.bad_header += 1;
                self.skip();
                continue;
            }
            let total = header + len + trailer;
            if self.buf.len() < total {
                return None;
            }
            let body = &self.buf[2..header + len];
            let trail = &self.buf[header + len..total];
            match &mut self.opener {
                Some(opener) => {
                    let counter = u32::from_le_bytes([self.buf[8], self.buf[9], self.buf[10], self.buf[11]]);
                    if !opener.open(body, counter, trail) {
                        self.stats.bad_tag += 1;
                        self.skip();
                        continue;
                    }
                }
                None => {
                    if crc32(body).to_le_bytes() != trail {
                        self.stats.bad_checksum += 1;
                        self.skip();
                        continue;
                    }
                }
            }
            let seq = u32::from_le_bytes([self.buf[4], self.buf[5], self.buf[6], self.buf[7]]);
            let frame = parse(kind, seq, &self.buf[header..header + len]);
            self.buf.drain(..total);
            self.stats.frames += 1;
            return Some(frame);
        }
    }
}

/// A command (`kind` 1) or a report (2) from its checked payload.
fn parse(kind: u8, seq: u32, p: &[u8]) -> Frame {
    let i16_at = |i: usize| i16::from_le_bytes([p[i], p[i + 1]]);
    let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
    if kind == 1 {
        let mode = match p[0] {
            1 => Mode::Linear,
            2 => Mode::Wheels,
            // An unknown mode is read as the safe one.
            _ => Mode::Stop,
        };
        Frame::Command(Command { seq, mode, velocity_mm_s: i16_at(2), left_mm_s: i16_at(4), right_mm_s: i16_at(6) })
    } else {
        Frame::Report(Report {
            seq,
            right_mm: u16_at(0),
            left_mm: u16_at(2),
            status: p[4],
            robot_ms: u32::from_le_bytes([p[8], p[9], p[10], p[11]]),
        })
    }
}

/// What a connection sends with: version 1 frames, or version 2 sealed with the connection's
/// key.
#[derive(Debug)]
pub enum Encoder {
    /// Version 1 (CRC-32, no authentication).
    Plain,
    /// Version 2, from the handshake.
    Sealed(auth::Sealer),
}

impl Encoder {
    /// The frame's bytes.
    pub fn encode(&mut self, f: &Frame) -> Vec<u8> {
        match self {
            Encoder::Plain => f.encode(),
            Encoder::Sealed(s) => s.seal(f),
        }
    }
}

pub mod auth;

#[cfg(test)]
mod tests;
