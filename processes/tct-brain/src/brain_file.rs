//! Saved brains: the wiring, neuron parameters and weights of a trained network.
//!
//! # Format (version 1)
//! All integers little-endian.
//! ```text
//! magic    8 bytes  "TCTBRAIN"
//! version  u32      1
//! body_len u64
//! body     body_len bytes:
//!   meta_len u32, meta (UTF-8 JSON, free-form provenance: seed, training length, config;
//!                       `plastic_s`, the plastic training so far, continues a learning-rate
//!                       schedule when the brain is trained further)
//!   n_neurons u32, n_synapses u32, n_excitatory u32
//!   params   n_neurons × (a, b, c, d) f32
//!   row_start (n_neurons + 1) × u32, plastic_end n_neurons × u32
//!   post     n_synapses × u16, weight n_synapses × f32
//! sha256   32 bytes over magic, version, body_len and body
//! ```
//! Dynamic state (membrane potentials, traces, eligibility) is not saved: a brain file is what
//! was learned. Loading checks the checksum first, then that the content is a network this build
//! can run (1090 neurons, consistent rows, finite weights within bounds).

use crate::brain::{Brain, BrainConfig};
use crate::connectivity::{MAX_SYNAPSES, Synapses};
use crate::error::{BrainError, BrainFileProblem};
use crate::neuron::IzhikevichParams;
use sha2::{Digest, Sha256};
use std::path::Path;
use tct_interfaces::N_NEURONS;

const MAGIC: &[u8; 8] = b"TCTBRAIN";
/// Format version this build writes and reads.
pub const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 8;
/// Key of the plastic training so far in a file's provenance.
const PLASTIC_S: &str = "plastic_s";

/// A brain as stored on disk.
#[derive(Debug, Clone, PartialEq)]
pub struct BrainFile {
    /// Free-form provenance (JSON text).
    pub meta: String,
    /// Neuron parameters by index.
    pub params: Vec<IzhikevichParams>,
    /// Wiring and weights.
    pub synapses: Synapses,
}

