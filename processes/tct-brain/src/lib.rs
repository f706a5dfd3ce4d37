//! The TCT brain: 1090 Izhikevich neurons wired as the thalamo-cortico-thalamic loop of
//! Azimirad & Fattahi Sani (2019), learning by dopamine-modulated STDP.
//!
//! The model is pure code: no IPC, no threads, every random draw from a seed given through the
//! API, so the in-process experiment and the multi-process pipeline run the same computation.
//! Only [`process`] (the pipeline's tct-brain process) talks to other processes.
//!
//! # Layout
//! - [`neuron`]: the Izhikevich model and its one integration step (order documented there).
//! - [`connectivity`]: the network data file (decoded Table III) and the synapse lists.
//! - [`weights`]: weights with each excitatory synapse's eligibility beside its weight, and
//!   their upper bound.
//! - [`stdp`]: DA-modulated STDP with eligibility traces, updated exactly once per cycle (or per
//!   period of n cycles, an option), and its per-step reference.
//! - [`babbling`]: the random motor current into PY.
//! - [`brain`]: [`Brain`], one 16 ms cycle at a time.
//! - [`brains`]: which brain a cycle of the pipeline runs on (the one in training, frozen copies
//!   for the evaluations), and that cycle; [`pairing`]: joining a cycle's two inputs.
//! - [`brain_file`]: saving and loading a trained brain (versioned, checksummed).
//! - [`series`]: the training time series and the weight histogram.
//! - [`process`]: the tct-brain process of the pipeline: its command line and ports, the only
//!   part that does IPC.

#![warn(missing_docs)]

pub mod babbling;
pub mod brain;
pub mod brain_file;
pub mod brains;
pub mod connectivity;
pub mod error;
pub mod neuron;
pub mod pairing;
pub mod process;
pub mod rehearsal;
pub mod series;
pub mod stdp;
pub mod weights;

pub use babbling::BabblingConfig;
pub use brain::{Brain, BrainConfig, stream_seed};
pub use connectivity::{NetworkSpec, Synapses};
pub use error::{BrainError, BrainFileProblem};
pub use neuron::{IzhikevichParams, NeuronType};
pub use stdp::{Normalization, PlasticityConfig, RateSchedule};
