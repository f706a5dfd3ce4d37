//! One module per `tct` subcommand: its options (a clap `Args` struct) and its `run`, which
//! checks the options, calls the library that does the work, and prints or writes the result.
//! [`common`] has the options more than one subcommand takes.

pub mod bench;
pub mod common;
pub mod experiment;
pub mod figures;
pub mod launch;
pub mod merge_hosts;
pub mod monitor;
pub mod neuron;
pub mod record;
pub mod robot_emulator;
pub mod robot_key;
pub mod runs;
pub mod seeds;
pub mod summary;
pub mod table5;
pub mod tls_certs;
