//! What the bridge of one host does, checked from its arguments before anything opens.

use crate::args::Args;
use anyhow::{Context, Result, bail};
use tct_interfaces::msg::ProcessKind;
use tct_interfaces::{services, zenoh_keys};
use tct_runtime::Clock;

/// What the bridge of one host does, from its arguments.
#[derive(Debug, Clone)]
pub struct Plan {
    /// This host's pipeline processes.
    pub local: Vec<ProcessKind>,
    /// Services to zenoh.
    pub export: Vec<&'static services::ServiceSpec>,
    /// The exports only monitors watch (`--watch-only`), by key: forwarded in batches.
    pub watched: Vec<&'static str>,
    /// Services from zenoh, with the number of local subscribers to wait for.
    pub import: Vec<(&'static services::ServiceSpec, usize)>,
    /// The producing host of each import, where `--import` names it (`SERVICE=N@HOST`).
    pub producers: Vec<Option<String>>,
    /// The run's clock: on the wall clock the watched exports are read at a time locked to the
    /// cycle chain ([`crate::lanes::read_watched_in`]); in lockstep, when the chain's last
    /// export comes in.
    pub clock: Clock,
}

impl Plan {
    /// The imports bound to their producing host (service key, host), for
    /// [`crate::security::bind_hosts`]; a service every host produces (statistics) is left out. An import
    /// of a service with a producer that does not name its host is an error.
    pub fn bound_imports(&self) -> Result<Vec<(String, String)>> {
        let mut out = Vec::new();
        for ((spec, _), producer) in self.import.iter().zip(&self.producers) {
            if spec.publisher.is_none() {
                continue;
            }
            match producer {
                Some(h) => out.push((spec.key.to_string(), h.clone())),
                None => bail!(
                    "--import {}: with this host's own certificate, the producing host is needed ({}=N@HOST; tct \
                     launch passes it)",
                    spec.key,
                    spec.key
                ),
            }
        }
        Ok(out)
    }

    /// The services of the cycle chain this bridge carries, either way: once the stop message
    /// has passed on all of them, the bridge's work is done.
    pub fn carried_chain(&self) -> Vec<&'static str> {
        let keys = self.export.iter().map(|s| s.key).chain(self.import.iter().map(|(s, _)| s.key));
        keys.filter(|k| crate::lanes::CHAIN.contains(k)).collect()
    }

    /// Whether the bridge wakes on each message of the export `key` (a listener): every export
    /// another host takes, and in lockstep the last export of the cycle chain even when only
    /// watched (its arrival means the cycle's other messages are in, and the bridge forwards
    /// them all; lockstep cycles come faster than a timer). On the wall clock no watched
    /// export wakes the bridge: it reads them a little after the cycle chain's end
    /// ([`Plan::pace_lane`], [`crate::lanes::read_watched_in`]), when no stage has work. The
    /// watched exports are read whenever the bridge wakes, and at least every
    /// [`crate::lanes::WATCH_DRAIN`].
    pub fn wakes_on(&self, key: &str) -> bool {
        !self.watched.contains(&key) || (self.clock == Clock::Lockstep && self.last_of_chain() == Some(key))
    }

