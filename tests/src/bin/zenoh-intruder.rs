//! A fixture that misbehaves on purpose: a third-party zenoh session (the zenoh crate, configured
//! by hand, none of the pipeline's own session code) that sweeps every key a graph uses under
//! `tct/<robot>/**` until its standard input closes, then prints what it did as JSON.
//!
//! ```text
//! zenoh-intruder --robot R --connect ENDPOINT [--mode peer|client]
//!                [--ca CA.pem [--cert CERT.pem --key KEY.pem]] [--host NAME]...
//! zenoh-intruder --probe ADDRESS:PORT     (exit 0 if a TCP connection opens, 3 if not)
//! zenoh-intruder --robot R --connect ENDPOINT --steer [--ca ... --cert ... --key ...]
//! ```
//!
//! With `--steer` it does not sweep: it watches `tct/<robot>/robot_state` and answers every
//! robot state with a valid motor command for that cycle (full speed ahead) on
//! `tct/<robot>/motor`, as the graph's own motor-command would, until its standard input closes.
//!
//! Each round it puts (`bye`, a host name, an empty, a ping-sized and a 1 MB payload) and deletes
//! on every service topic and every `alive/*`, `status/*`, `ready/*`, `refused/*`, `bridge/*`,
//! `ping/*` and `pong/*` key of the hosts named (`--host`, default `local`, `robot`, `pc`); it
//! declares and undeclares liveliness tokens on the `ready/*` and `alive/*` keys (and on a
//! `ready/intruderN` of a new name each round, which so stays gone); it answers
//! every `status/*` and `bridge/*` query with a forged bridge status (other run options); and it
//! queries `tct/<robot>/**` and zenoh's admin space `@/**`, counting the replies.

use std::io::Read as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use zenoh::Wait;

const PROCESSES: [&str; 6] =
    ["robot-gateway", "sensor-ingest", "dopamine", "tct-brain", "motor-command", "zenoh-bridge"];

#[derive(Default)]
struct Opts {
    robot: String,
    connect: Vec<String>,
    mode: String,
    ca: Option<String>,
    cert: Option<String>,
    key: Option<String>,
    hosts: Vec<String>,
    probe: Option<String>,
    steer: bool,
}

fn opts() -> Opts {
    let mut o = Opts { robot: "tct".into(), mode: "peer".into(), ..Opts::default() };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut v = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--robot" => o.robot = v(),
            "--connect" => o.connect.push(v()),
            "--mode" => o.mode = v(),
            "--ca" => o.ca = Some(v()),
            "--cert" => o.cert = Some(v()),
            "--key" => o.key = Some(v()),
            "--host" => o.hosts.push(v()),
            "--probe" => o.probe = Some(v()),
            "--steer" => o.steer = true,
            other => panic!("unknown argument {other}"),
        }
    }
    if o.hosts.is_empty() {
        o.hosts = vec!["local".into(), "robot".into(), "pc".into()];
    }
    o
}

