//! Recordings of a run: every message the graph's services carry, into one MCAP file
//! (`tct launch --record FILE.mcap`), and what reads them back (`tct record info`).
//!
//! Each service is one MCAP channel, `/tct/<key>`, whose messages are JSON (`json` encoding)
//! with a JSON Schema (`jsonschema`): what Foxglove and the `mcap` Python package decode without
//! our code. An `f32` field is written as the exact decimal of its value, so a reader that parses
//! it as a double and rounds it to single precision gets the same bits back. A message's MCAP
//! sequence is its cycle, its publish time its header's `sent_ns`, its log time its header's
//! `sample_ns` (every message of a cycle shares it) where it has one.
//!
//! - [`channels`]: the channels, their schemas, a message as JSON.
//! - [`recorder`]: the launcher's recorder: a thread that takes the messages off iceoryx2, and
//!   one that writes them, so that the pipeline never waits on the disk.
//! - [`traces`]: a recording's trained catches, for the figures (sensor readings, spikes).
//! - [`taps`]: the launcher's subscribers of the services (the recorder's and the live view's).
//! - [`in_process`]: `tct experiment --record`, the in-process experiment's cycles as messages.
//! - [`replay`]: a recording's robot states for the replay backend, and the replay's verdict.
//! - [`read`]: a recording read back: its channels, counts, time span and configuration;
//!   refused with a clear message when it is truncated or corrupt.

pub mod channels;
pub mod in_process;
pub mod read;
pub mod recorder;
pub mod replay;
pub mod taps;
pub mod traces;

pub use channels::{CHANNELS, Channel};
pub use recorder::{RecordOptions, RecordReport, Recorder};

/// The MCAP profile of our recordings (none of the well-known ones: our own JSON messages).
pub const PROFILE: &str = "";

/// Name of the metadata record that describes the run (written first).
pub const RUN_METADATA: &str = "tct.run";

/// Name of the metadata record with the recorder's counts (written last).
pub const RECORD_METADATA: &str = "tct.record";

/// Attachment: the experiment configuration the processes read (TOML).
pub const CONFIG_ATTACHMENT: &str = "config.toml";

/// Attachment: the run's report (JSON, as `--report` writes it).
pub const REPORT_ATTACHMENT: &str = "report.json";