    /// The last service of the cycle chain among the exports.
    fn last_of_chain(&self) -> Option<&'static str> {
        crate::lanes::CHAIN.iter().rev().copied().find(|k| self.export.iter().any(|s| s.key == *k))
    }

    /// On the wall clock, the watched export whose messages time the bridge's reads of the
    /// watched exports: the last export of the cycle chain, if only monitors watch it (the
    /// bridge reads [`crate::lanes::AFTER_CHAIN`] after each of its messages is due). `None` in
    /// lockstep, or when it wakes the bridge itself.
    pub fn pace_lane(&self) -> Option<&'static str> {
        let last = self.last_of_chain()?;
        (self.clock == Clock::Wall && !self.wakes_on(last)).then_some(last)
    }

    /// Checks the arguments: the robot id and host name (each one key chunk), the processes and
    /// the services.
    pub fn of(args: &Args) -> Result<Plan> {
        anyhow::ensure!(
            zenoh_keys::valid_robot(&args.robot),
            "--robot {:?}: letters, digits, '-' and '_' only",
            args.robot
        );
        anyhow::ensure!(
            zenoh_keys::valid_host(&args.host),
            "--host {:?}: letters, digits, '-' and '_' only",
            args.host
        );
        let spec = |k: &str| services::by_key(k).with_context(|| format!("unknown service {k:?}"));
        let local = if args.processes.is_empty() {
            ProcessKind::PIPELINE.to_vec()
        } else {
            args.processes
                .iter()
                .map(|p| {
                    ProcessKind::from_name(p)
                        .filter(|k| ProcessKind::PIPELINE.contains(k))
                        .with_context(|| format!("--processes: {p:?} is not a pipeline process"))
                })
                .collect::<Result<_>>()?
        };
        let export = match &args.export {
            Some(keys) => keys.iter().map(|k| spec(k)).collect::<Result<Vec<_>>>()?,
            None => zenoh_keys::MONITORED.iter().map(|k| spec(k)).collect::<Result<Vec<_>>>()?,
        };
        let mut watched = Vec::new();
        for k in &args.watch_only {
            let s = spec(k)?;
            anyhow::ensure!(export.contains(&s), "--watch-only {k}: not an exported service");
            watched.push(s.key);
        }
        let mut import = Vec::new();
        let mut producers = Vec::new();
        for i in &args.imports {
            let (k, n) = i.split_once('=').unwrap_or((i, "0"));
            let (n, producer) = match n.split_once('@') {
                Some((n, h)) => {
                    anyhow::ensure!(zenoh_keys::valid_host(h), "--import {i}: {h:?} is not a host name");
                    (n, Some(h.to_string()))
                }
                None => (n, None),
            };
            let n: usize = n.parse().with_context(|| format!("--import {i}: N must be a number"))?;
            let s = spec(k)?;
            // Only the stats service (one publisher per process) can go both ways: each
            // bridge sends its own host's statistics and takes the others'.
            if export.contains(&s) && s.publisher.is_some() {
                bail!("--import {k}: it is exported too; a service is produced on one host");
            }
            if let Some(p) = s.publisher
                && local.contains(&p)
            {
                bail!("--import {k}: its producer {} runs on this host", p.name());
            }
            if producer.as_deref() == Some(args.host.as_str()) {
                bail!("--import {i}: this host cannot be its producer");
            }
            import.push((s, n));
            producers.push(producer);
        }
        Ok(Plan { local, export, watched, import, producers, clock: args.common.clock })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn plan(argv: &[&str]) -> Result<Plan> {
        // The configuration file is the processes' business, not the plan's: never read here.
        let argv = ["zenoh-bridge", "--config", "unread.toml"].into_iter().chain(argv.iter().copied());
        Plan::of(&Args::try_parse_from(argv)?)
    }

    fn error(argv: &[&str]) -> String {
        match plan(argv) {
            Ok(p) => panic!("{argv:?} was taken: {p:?}"),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn by_default_every_pipeline_process_is_local_and_the_monitored_services_go_out() {
        let p = plan(&[]).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(p.local, ProcessKind::PIPELINE);
        let keys: Vec<&str> = p.export.iter().map(|s| s.key).collect();
        assert_eq!(keys, zenoh_keys::MONITORED);
        assert!(p.import.is_empty() && p.producers.is_empty());
        assert_eq!(p.bound_imports().ok(), Some(vec![]));
        assert_eq!(p.carried_chain(), ["robot_state", "reward", "spikes", "motor"]);
        // Without --watch-only every export wakes the bridge.
        assert!(p.watched.is_empty() && p.export.iter().all(|s| p.wakes_on(s.key)));
    }

    #[test]
    fn of_the_watched_exports_only_the_last_of_the_chain_wakes_the_bridge_in_lockstep() {
        let p = plan(&["--watch-only", "reward,robot_state,spikes,motor,brain_stats,process_stats"])
            .unwrap_or_else(|e| panic!("{e:#}"));
        let wakers: Vec<&str> = p.export.iter().map(|s| s.key).filter(|k| p.wakes_on(k)).collect();
        assert_eq!(wakers, ["motor"]);
        assert_eq!(p.pace_lane(), None, "lockstep: the motor command wakes it");
        // Every unwatched export wakes it; a watched one only when it is the chain's last
        // export (here the motor command wakes it, and the watched lanes are read then).
        let p = plan(&["--watch-only", "robot_state,reward,process_stats"]).unwrap_or_else(|e| panic!("{e:#}"));
        let wakers: Vec<&str> = p.export.iter().map(|s| s.key).filter(|k| p.wakes_on(k)).collect();
        assert_eq!(wakers, ["spikes", "motor", "brain_stats"]);
        let p = plan(&["--export", "robot_state,reward,process_stats", "--watch-only", "reward,process_stats"])
            .unwrap_or_else(|e| panic!("{e:#}"));
        let wakers: Vec<&str> = p.export.iter().map(|s| s.key).filter(|k| p.wakes_on(k)).collect();
        assert_eq!(wakers, ["robot_state", "reward"]);
        // Statistics alone: no chain service among them, none wakes it (the periodic drain).
        let p = plan(&["--watch-only", "process_stats"]).unwrap_or_else(|e| panic!("{e:#}"));
        assert!(!p.wakes_on("process_stats") && p.wakes_on("motor"));
    }

    #[test]
    fn on_the_wall_clock_no_watched_export_wakes_the_bridge_and_the_last_of_the_chain_paces_it() {
        let every = "reward,robot_state,spikes,motor,brain_stats,process_stats";
        let p = plan(&["--clock", "wall", "--watch-only", every]).unwrap_or_else(|e| panic!("{e:#}"));
        assert!(p.export.iter().all(|s| !p.wakes_on(s.key)), "nothing wakes it");
        assert_eq!(p.pace_lane(), Some("motor"));
        // The last of the chain taken by another host wakes it, and it paces nothing.
        let p = plan(&["--clock", "wall", "--watch-only", "robot_state,reward,process_stats"])
            .unwrap_or_else(|e| panic!("{e:#}"));
        let wakers: Vec<&str> = p.export.iter().map(|s| s.key).filter(|k| p.wakes_on(k)).collect();
        assert_eq!(wakers, ["spikes", "motor", "brain_stats"]);
        assert_eq!(p.pace_lane(), None);
        // The last of the chain among the exports, whichever it is.
        let p = plan(&["--clock", "wall", "--export", "robot_state,reward", "--watch-only", "robot_state,reward"])
            .unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(p.pace_lane(), Some("reward"));
        // No chain service exported: nothing to pace by (the periodic drain).
        let p = plan(&["--clock", "wall", "--export", "process_stats", "--watch-only", "process_stats"])
            .unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(p.pace_lane(), None);
    }

    #[test]
    fn an_import_names_its_subscribers_and_may_name_its_producing_host() {
        let p = plan(&[
            "--processes",
            "robot-gateway",
            "--export",
            "robot_state",
            "--import",
            "motor=1@pc,process_stats=0",
        ])
        .unwrap_or_else(|e| panic!("{e:#}"));
        let imports: Vec<(&str, usize)> = p.import.iter().map(|(s, n)| (s.key, *n)).collect();
        assert_eq!(imports, [("motor", 1), ("process_stats", 0)]);
        assert_eq!(p.producers, [Some("pc".to_string()), None]);
        assert_eq!(p.carried_chain(), ["robot_state", "motor"]);
        // Statistics come from every host: not bound to one.
        assert_eq!(p.bound_imports().ok(), Some(vec![("motor".to_string(), "pc".to_string())]));
        let unbound = plan(&["--processes", "robot-gateway", "--export", "robot_state", "--import", "motor=1"])
            .unwrap_or_else(|e| panic!("{e:#}"));
        assert!(unbound.bound_imports().is_err());
    }

    #[test]
    fn bad_arguments_are_refused_with_the_flag_named() {
        assert!(error(&["--robot", "a/b"]).contains("--robot"));
        assert!(error(&["--host", "*"]).contains("--host"));
        assert!(error(&["--processes", "zenoh-bridge"]).contains("not a pipeline process"));
        assert!(error(&["--export", "nope"]).contains("unknown service \"nope\""));
        assert!(error(&["--import", "motor=x"]).contains("N must be a number"));
        assert!(
            error(&["--export", "motor", "--watch-only", "reward"]).contains("--watch-only reward: not an exported")
        );
        assert!(error(&["--watch-only", "nope"]).contains("unknown service \"nope\""));
        assert!(error(&["--import", "motor=1@a/b"]).contains("is not a host name"));
        // By default every process is local and the motor commands go out.
        assert!(error(&["--import", "motor=1"]).contains("exported too"));
        assert!(
            error(&["--processes", "motor-command", "--export", "robot_state", "--import", "motor=1"])
                .contains("its producer motor-command runs on this host")
        );
        assert!(
            error(&[
                "--processes",
                "robot-gateway",
                "--export",
                "robot_state",
                "--host",
                "pc",
                "--import",
                "motor=1@pc"
            ])
            .contains("cannot be its producer")
        );
    }
}