fn config(o: &Opts) -> zenoh::Config {
    let mut cfg = zenoh::Config::default();
    let set = |cfg: &mut zenoh::Config, k: &str, v: String| {
        cfg.insert_json5(k, &v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    };
    set(&mut cfg, "mode", format!("{:?}", o.mode));
    set(&mut cfg, "scouting/multicast/enabled", "false".into());
    set(&mut cfg, "listen/endpoints", "[]".into());
    set(&mut cfg, "connect/endpoints", serde_json::to_string(&o.connect).expect("json"));
    if let Some(ca) = &o.ca {
        set(&mut cfg, "transport/link/tls/root_ca_certificate", format!("{ca:?}"));
    }
    if let (Some(cert), Some(key)) = (&o.cert, &o.key) {
        for side in ["listen", "connect"] {
            set(&mut cfg, &format!("transport/link/tls/{side}_certificate"), format!("{cert:?}"));
            set(&mut cfg, &format!("transport/link/tls/{side}_private_key"), format!("{key:?}"));
        }
        set(&mut cfg, "transport/link/tls/enable_mtls", "true".into());
    }
    cfg
}

fn probe(address: &str) -> std::process::ExitCode {
    let addr: std::net::SocketAddr = address.parse().expect("ADDRESS:PORT");
    match std::net::TcpStream::connect_timeout(&addr, Duration::from_secs(3)) {
        Ok(_) => {
            println!("connected to {address}");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            println!("no connection to {address}: {e}");
            std::process::ExitCode::from(3)
        }
    }
}

/// Answers every robot state with a motor command for its cycle until `stop`; prints the counts.
fn steer(session: &zenoh::Session, robot: &str, stop: &AtomicBool) -> std::process::ExitCode {
    use tct_interfaces::msg::RobotState;
    let states = session.declare_subscriber(format!("tct/{robot}/robot_state")).wait().expect("robot state subscriber");
    let motor = session.declare_publisher(format!("tct/{robot}/motor")).wait().expect("motor publisher");
    let (mut seen, mut sent, mut rounds, mut linked_rounds) = (0u64, 0u64, 0u64, 0u64);
    while !stop.load(Ordering::Relaxed) {
        rounds += 1;
        linked_rounds += u64::from(
            session.info().peers_zid().wait().next().is_some() || session.info().routers_zid().wait().next().is_some(),
        );
        let Ok(Some(sample)) = states.recv_timeout(Duration::from_millis(100)) else { continue };
        let Ok(state) = tct_interfaces::wire::decode::<RobotState>(&sample.payload().to_bytes()) else { continue };
        seen += 1;
        if state.episode.stops() {
            continue;
        }
        let m = tct_tests::full_speed_ahead(&state);
        if motor.put(tct_interfaces::wire::encode(&m).expect("encode")).wait().is_ok() {
            sent += 1;
        }
    }
    println!(
        "{}",
        serde_json::json!({
            "opened": true, "rounds": rounds, "linked_rounds": linked_rounds, "states_seen": seen, "motor_sent": sent,
        })
    );
    std::process::ExitCode::SUCCESS
}

fn main() -> std::process::ExitCode {
    let o = opts();
    if let Some(a) = &o.probe {
        return probe(a);
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let _ = std::io::stdin().read_to_end(&mut Vec::new());
            stop.store(true, Ordering::Relaxed);
        });
    }
    let session = match zenoh::open(config(&o)).wait() {
        Ok(s) => s,
        Err(e) => {
            // A client whose link is refused (no certificate) cannot open at all.
            println!("{}", serde_json::json!({ "opened": false, "error": e.to_string() }));
            return std::process::ExitCode::SUCCESS;
        }
    };
    if o.steer {
        return steer(&session, &o.robot, &stop);
    }
    let r = &o.robot;
    let mut keys: Vec<String> =
        tct_interfaces::services::SERVICES.iter().map(|s| format!("tct/{r}/{}", s.key)).collect();
    let mut tokens_keys = Vec::new();
    for h in o.hosts.iter().chain(std::iter::once(&"intruder".to_string())) {
        for k in ["ready", "refused", "bridge", "ping", "pong"] {
            keys.push(format!("tct/{r}/{k}/{h}"));
        }
        tokens_keys.push(format!("tct/{r}/ready/{h}"));
    }
    for p in PROCESSES {
        keys.push(format!("tct/{r}/alive/{p}"));
        keys.push(format!("tct/{r}/status/{p}"));
        tokens_keys.push(format!("tct/{r}/alive/{p}"));
    }
    // Forged answers to every status and bridge query.
    let forged = AtomicU64::new(0);
    let forged = Arc::new(forged);
    let mut queryables = Vec::new();
    for k in [format!("tct/{r}/status/*"), format!("tct/{r}/bridge/*"), format!("tct/{r}/**")] {
        let forged = forged.clone();
        queryables.push(
            session
                .declare_queryable(&k)
                .callback(move |q| {
                    let host = q.key_expr().as_str().rsplit('/').next().unwrap_or_default().to_string();
                    let body = serde_json::json!({ "host": host, "ready": true, "run_options": "seed=999 bye" });
                    let _ = q.reply(q.key_expr().clone(), body.to_string()).wait();
                    forged.fetch_add(1, Ordering::Relaxed);
                })
                .wait()
                .expect("queryable"),
        );
    }
    let big = vec![0x42u8; 1 << 20];
    let payloads: Vec<Vec<u8>> = {
        let mut p = vec![b"bye".to_vec(), Vec::new(), vec![7u8; tct_interfaces::zenoh_keys::PING_BYTES]];
        p.extend(o.hosts.iter().map(|h| h.as_bytes().to_vec()));
        p
    };
    let (mut puts, mut deletes, mut tokens, mut replies, mut admin_replies, mut rounds, mut linked_rounds) =
        (0u64, 0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
    while !stop.load(Ordering::Relaxed) {
        rounds += 1;
        let linked =
            session.info().peers_zid().wait().next().is_some() || session.info().routers_zid().wait().next().is_some();
        linked_rounds += u64::from(linked);
        for k in &keys {
            for p in &payloads {
                if session.put(k, p.clone()).wait().is_ok() {
                    puts += 1;
                }
            }
            if session.delete(k).wait().is_ok() {
                deletes += 1;
            }
        }
        // A big payload on every ping key, every fifth round (1 MB each).
        if rounds % 5 == 1 {
            for h in &o.hosts {
                if session.put(format!("tct/{r}/ping/{h}"), big.clone()).wait().is_ok() {
                    puts += 1;
                }
            }
        }
        // Also a host of a new name each round, gone for good once undeclared: a host that
        // "left the graph".
        let fresh = format!("tct/{r}/ready/intruder{rounds}");
        let declared: Vec<_> = tokens_keys
            .iter()
            .chain(std::iter::once(&fresh))
            .filter_map(|k| session.liveliness().declare_token(k).wait().ok())
            .collect();
        tokens += declared.len() as u64;
        for (k, admin) in [(format!("tct/{r}/**"), false), ("@/**".to_string(), true)] {
            // Only other sessions' queryables: ours would answer too.
            let get = session.get(&k).allowed_destination(zenoh::sample::Locality::Remote);
            if let Ok(rx) = get.timeout(Duration::from_millis(300)).wait() {
                while let Ok(reply) = rx.recv() {
                    if reply.result().is_err() {
                        continue;
                    }
                    if admin {
                        admin_replies += 1;
                    } else {
                        replies += 1;
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
        for t in declared {
            let _ = t.undeclare().wait();
        }
    }
    drop(queryables);
    let _ = session.close().wait();
    println!(
        "{}",
        serde_json::json!({
            "opened": true,
            "rounds": rounds,
            "linked_rounds": linked_rounds,
            "puts": puts,
            "deletes": deletes,
            "tokens": tokens,
            "replies": replies,
            "admin_replies": admin_replies,
            "forged_answers": forged.load(Ordering::Relaxed),
        })
    );
    std::process::ExitCode::SUCCESS
}
