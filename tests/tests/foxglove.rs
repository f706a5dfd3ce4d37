//! The live view (`tct launch --foxglove`): a real WebSocket client (the Python `websockets`
//! package, pinned in tests/python/requirements.txt) watches a running graph, every message
//! validates against its advertised schema, and its attempts to publish into the graph are
//! refused. Each test has its own iceoryx2 prefix and port.

use serde_json::Value;
use std::process::Command;
use std::time::Duration;
use tct_tests::{
    code, free_port, prefix, python, read_json, shm_files, spawn_tct, stderr, wait_with_timeout, workspace,
};

const LIMIT: Duration = Duration::from_secs(240);

const CHAIN: [&str; 5] = ["/tct/robot_state", "/tct/sensor_frame", "/tct/reward", "/tct/spikes", "/tct/motor"];

/// Runs tests/python/foxglove_client.py against `port` (it waits for the server to come up).
fn client(port: u16, seconds: &str, extra: &[&str]) -> Value {
    let out = Command::new(python())
        .arg(workspace().join("tests/python/foxglove_client.py"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .arg(seconds)
        .args(extra)
        .output()
        .expect("python");
    assert!(out.status.success(), "foxglove_client.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("its JSON")
}

/// A wall-clock run watched by one client: the handshake, the channels, every message valid and
/// in cycle order with next to none missing, the writes refused with the connection still
/// serving, a client without the subprotocol refused, a page of another web origin refused (HTTP
/// 403, logged) and Foxglove's web app served; the report counts what happened.
#[test]
fn a_foxglove_client_watches_a_running_graph_and_cannot_publish() {
    let p = prefix("foxwatch");
    let port = free_port();
    let dir = tempfile::tempdir().expect("tempdir");
    let report = dir.path().join("report.json");
    let addr = format!("127.0.0.1:{port}");
    let launcher = spawn_tct(&[
        "launch",
        "--clock",
        "wall",
        "--duration-s",
        "12",
        "--no-bridge",
        "--prefix",
        &p,
        "--foxglove",
        &addr,
        "--report",
        report.to_str().expect("utf8"),
        "-q",
    ]);
    let seen = client(port, "4", &[]);
    let out = wait_with_timeout(launcher, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));

    assert_eq!(seen["subprotocol"], "foxglove.websocket.v1");
    assert_eq!(seen["server_info"]["capabilities"], serde_json::json!([]), "no capability that writes");
    assert_eq!(seen["server_info"]["metadata"]["prefix"], p.as_str());
    let mut topics: Vec<&str> = CHAIN.to_vec();
    topics.extend(["/tct/brain_stats", "/tct/process_stats"]);
    topics.sort_unstable();
    assert_eq!(seen["channels"], serde_json::json!(topics));
    assert_eq!(seen["invalid"], 0, "messages that do not validate: {}", seen["errors"]);
    assert_eq!(seen["unknown_subscription"], 0);
    assert_eq!(seen["cycles_backwards"], 0);
    assert!(seen.get("closed_early").is_none(), "the server closed before the run ended");
    for t in CHAIN {
        let n = seen["counts"][t].as_u64().expect("a count");
        // 4 s of 16 ms cycles (from the first chain message the client saw) is 250.
        assert!(n >= 100, "{t}: {n} messages in 4 s");
        // [first cycle, last cycle, messages, distinct cycles]
        let s = &seen["seen"][t];
        let (first, last, count) = (s[0].as_u64().expect("n"), s[1].as_u64().expect("n"), s[2].as_u64().expect("n"));
        assert_eq!(s[3].as_u64(), Some(count), "{t}: a cycle came twice");
        assert!(count * 10 >= (last - first + 1) * 9, "{t}: {count} of cycles {first}..={last}");
        assert!(seen["counts_after_refusal"][t].as_u64().expect("n") > 0, "{t}: nothing after the refusals");
    }
    for t in ["/tct/brain_stats", "/tct/process_stats"] {
        assert!(seen["counts"][t].as_u64().expect("n") > 0, "{t}: nothing");
    }
    let statuses = seen["statuses"].as_array().expect("statuses");
    assert_eq!(statuses.len(), 4, "one refusal per write: {statuses:?}");
    assert!(statuses.iter().all(|s| s["level"] == 2), "{statuses:?}");
    let said = |what: &str| statuses.iter().any(|s| s["message"].as_str().is_some_and(|m| m.starts_with(what)));
    assert!(said("advertise: this server is read-only"), "{statuses:?}");
    assert!(said("client message data: this server is read-only"), "{statuses:?}");
    assert_eq!(seen["plain_websocket"], 400, "a client without the subprotocol is refused");
    assert_eq!(seen["foreign_origin"], 403, "a page of another origin is refused");
    assert_eq!(seen["foxglove_origin"], "serverInfo", "Foxglove's web app is served");

    let r = read_json(&report);
    assert_eq!(r["outcome"], "finished");
    let live = &r["live"];
    assert_eq!(live["address"], addr.as_str());
    assert_eq!((live["clients"].as_u64(), live["refused_connections"].as_u64()), (Some(2), Some(2)), "{live}");
    assert_eq!(live["refused_origins"], 1, "{live}");
    assert!(
        stderr(&out).contains("live view: refused a WebSocket from origin \"http://evil.example\""),
        "{}",
        stderr(&out)
    );
    assert_eq!(live["refused_requests"], 4, "{live}");
    let got: u64 = seen["counts"].as_object().expect("counts").values().filter_map(Value::as_u64).sum();
    assert!(live["messages_sent"].as_u64().expect("n") >= got, "{live}");
}

/// In lockstep a client that subscribes to everything and never reads does not hold the graph
/// up or change it: the run finishes with the weights of the same run without a live view.
#[test]
fn a_client_that_never_reads_changes_nothing_in_lockstep() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |tag: &str, foxglove: Option<u16>| {
        let p = prefix(tag);
        let report = dir.path().join(format!("{tag}.json"));
        let addr = foxglove.map(|port| format!("127.0.0.1:{port}"));
        let mut args = vec![
            "launch",
            "--no-bridge",
            "--prefix",
            &p,
            "--seed",
            "7",
            "--train-s",
            "40",
            "--eval-trials",
            "2",
            "--report",
            report.to_str().expect("utf8"),
            "-q",
        ];
        if let Some(a) = &addr {
            args.extend(["--foxglove", a]);
        }
        let launcher = spawn_tct(&args);
        if let Some(port) = foxglove {
            client(port, "3", &["--idle"]);
        }
        let out = wait_with_timeout(launcher, LIMIT);
        assert_eq!(code(out.status), 0, "{}", stderr(&out));
        assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
        read_json(&report)
    };
    let watched = run("foxidle", Some(free_port()));
    let plain = run("foxplain", None);
    assert_eq!(watched["outcome"], "finished");
    assert!(watched["weights_sha256"].is_string());
    assert_eq!(watched["weights_sha256"], plain["weights_sha256"], "the live view changed the run");
    assert_eq!(watched["after"]["times_s"], plain["after"]["times_s"]);
    let live = &watched["live"];
    assert_eq!(live["clients"], 1, "{live}");
    assert!(live["skipped_lockstep"].as_u64().expect("n") > 0, "lockstep is sampled: {live}");
}

/// Beyond loopback without --insecure, an address that is not one, and a port in use are
/// refused before the graph starts, each with what to do.
#[test]
fn a_live_view_beyond_loopback_or_on_a_taken_port_is_refused() {
    let p = prefix("foxrefuse");
    let port = free_port();
    let run = |addr: &str| {
        let out = wait_with_timeout(
            spawn_tct(&[
                "launch",
                "--clock",
                "wall",
                "--duration-s",
                "2",
                "--no-bridge",
                "--prefix",
                &p,
                "--foxglove",
                addr,
            ]),
            LIMIT,
        );
        (code(out.status), stderr(&out))
    };
    let (c, e) = run(&format!("0.0.0.0:{port}"));
    assert_eq!(c, 1, "{e}");
    assert!(e.contains("--insecure") && e.contains("ssh -L"), "{e}");
    let (c, e) = run("not-an-address");
    assert_eq!(c, 1, "{e}");
    assert!(e.contains("not an address"), "{e}");
    let taken = std::net::TcpListener::bind(("127.0.0.1", port)).expect("bind");
    let (c, e) = run(&format!("127.0.0.1:{port}"));
    assert_eq!(c, 1, "{e}");
    assert!(e.contains("cannot listen"), "{e}");
    // With --record too: the refused live view leaves no recording that a retry would find in
    // its way ("the file exists").
    let dir = tempfile::tempdir().expect("tempdir");
    let mcap = dir.path().join("r.mcap");
    let out = wait_with_timeout(
        spawn_tct(&[
            "launch",
            "--clock",
            "wall",
            "--duration-s",
            "2",
            "--no-bridge",
            "--prefix",
            &p,
            "--foxglove",
            &format!("127.0.0.1:{port}"),
            "--record",
            mcap.to_str().expect("utf8"),
        ]),
        LIMIT,
    );
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    assert!(!mcap.exists(), "a refused launch left {}", mcap.display());
    drop(taken);
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
    // Nor a temporary run directory (`tct-run-<pid>-<prefix>`) of the refused launches.
    let left: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .expect("the temporary directory")
        .flatten()
        .filter(|e| e.file_name().to_str().is_some_and(|n| n.starts_with("tct-run-") && n.ends_with(&format!("-{p}"))))
        .map(|e| e.path())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
