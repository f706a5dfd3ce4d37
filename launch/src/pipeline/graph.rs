//! The process graph file (`launch/graph.toml`): which processes run, in which order, with
//! which arguments and core pinning, and which services connect them. It is checked against the
//! contract in `tct_interfaces::services` before anything starts.

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use tct_interfaces::msg::ProcessKind;
use tct_interfaces::services::{self, SERVICES};

/// The default graph, shipped in the binary (the same text as `launch/graph.toml`).
pub const DEFAULT_GRAPH: &str = include_str!("../../graph.toml");

/// A service declaration in the graph.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceDecl {
    /// Service key (`robot_state`, `sensor_frame`, ...).
    pub key: String,
    /// Message type it carries (`tct::RobotState`, ...).
    #[serde(rename = "type")]
    pub type_name: String,
}

/// A process in the graph.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessDecl {
    /// Process name (one of the five).
    pub name: String,
    /// Executable to run (default: the process's binary next to `tct`).
    pub binary: Option<PathBuf>,
    /// Pin to this core.
    pub core: Option<usize>,
    /// Extra arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// Services it subscribes to.
    pub subscribes: Vec<String>,
    /// Services it publishes.
    pub publishes: Vec<String>,
}

/// The graph file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Graph {
    /// Name of the graph.
    pub name: String,
    /// Services.
    #[serde(rename = "service")]
    pub services: Vec<ServiceDecl>,
    /// Processes in start order.
    #[serde(rename = "process")]
    pub processes: Vec<ProcessDecl>,
}

/// A checked process.
#[derive(Debug, Clone)]
pub struct Node {
    /// Which process.
    pub kind: ProcessKind,
    /// Its declaration.
    pub decl: ProcessDecl,
}

/// A checked graph.
#[derive(Debug, Clone)]
pub struct CheckedGraph {
    /// Name.
    pub name: String,
    /// Where it came from.
    pub source: String,
    /// Processes in start order.
    pub nodes: Vec<Node>,
}

impl Graph {
    /// Reads a graph file (or the default graph when `path` is `None`).
    pub fn load(path: Option<&Path>) -> Result<CheckedGraph> {
        let (text, source) = match path {
            Some(p) => (
                std::fs::read_to_string(p).with_context(|| format!("reading graph {}", p.display()))?,
                p.display().to_string(),
            ),
            None => (DEFAULT_GRAPH.to_string(), "built-in launch/graph.toml".to_string()),
        };
        Graph::parse(&text).with_context(|| format!("graph {source}")).map(|mut g| {
            g.source = source;
            g
        })
    }

    /// Parses and checks a graph.
    pub fn parse(text: &str) -> Result<CheckedGraph> {
        let g: Graph = toml::from_str(text)?;
        g.check()
    }

    /// Checks the graph against the interfaces' contract.
    pub fn check(self) -> Result<CheckedGraph> {
        let cores = core_affinity::get_core_ids().map_or(0, |c| c.len());
        let mut declared = BTreeSet::new();
        for s in &self.services {
            let Some(spec) = services::by_key(&s.key) else {
                let known: Vec<_> = SERVICES.iter().map(|s| s.key).collect();
                bail!("unknown service {:?} (known: {})", s.key, known.join(", "));
            };
            if s.type_name != spec.type_name {
                bail!("service {} carries {}, not {:?}", s.key, spec.type_name, s.type_name);
            }
            if !declared.insert(s.key.clone()) {
                bail!("service {} declared twice", s.key);
            }
        }
        let mut nodes: Vec<Node> = Vec::new();
        for p in &self.processes {
            let Some(kind) = ProcessKind::from_name(&p.name) else {
                let known: Vec<_> = ProcessKind::ALL.iter().map(|k| k.name()).collect();
                bail!("unknown process {:?} (known: {})", p.name, known.join(", "));
            };
            if nodes.iter().any(|n| n.kind == kind) {
                bail!("process {} listed twice", p.name);
            }
            if let Some(core) = p.core
                && core >= cores
            {
                bail!("process {}: core {core} does not exist (this machine has {cores})", p.name);
            }
            for (list, what, expected) in [
                (&p.subscribes, "subscribes to", services::subscribed_by(kind)),
                (&p.publishes, "publishes", services::published_by(kind)),
            ] {
                for key in list {
                    if services::by_key(key).is_none() {
                        bail!("process {} {what} unknown service {key:?}", p.name);
                    }
                    if !declared.contains(key) {
                        bail!("process {} {what} {key}, which the graph does not declare in [[service]]", p.name);
                    }
                }
                let want: BTreeSet<&str> = expected.iter().map(|s| s.key).collect();
                let have: BTreeSet<&str> = list.iter().map(String::as_str).collect();
                if want != have {
                    let want: Vec<_> = want.into_iter().collect();
                    bail!(
                        "process {} {what} [{}], but that process {what} exactly [{}]",
                        p.name,
                        list.join(", "),
                        want.join(", ")
                    );
                }
            }
            nodes.push(Node { kind, decl: p.clone() });
        }
        for kind in ProcessKind::PIPELINE {
            if !nodes.iter().any(|n| n.kind == kind) {
                bail!("the graph has no {} process; the pipeline needs all of them", kind.name());
            }
        }
        // Start order: the gateway starts the clock, so it comes last; every other process
        // starts after everyone who listens to it, so that no first message is lost.
        if nodes.last().map(|n| n.kind) != Some(ProcessKind::RobotGateway) {
            bail!("robot-gateway must be the last process: it starts the cycle clock once the others are listening");
        }
        for (i, n) in nodes.iter().enumerate() {
            for key in &n.decl.publishes {
                for later in &nodes[i + 1..] {
                    if later.kind != ProcessKind::RobotGateway && later.decl.subscribes.contains(key) {
                        bail!(
                            "process {} must start after {}, which subscribes to its {key} (list processes downstream first)",
                            n.decl.name,
                            later.decl.name
                        );
                    }
                }
            }
        }
        Ok(CheckedGraph { name: self.name, source: String::new(), nodes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_graph_is_valid_and_starts_the_gateway_last() {
        let g = Graph::parse(DEFAULT_GRAPH).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(g.nodes.len(), 6);
        assert_eq!(g.nodes.first().map(|n| n.kind), Some(ProcessKind::ZenohBridge));
        assert_eq!(g.nodes.last().map(|n| n.kind), Some(ProcessKind::RobotGateway));
    }

    fn broken(from: &str, to: &str) -> String {
        let text = DEFAULT_GRAPH.replacen(from, to, 1);
        assert_ne!(text, DEFAULT_GRAPH, "{from:?} not in the default graph");
        match Graph::parse(&text) {
            Ok(_) => panic!("accepted a graph with {from:?} -> {to:?}"),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn bad_graphs_are_refused_with_a_reason() {
        assert!(broken("name = \"tct-brain\"", "name = \"tct-brian\"").contains("unknown process \"tct-brian\""));
        assert!(broken("key = \"spikes\"", "key = \"spikez\"").contains("unknown service \"spikez\""));
        assert!(broken("type = \"tct::MotorFrame\"", "type = \"tct::Motor\"").contains("carries tct::MotorFrame"));
        assert!(broken("subscribes = [\"spikes\"]", "subscribes = [\"reward\"]").contains("exactly [spikes]"));
        assert!(broken("[[process]]", "[[proces]]").contains("unknown field"));
    }
}
