//! The command line of `tct`: the subcommands, each with its options and its `run` in
//! [`crate::commands`].

use crate::commands;
use crate::commands::bench::BenchCommand;
use crate::commands::experiment::ExperimentArgs;
use crate::commands::launch::LaunchArgs;
use crate::commands::merge_hosts::MergeHostsArgs;
use crate::commands::monitor::MonitorArgs;
use crate::commands::neuron::NeuronArgs;
use crate::commands::record::RecordCommand;
use crate::commands::summary::SummaryArgs;
use crate::commands::table5::Table5Args;
use crate::commands::tls_certs::TlsCertsArgs;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The TCT robot pipeline: a spiking thalamo-cortico-thalamic brain that learns to catch a
/// target by dopamine-modulated STDP.
#[derive(Debug, Parser)]
#[command(name = "tct", version)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate the untrained brain, train it (in the linear world, or --world diff-drive),
    /// evaluate it again and evaluate a direction control, in one process; print a table beside
    /// the paper's figures.
    Experiment(Box<ExperimentArgs>),
    /// Run the five-process pipeline over iceoryx2 from a graph file: train and evaluate
    /// (lockstep clock) or drive the robot in real time (wall clock); print the result and the
    /// latency/deadline report.
    Launch(Box<LaunchArgs>),
    /// Watch a running graph over zenoh (alive processes, cycle rate, latency, misses, the
    /// brain's weights and rates, the robot); read-only.
    Monitor(MonitorArgs),
    /// Make the certificates for mutual TLS between bridges and monitors (docs/zenoh-security.md):
    /// a CA, a bridge certificate (CN tct-bridge) and a monitor certificate (CN tct-monitor).
    TlsCerts(TlsCertsArgs),
    /// Benchmarks: `tct bench latency` measures a raw iceoryx2 ping-pong and the pipeline's
    /// per-hop and end-to-end latency on one host in one run; `tct bench cross-host` the hops
    /// that cross hosts next to a raw zenoh ping-pong between the bridges.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// A TCP server that behaves like the Tabrizbot's firmware (Algorithm A1): ultrasonic
    /// sensors, motors, watchdog, and injectable link faults; runs until Ctrl-C (the same as
    /// the `robot-emulator` binary).
    RobotEmulator(robot_emulator::EmulatorArgs),
    /// Make a key for the robot link (32 random bytes in a new file only its owner may read):
    /// give it to the robot and to `tct launch --robot-key`, and the link authenticates the robot
    /// and every frame (docs/robot-link.md, version 2).
    RobotKey(commands::robot_key::RobotKeyArgs),
    /// The paper's Table V: a trained brain drives the emulated robot through the hardware
    /// gateway to targets 20/30/40 cm away on the right and on the left.
    Table5(Box<Table5Args>),
    /// Simulate one Izhikevich neuron at a constant current with the brain's own integration
    /// code; print its spike times in ms, one per line.
    Neuron(NeuronArgs),
    /// List the runs kept under runs/ (each `tct experiment` and `tct launch` keeps its report,
    /// trained brain and configuration there unless --no-save): when, which command and seed,
    /// how it ended, its result.
    Runs(commands::runs::RunsArgs),
    /// Recordings of `tct launch --record FILE.mcap`: `tct record info FILE` checks one and says
    /// what it holds.
    #[command(subcommand)]
    Record(RecordCommand),
    /// Print one Markdown table over several `experiment --json` reports (e.g. ten seeds);
    /// with --figures, also the reduction per seed with its confidence interval as a figure.
    Summary(SummaryArgs),
    /// Draw the paper's figures (Figs. 6-10) and the learning curve, catch times and latency as
    /// PNG and SVG from a report, a run directory, or a recording (FILE.mcap).
    Figures(commands::figures::FiguresArgs),
    /// One experiment table from the `tct launch --host ... --report` files of every host of a
    /// graph across hosts (the gateway's host has the world, the brain's host the weights).
    MergeHosts(MergeHostsArgs),
}