impl BrainFile {
    /// Serialises to bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let s = &self.synapses;
        let mut body = Vec::new();
        body.extend((self.meta.len() as u32).to_le_bytes());
        body.extend(self.meta.as_bytes());
        for x in [self.params.len(), s.len(), s.n_excitatory] {
            body.extend((x as u32).to_le_bytes());
        }
        for p in &self.params {
            for x in [p.a, p.b, p.c, p.d] {
                body.extend(x.to_le_bytes());
            }
        }
        s.row_start.iter().chain(&s.plastic_end).for_each(|x| body.extend(x.to_le_bytes()));
        s.post.iter().for_each(|x| body.extend(x.to_le_bytes()));
        s.weight.iter().for_each(|x| body.extend(x.to_le_bytes()));
        let mut out = Vec::with_capacity(HEADER + body.len() + 32);
        out.extend(MAGIC);
        out.extend(VERSION.to_le_bytes());
        out.extend((body.len() as u64).to_le_bytes());
        out.extend(&body);
        let sum = Sha256::digest(&out);
        out.extend(sum);
        out
    }

    /// Parses bytes, checking magic, version, length, checksum and content.
    pub fn from_bytes(bytes: &[u8], w_max_mv: f32) -> Result<BrainFile, BrainFileProblem> {
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(if bytes.len() < 8 && MAGIC.starts_with(bytes) {
                BrainFileProblem::Truncated { expected: HEADER as u64 + 32, found: bytes.len() as u64 }
            } else {
                BrainFileProblem::BadMagic
            });
        }
        if bytes.len() < HEADER {
            return Err(BrainFileProblem::Truncated { expected: HEADER as u64 + 32, found: bytes.len() as u64 });
        }
        let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if version != VERSION {
            return Err(BrainFileProblem::UnsupportedVersion { found: version, supported: VERSION });
        }
        let mut len8 = [0u8; 8];
        len8.copy_from_slice(&bytes[12..20]);
        let body_len = u64::from_le_bytes(len8);
        let expected = (HEADER as u64).saturating_add(body_len).saturating_add(32);
        if (bytes.len() as u64) < expected {
            return Err(BrainFileProblem::Truncated { expected, found: bytes.len() as u64 });
        }
        if (bytes.len() as u64) > expected {
            return Err(BrainFileProblem::Incompatible(format!(
                "{} trailing bytes after the checksum",
                bytes.len() as u64 - expected
            )));
        }
        let end = HEADER + body_len as usize;
        if Sha256::digest(&bytes[..end]).as_slice() != &bytes[end..] {
            return Err(BrainFileProblem::Checksum);
        }
        let file = parse_body(&bytes[HEADER..end])?;
        file.check_weights(w_max_mv)?;
        Ok(file)
    }

    fn check_weights(&self, w_max_mv: f32) -> Result<(), BrainFileProblem> {
        let s = &self.synapses;
        if let Some(k) = s.weight.iter().position(|w| !w.is_finite()) {
            return Err(BrainFileProblem::Incompatible(format!("weight {k} is not finite")));
        }
        if let Some(k) = s.weight.iter().take(s.n_excitatory).position(|w| !(0.0..=w_max_mv).contains(&w)) {
            return Err(BrainFileProblem::Incompatible(format!(
                "excitatory weight {k} = {} mV outside [0, {w_max_mv}]",
                s.weight[k]
            )));
        }
        if self.params.iter().any(|p| ![p.a, p.b, p.c, p.d].iter().all(|x| x.is_finite())) {
            return Err(BrainFileProblem::Incompatible("non-finite neuron parameter".into()));
        }
        Ok(())
    }

    /// Writes the file (through a temporary file and a rename, so a crash leaves no half file).
    pub fn save(&self, path: &Path) -> Result<(), BrainError> {
        let err = |e: std::io::Error| BrainError::File {
            path: path.display().to_string(),
            problem: BrainFileProblem::Io(e.to_string()),
        };
        // Beside the file, named after the whole file name and this process and save, so two
        // saves at once (`brain.1` and `brain.2`, two seeds' threads) never share it.
        static SAVES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = SAVES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.{}-{n}.tmp-brain", std::process::id()));
        let written = std::fs::write(&tmp, self.to_bytes()).and_then(|()| std::fs::rename(&tmp, path));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        written.map_err(err)
    }

    /// The file of `brain`, with the provenance `meta` (a JSON object) and the brain's plastic
    /// training so far added to it as `plastic_s`.
    pub fn of(brain: &Brain, mut meta: serde_json::Value) -> BrainFile {
        if let Some(m) = meta.as_object_mut() {
            m.insert(PLASTIC_S.into(), brain.trained_s().into());
        }
        BrainFile { meta: meta.to_string(), params: brain.neuron_params(), synapses: brain.synapses().clone() }
    }

    /// The plastic training the saved brain had had, s (its `plastic_s`; 0 when the provenance
    /// does not say).
    pub fn plastic_s(&self) -> f64 {
        let meta: Option<serde_json::Value> = serde_json::from_str(&self.meta).ok();
        meta.and_then(|m| m.get(PLASTIC_S)?.as_f64()).filter(|s| s.is_finite() && *s >= 0.0).unwrap_or(0.0)
    }

    /// The saved brain run with `cfg` and generator seed `seed`; further training continues its
    /// learning-rate schedule where it stopped.
    pub fn into_brain(self, cfg: BrainConfig, seed: u64) -> Result<Brain, BrainError> {
        let trained_s = self.plastic_s();
        let mut brain = Brain::from_parts(cfg, self.params, self.synapses, seed)?;
        brain.set_trained_s(trained_s);
        Ok(brain)
    }

    /// Reads and checks a file.
    pub fn load(path: &Path, w_max_mv: f32) -> Result<BrainFile, BrainError> {
        let file_err = |problem| BrainError::File { path: path.display().to_string(), problem };
        let bytes = std::fs::read(path).map_err(|e| file_err(BrainFileProblem::Io(e.to_string())))?;
        BrainFile::from_bytes(&bytes, w_max_mv).map_err(file_err)
    }
}

fn parse_body(body: &[u8]) -> Result<BrainFile, BrainFileProblem> {
    let malformed = || BrainFileProblem::Incompatible("malformed body".into());
    let mut r = Reader { b: body };
    let meta_len = r.u32().ok_or_else(malformed)? as usize;
    let meta = String::from_utf8(r.take(meta_len).ok_or_else(malformed)?.to_vec()).map_err(|_| malformed())?;
    let mut header = [0usize; 3];
    for h in &mut header {
        *h = r.u32().ok_or_else(malformed)? as usize;
    }
    let [n, m, n_exc] = header;
    if n != N_NEURONS {
        return Err(BrainFileProblem::Incompatible(format!("{n} neurons, this build runs {N_NEURONS}")));
    }
    if m > MAX_SYNAPSES {
        return Err(BrainFileProblem::Incompatible(format!("{m} synapses, this build holds at most {MAX_SYNAPSES}")));
    }
    let parse = |r: &mut Reader| -> Option<BrainFile> {
        let mut params = Vec::with_capacity(n);
        for _ in 0..n {
            params.push(IzhikevichParams { a: r.f32()?, b: r.f32()?, c: r.f32()?, d: r.f32()? });
        }
        let row_start = (0..=n).map(|_| r.u32()).collect::<Option<Vec<_>>>()?;
        let plastic_end = (0..n).map(|_| r.u32()).collect::<Option<Vec<_>>>()?;
        let post = (0..m).map(|_| r.u16()).collect::<Option<Vec<_>>>()?;
        let weight = (0..m).map(|_| r.f32()).collect::<Option<Vec<_>>>()?;
        if !r.b.is_empty() || !rows_consistent(&row_start, &plastic_end, &post, n_exc) {
            return None;
        }
        let synapses = Synapses::with_incoming(row_start, plastic_end, post, weight, n_exc);
        Some(BrainFile { meta: meta.clone(), params, synapses })
    };
    parse(&mut r).ok_or_else(malformed)
}

