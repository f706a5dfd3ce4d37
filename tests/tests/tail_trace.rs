//! launch/tail_trace.py, the attribution of the tail (issue 13): on a timeline written as a
//! recording and a trace of timer interrupts made up for it, a late handling while a vCPU took
//! no timer interrupt for longer than a tick is the host's, and one without is listed as not
//! explained. (The script itself needs root and a run; tests/python/write_timeline.py writes
//! the recording's messages.)

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tct_tests::python;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace").to_path_buf()
}

const MS: u64 = 1_000_000;
/// The timeline's origin, ns on the wall clock.
const T0: u64 = 1_000_000_000_000;

#[test]
fn a_late_handling_is_the_hosts_only_while_a_vcpu_took_no_timer_interrupt_for_over_a_tick() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Five cycles 16 ms apart, each stage 0.1-0.4 ms after its input; in cycle 3 dopamine 3 ms
    // late (CPU 1 then takes no timer interrupt for 6 ms), in cycle 4 motor-command 2.5 ms
    // late with both CPUs' interrupts on time.
    let mut timeline = Vec::new();
    for k in 1..=5u64 {
        let s = T0 + (k - 1) * 16 * MS;
        let reward = if k == 3 { s + 3 * MS } else { s + MS / 10 };
        let spikes = reward.max(s + MS / 10) + MS / 5;
        let motor = if k == 4 { spikes + 5 * MS / 2 } else { spikes + MS / 10 };
        for (topic, at) in [
            ("robot_state", s),
            ("sensor_frame", s + MS / 10),
            ("reward", reward),
            ("spikes", spikes),
            ("motor", motor),
        ] {
            timeline.push(json!([topic, k, at]));
        }
    }
    let mcap = dir.path().join("run.mcap");
    let mut writer = Command::new(python())
        .arg(root().join("tests/python/write_timeline.py"))
        .arg(&mcap)
        .stdin(Stdio::piped())
        .spawn()
        .expect("python");
    serde_json::to_writer(writer.stdin.take().expect("stdin"), &timeline).expect("the timeline");
    assert!(writer.wait().expect("write_timeline.py").success());
    // A timer interrupt every ms on both CPUs, from 10 ms before the first cycle to the end,
    // but none on CPU 1 between 2 ms before cycle 3's state and 4 ms after it.
    let gap = (T0 + 30 * MS, T0 + 36 * MS);
    let mut trace = String::from("# tracer: nop\n");
    for ms in 0..100u64 {
        let t = T0 - 10 * MS + ms * MS;
        for cpu in 0..2 {
            if cpu == 1 && t > gap.0 && t < gap.1 {
                continue;
            }
            let s = t as f64 / 1e9;
            trace.push_str(&format!(
                "          <idle>-0       [{cpu:03}] d.h1. {s:.6}: local_timer_entry: vector=236\n"
            ));
        }
    }
    std::fs::write(dir.path().join("trace.txt"), trace).expect("the trace");
    let e2e = json!({"p50_us": 500.0, "p999_us": 3400.0, "max_us": 3400.0});
    let report = json!({"pipeline": {"cycles": 5, "misses": {"cycle_16ms": 0}, "end_to_end": e2e}});
    std::fs::write(dir.path().join("report.json"), report.to_string()).expect("the report");
    let out = Command::new(python())
        .arg(root().join("launch/tail_trace.py"))
        .args(["run.mcap", "trace.txt", "report.json", "4.0", "tail.json"])
        .current_dir(dir.path())
        .output()
        .expect("python");
    assert!(out.status.success(), "tail_trace.py: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let t: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("tail.json")).expect("tail.json")).expect("JSON");
    assert_eq!(t["lost_when_no_timer_interrupt_for_ms"], 4.6, "{t}");
    // CPU 1's gap: from its interrupt at the gap's start to the next, at its end, 6 ms.
    assert_eq!(t["vcpu_lost"]["1"]["gaps"], 1, "{t}");
    assert_eq!(t["vcpu_lost"]["1"]["longest_ms"], 6.0, "{t}");
    assert_eq!(t["vcpu_lost"]["1"]["ms_beyond_a_tick"], 2.0, "{t}");
    assert!(t["vcpu_lost"].get("0").is_none(), "{t}");
    let over2 = &t["late_handlings"]["over_2_ms"];
    assert_eq!((over2["handlings"].as_u64(), over2["while_a_vcpu_was_lost"].as_u64()), (Some(2), Some(1)), "{t}");
    assert_eq!(over2["others"], json!([{"cycle": 4, "process": "motor-command", "late_ms": 2.5}]), "{t}");
    assert_eq!(t["late_over_2_ms_by_process"], json!({"dopamine": 1, "motor-command": 1}), "{t}");
    // Cycles 3 and 4 took more than 1 ms; only cycle 3 while CPU 1 was lost.
    assert_eq!(t["cycles_over_1_ms_end_to_end"], json!({"cycles": 2, "while_a_vcpu_was_lost": 1}), "{t}");
    assert!(text.contains("cycle 4: motor-command 2.5 ms"), "{text}");
}