/// Runs the command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let done = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    match cli.command {
        Command::Experiment(a) => commands::experiment::run(*a),
        Command::Launch(a) => commands::launch::run(*a),
        Command::Monitor(a) => done(commands::monitor::run(a)),
        Command::TlsCerts(a) => done(commands::tls_certs::run(a)),
        Command::Bench(c) => done(commands::bench::run(c)),
        Command::RobotEmulator(a) => done(commands::robot_emulator::run(a)),
        Command::RobotKey(a) => done(commands::robot_key::run(a)),
        Command::Table5(a) => done(commands::table5::run(*a)),
        Command::Neuron(a) => done(commands::neuron::run(a)),
        Command::Summary(a) => done(commands::summary::run(a)),
        Command::Figures(a) => done(commands::figures::run(a)),
        Command::Record(c) => done(commands::record::run(c)),
        Command::Runs(a) => done(commands::runs::run(a)),
        Command::MergeHosts(a) => done(commands::merge_hosts::run(a)),
    }
}

/// The `tct launch` options of a command line as a run directory's index keeps it (`--resume`).
pub fn launch_args_of(argv: &[String]) -> anyhow::Result<LaunchArgs> {
    match Cli::try_parse_from(argv)?.command {
        Command::Launch(a) => Ok(*a),
        _ => anyhow::bail!("not a `tct launch` command line: {}", argv.join(" ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_well_formed() {
        Cli::command().debug_assert();
    }

    /// Every subcommand (and `bench`'s own) with the path that reaches it.
    fn subcommands(cmd: &clap::Command, path: Vec<String>, out: &mut Vec<(Vec<String>, clap::Command)>) {
        for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
            let mut p = path.clone();
            p.push(sub.get_name().to_string());
            out.push((p.clone(), sub.clone()));
            subcommands(sub, p, out);
        }
    }

    /// `tct <sub> --help` renders for every subcommand and names every option it takes.
    #[test]
    fn every_subcommand_has_help_naming_its_options() {
        let mut subs = Vec::new();
        subcommands(&Cli::command(), Vec::new(), &mut subs);
        let names: Vec<String> = subs.iter().map(|(p, _)| p.join(" ")).collect();
        for expected in ["experiment", "launch", "bench latency", "bench cross-host", "robot-emulator", "merge-hosts"] {
            assert!(names.iter().any(|n| n == expected), "no `tct {expected}` in {names:?}");
        }
        for (path, sub) in &subs {
            let mut argv = vec!["tct".to_string()];
            argv.extend(path.iter().cloned());
            argv.push("--help".into());
            let err = Cli::try_parse_from(&argv).expect_err("--help stops the parse");
            assert_eq!(err.kind(), clap::error::ErrorKind::DisplayHelp, "{argv:?}");
            let help = err.render().to_string();
            assert!(help.contains("Usage:"), "{argv:?}:\n{help}");
            if sub.has_subcommands() {
                for s in sub.get_subcommands().filter(|s| !s.is_hide_set()) {
                    assert!(help.contains(s.get_name()), "{argv:?} does not name {}:\n{help}", s.get_name());
                }
                continue;
            }
            for arg in sub.get_arguments().filter(|a| !a.is_hide_set()) {
                let named = match (arg.get_long(), arg.get_value_names()) {
                    (Some(long), _) => format!("--{long}"),
                    (None, Some(names)) => names[0].to_string(),
                    (None, None) => arg.get_id().as_str().to_uppercase(),
                };
                assert!(help.contains(&named), "{argv:?} does not name {named}:\n{help}");
                let doc = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
                assert!(!doc.trim().is_empty(), "{argv:?}: {named} has no help text");
            }
        }
    }

    /// The help texts issue 18 found wrong say what the options do.
    #[test]
    fn help_texts_say_what_the_options_do() {
        let help = |argv: &[&str]| {
            let mut all = vec!["tct"];
            all.extend(argv);
            all.push("--help");
            Cli::try_parse_from(&all).expect_err("help").render().to_string()
        };
        let bench = help(&[]);
        assert!(bench.contains("cross-host"), "{bench}");
        let launch = help(&["launch"]);
        assert!(!launch.contains("simulated linear world"), "{launch}");
        assert!(launch.contains("diff-drive"), "{launch}");
        assert!(launch.contains("real time on the wall clock"), "{launch}");
        assert!(launch.contains("[default: 12000 with the lockstep clock"), "{launch}");
        assert!(launch.contains("[default: 1000 with the wall clock"), "{launch}");
        let neuron = help(&["neuron"]);
        assert!(neuron.contains("mV/ms"), "{neuron}");
    }
}
