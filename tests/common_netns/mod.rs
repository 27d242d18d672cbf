//! Network namespaces for the DDS tests (the network rule of the guide).
//!
//! A DDS test calls [`enter`] first. In the normal test process that
//! re-executes the test binary, filtered to this one test, under
//! `unshare --net` with `lo` brought up with multicast and a multicast route,
//! waits for it and reports its result; the child sees the marker variable,
//! checks that `lo` is its only interface and runs the test body. No DDS
//! socket is opened before that check.
#![allow(dead_code)]

use std::process::Command;

const MARKER: &str = "RHEOGRASP_IN_NETNS";

/// `true`: we are inside the namespace, run the body. `false`: the body
/// ran in a child (which passed), or the test is skipped outside CI.
pub fn enter(test_name: &str) -> bool {
    enter_with(
        test_name,
        &[test_name, "--exact", "--nocapture", "--test-threads=1"],
    )
}

/// [`enter`] for a benchmark binary (re-executed with `--bench`).
pub fn enter_bench() -> bool {
    enter_with("benchmark", &["--bench"])
}

fn enter_with(test_name: &str, args: &[&str]) -> bool {
    if std::env::var_os(MARKER).is_some() {
        if let Err(e) = rheograsp::node::netns::loopback_only() {
            panic!("refusing to open DDS sockets: {e}");
        }
        return true;
    }
    let exe = std::env::current_exe().expect("test binary path");
    let script = "ip link set lo up && ip link set lo multicast on && \
                  ip route add 224.0.0.0/4 dev lo && exec \"$@\"";
    let status = Command::new("unshare")
        .args(["--net", "--", "sh", "-c", script, "sh"])
        .arg(&exe)
        .args(args)
        .env(MARKER, "1")
        .status();
    match status {
        Ok(s) if s.success() => false,
        Ok(s) => panic!("{test_name} failed inside its network namespace ({s})"),
        Err(e) => {
            if std::env::var("CI").as_deref() == Ok("true") {
                panic!("cannot create a network namespace (unshare --net): {e}");
            }
            eprintln!("SKIP {test_name}: cannot create a network namespace: {e}");
            false
        }
    }
}

/// Whether `python3` with `cyclonedds` is available. Under CI=true its
/// absence is a failure; otherwise the caller skips with a message.
pub fn have_cyclonedds() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import cyclonedds.domain"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!(
                "python3 package cyclonedds missing (.ci/run installs it: pip install cyclonedds)"
            );
        }
        eprintln!("SKIP: python3 package cyclonedds not installed (pip install cyclonedds)");
    }
    ok
}
