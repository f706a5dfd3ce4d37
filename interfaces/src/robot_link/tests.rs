//! Properties of the frame decoder over many random streams (seeded, so a failure repeats).

use super::*;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn random_frame(rng: &mut impl Rng) -> Frame {
    if rng.random::<bool>() {
        let mode = [Mode::Stop, Mode::Linear, Mode::Wheels][rng.random_range(0..3)];
        Frame::Command(Command {
            seq: rng.random(),
            mode,
            velocity_mm_s: rng.random(),
            left_mm_s: rng.random(),
            right_mm_s: rng.random(),
        })
    } else {
        Frame::Report(Report {
            seq: rng.random(),
            right_mm: rng.random(),
            left_mm: rng.random(),
            status: rng.random::<u8>() & 7,
            robot_ms: rng.random(),
        })
    }
}

/// Feeds `bytes` in random chunks and collects every frame.
fn decode_chunked(bytes: &[u8], rng: &mut impl Rng) -> (Vec<Frame>, DecodeStats) {
    let mut d = Decoder::default();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let n = rng.random_range(1..=40).min(bytes.len() - i);
        d.push(&bytes[i..i + n]);
        i += n;
        while let Some(f) = d.next_frame() {
            out.push(f);
        }
    }
    (out, d.stats)
}

#[test]
fn every_frame_round_trips_whatever_the_chunking() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    for _ in 0..2000 {
        let frames: Vec<Frame> = (0..rng.random_range(1..20)).map(|_| random_frame(&mut rng)).collect();
        let bytes: Vec<u8> = frames.iter().flat_map(Frame::encode).collect();
        let (got, stats) = decode_chunked(&bytes, &mut rng);
        assert_eq!(got, frames);
        assert_eq!(stats.rejected() + stats.skipped_bytes, 0);
    }
}

#[test]
fn damaged_frames_are_counted_and_skipped_and_the_good_ones_survive() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    for case in 0..20_000 {
        let mut bytes = Vec::new();
        let mut good = Vec::new();
        let mut damaged = 0u64;
        for _ in 0..rng.random_range(1..15) {
            let f = random_frame(&mut rng);
            let mut b = f.encode();
            match rng.random_range(0..6) {
                // Intact.
                0 | 1 => good.push(f),
                // One flipped bit anywhere: CRC-32 catches every single-bit error.
                2 => {
                    let i = rng.random_range(0..b.len());
                    b[i] ^= 1 << rng.random_range(0..8);
                    damaged += 1;
                }
                // Truncated: the frame stops early and the next one starts. It loses at least
                // five bytes: a frame missing only k ≤ 4 bytes of its CRC is accepted, intact,
                // when the next k bytes happen to equal them (probability 2^-8k), and the next
                // frame then loses those bytes; no byte-stream framing can tell that case from
                // a complete frame (docs/robot-link.md).
                3 => {
                    b.truncate(rng.random_range(1..b.len() - 4));
                    damaged += 1;
                }
                // Another protocol version.
                4 => {
                    b[2] = rng.random_range(2..=255);
                    let crc = crc32(&b[2..b.len() - 4]);
                    let n = b.len();
                    b[n - 4..].copy_from_slice(&crc.to_le_bytes());
                    damaged += 1;
                }
                // Garbage before the frame.
                _ => {
                    let junk: Vec<u8> = (0..rng.random_range(1..50)).map(|_| rng.random()).collect();
                    bytes.extend(junk);
                    good.push(f);
                }
            }
            bytes.extend(b);
        }
        // A truncated frame at the very end waits for bytes that never come; close the stream
        // with one good frame so every damaged frame has been decided on.
        let last = random_frame(&mut rng);
        bytes.extend(last.encode());
        good.push(last);
        let (got, stats) = decode_chunked(&bytes, &mut rng);
        // Random garbage could in principle contain a valid frame (probability ~2^-32 per
        // position); the good frames must come out, in order, as a subsequence.
        let mut it = got.iter();
        for g in &good {
            assert!(it.any(|x| x == g), "case {case}: lost {g:?}");
        }
        assert_eq!(got.len(), good.len(), "case {case}: extra frames");
        assert!(stats.rejected() + stats.skipped_bytes >= damaged.min(1), "case {case}: {stats:?}");
    }
}

#[test]
fn pure_noise_never_panics_and_yields_nothing() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut d = Decoder::default();
    let mut frames = 0;
    for _ in 0..200 {
        let junk: Vec<u8> = (0..rng.random_range(0..500)).map(|_| rng.random()).collect();
        d.push(&junk);
        while d.next_frame().is_some() {
            frames += 1;
        }
    }
    assert_eq!(frames, 0);
    assert!(d.stats.skipped_bytes > 40_000, "{:?}", d.stats);
    // The buffer never holds more than one frame's worth of undecided bytes.
    assert!(d.pending() < HEADER_LEN + REPORT_LEN + TRAILER_LEN, "{}", d.pending());
}

#[test]
fn wire_format_is_pinned() {
    let b = Frame::Command(Command { seq: 7, mode: Mode::Linear, velocity_mm_s: -120, left_mm_s: 0, right_mm_s: 0 })
        .encode();
    assert_eq!(&b[..10], &[0x54, 0x52, 1, 1, 7, 0, 0, 0, 8, 0]);
    assert_eq!(&b[10..14], &[1, 0, 0x88, 0xFF]);
    assert_eq!(b.len(), 22);
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}