fn rows_consistent(row_start: &[u32], plastic_end: &[u32], post: &[u16], n_exc: usize) -> bool {
    let n = plastic_end.len();
    row_start.first() == Some(&0)
        && row_start.last().map(|&x| x as usize) == Some(post.len())
        && row_start.windows(2).all(|w| w[0] <= w[1])
        && (0..n).all(|i| row_start[i] <= plastic_end[i] && plastic_end[i] <= row_start[i + 1])
        && post.iter().all(|&j| (j as usize) < n)
        && n_exc <= post.len()
        // Plastic synapses must lie in the excitatory block (they index the eligibility arrays).
        && (0..n).all(|i| plastic_end[i] == row_start[i] || plastic_end[i] as usize <= n_exc)
}

struct Reader<'a> {
    b: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.b.len() < n {
            return None;
        }
        let (h, t) = self.b.split_at(n);
        self.b = t;
        Some(h)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take(4).map(|x| u32::from_le_bytes([x[0], x[1], x[2], x[3]]))
    }
    fn u16(&mut self) -> Option<u16> {
        self.take(2).map(|x| u16::from_le_bytes([x[0], x[1]]))
    }
    fn f32(&mut self) -> Option<f32> {
        self.u32().map(f32::from_bits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::connectivity::NetworkSpec;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn sample() -> BrainFile {
        let spec = NetworkSpec::default_spec();
        BrainFile {
            meta: r#"{"seed":1}"#.into(),
            params: spec.neuron_params(),
            synapses: Synapses::build(&spec, &mut Xoshiro256PlusPlus::seed_from_u64(1)),
        }
    }

    #[test]
    fn round_trips() {
        let f = sample();
        assert_eq!(BrainFile::from_bytes(&f.to_bytes(), 3.0), Ok(f));
    }

    #[test]
    fn every_truncation_is_a_clear_error() {
        let bytes = sample().to_bytes();
        for cut in [0, 3, 8, 15, 19, 20, 100, bytes.len() / 2, bytes.len() - 1] {
            let err = BrainFile::from_bytes(&bytes[..cut], 3.0).expect_err("truncated");
            assert!(matches!(err, BrainFileProblem::Truncated { .. }), "cut {cut}: {err}");
        }
    }

    #[test]
    fn corruption_anywhere_is_caught_by_the_checksum() {
        let bytes = sample().to_bytes();
        for at in [20, 25, 1000, bytes.len() / 2, bytes.len() - 40, bytes.len() - 1] {
            let mut b = bytes.clone();
            b[at] ^= 0x10;
            assert_eq!(BrainFile::from_bytes(&b, 3.0), Err(BrainFileProblem::Checksum), "flip at {at}");
        }
    }

    #[test]
    fn wrong_magic_and_version_are_named() {
        let mut b = sample().to_bytes();
        b[0] = b'X';
        assert_eq!(BrainFile::from_bytes(&b, 3.0), Err(BrainFileProblem::BadMagic));
        let mut b = sample().to_bytes();
        b[8] = 9;
        assert_eq!(
            BrainFile::from_bytes(&b, 3.0),
            Err(BrainFileProblem::UnsupportedVersion { found: 9, supported: 1 })
        );
        assert_eq!(BrainFile::from_bytes(b"hello world, not a brain", 3.0), Err(BrainFileProblem::BadMagic));
    }

    #[test]
    fn well_formed_but_incompatible_content_is_refused() {
        let mut f = sample();
        f.synapses.weight[0] = 7.0;
        let err = BrainFile::from_bytes(&f.to_bytes(), 3.0).expect_err("out of bounds");
        assert!(err.to_string().contains("outside"), "{err}");
        let mut f = sample();
        f.synapses.post[10] = 5000;
        assert!(matches!(BrainFile::from_bytes(&f.to_bytes(), 3.0), Err(BrainFileProblem::Incompatible(_))));
    }

    #[test]
    fn more_synapses_than_an_incoming_index_holds_are_refused_by_name() {
        let mut body = 0u32.to_le_bytes().to_vec(); // no metadata
        for x in [N_NEURONS, MAX_SYNAPSES + 1, 0] {
            body.extend((x as u32).to_le_bytes());
        }
        let err = parse_body(&body).expect_err("too many synapses");
        assert!(err.to_string().contains(&format!("{} synapses", MAX_SYNAPSES + 1)), "{err}");
    }
}
