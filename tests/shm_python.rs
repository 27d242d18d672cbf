//! Rust ↔ Python over iceoryx2: the PyPI `iceoryx2` 0.10.0 package with the
//! ctypes mirrors of `launch_scripts/iceoryx2_layout.py`.
//!
//! Needs `pip install iceoryx2==0.10.0` (done by `.ci/run`). Without it the
//! tests fail under `CI=true` and are skipped with a message otherwise.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use rheograsp::shm::*;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// True if python3 has iceoryx2 0.10.0; panics under CI=true if not.
fn have_python_iceoryx2() -> bool {
    let out = Command::new("python3")
        .args([
            "-c",
            "import importlib.metadata as m, iceoryx2; print(m.version('iceoryx2'))",
        ])
        .output();
    let version = match &out {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_string(),
        _ => String::new(),
    };
    if version == "0.10.0" {
        return true;
    }
    let why = format!(
        "python3 with iceoryx2 0.10.0 not found (got {version:?}); run `pip install iceoryx2==0.10.0`"
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{why}");
    }
    eprintln!("skipped: {why}");
    false
}

fn prefix(test: &str) -> String {
    format!("rheograsp_pytest_{}_{test}", std::process::id())
}

fn python(script: &str, args: &[&str]) -> (Child, BufReader<ChildStdout>) {
    let mut child = Command::new("python3")
        .arg(repo().join(script))
        .args(args)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("python3 {script}: {e}"));
    let out = BufReader::new(child.stdout.take().unwrap());
    (child, out)
}

fn read_line(out: &mut BufReader<ChildStdout>) -> String {
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    line.trim().to_string()
}

#[test]
fn python_ctypes_layout_matches_rust() {
    if !have_python_iceoryx2() {
        return;
    }
    let out = Command::new("python3")
        .arg(repo().join("tests/python/iceoryx2_layout_dump.py"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for (key, name, rust, size, align) in [
        (
            "state",
            "rheograsp::StateSample",
            state_layout(),
            std::mem::size_of::<StateSample>(),
            std::mem::align_of::<StateSample>(),
        ),
        (
            "command",
            "rheograsp::CommandSample",
            command_layout(),
            std::mem::size_of::<CommandSample>(),
            std::mem::align_of::<CommandSample>(),
        ),
    ] {
        let py = &v[key];
        println!("{key}: python {py}");
        assert_eq!(py["type_name"], name);
        assert_eq!(py["size"], size);
        assert_eq!(py["align"], align);
        let fields = py["fields"].as_array().unwrap();
        assert_eq!(fields.len(), rust.len());
        for (p, r) in fields.iter().zip(&rust) {
            assert_eq!(p[0], r.name);
            assert_eq!(p[1], r.offset, "offset of {}", r.name);
            assert_eq!(p[2], r.size, "size of {}", r.name);
        }
    }
}

/// The values of step `k` that `tests/python/iceoryx2_check_state.py` expects.
fn fill_step(s: &mut StateSample, k: u64) {
    s.stamp_ns = k * 1_000_000;
    s.seq = k;
    s.command_seq = k / 7;
    s.n_joints = 3;
    s.n_links = 2;
    s.n_nodes = 100 + (k % 50) as u32;
    s.flags = (k % 2) as u32;
    for j in 0..3 {
        let a = 1e-3 * k as f64 + j as f64;
        s.joint_position[j] = a.sin();
        s.joint_velocity[j] = a.cos();
        s.joint_effort[j] = 0.5 * k as f64 + j as f64;
    }
    for l in 0..2 {
        for c in 0..6 {
            s.link_wrench[l][c] = 10.0 * l as f64 + c as f64 + 1e-3 * k as f64;
        }
    }
    s.support_wrench[2] = -0.01 * k as f64;
    for i in 0..s.n_nodes as usize {
        s.node_position[i] = [
            (1e-3 * i as f64) as f32,
            (1e-4 * k as f64) as f32,
            (-1e-3 * i as f64) as f32,
        ];
        s.node_contact[i] = u8::from((i as u64 + k).is_multiple_of(3));
    }
}

/// Python receives every sample of 3 s at 1 kHz, each with the values Rust wrote.
#[test]
fn python_receives_every_state_sample_at_1khz_with_the_values_sent() {
    if !have_python_iceoryx2() {
        return;
    }
    const STEPS: u64 = 3000;
    let c = ShmConfig {
        prefix: prefix("state"),
        // the whole run fits the queue: a loaded CI machine may delay the
        // Python reader, which must still see every sample
        state_buffer: STEPS as usize,
        state_subscribers: 1,
        ..ShmConfig::default()
    };
    let mut publisher = StatePublisher::new(&c).unwrap();
    let (mut child, mut out) = python(
        "tests/python/iceoryx2_check_state.py",
        &[&c.prefix, &STEPS.to_string(), &STEPS.to_string()],
    );
    assert_eq!(read_line(&mut out), "ready");
    let period = Duration::from_millis(1);
    let start = Instant::now();
    for k in 1..=STEPS {
        let deadline = start + period * k as u32;
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        publisher.publish(|s| fill_step(s, k)).unwrap();
    }
    let rate = STEPS as f64 / start.elapsed().as_secs_f64();
    let report = read_line(&mut out);
    assert!(child.wait().unwrap().success());
    println!("published {STEPS} at {rate:.0} Hz; python: {report}");
    let r: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(r["mismatches"], serde_json::json!([]), "{report}");
    assert_eq!(r["received"], STEPS);
    assert_eq!(r["first"], 1);
    assert_eq!(r["last"], STEPS);
    assert_eq!(r["consecutive"], true);
    assert!(r["events"].as_u64().unwrap() >= 1);
}

/// Stand-in physics loop: applies commands, publishes `command_seq` at 1 kHz,
/// until the child exits. Returns everything `poll` returned.
fn serve_commands(
    c: &ShmConfig,
    joints: usize,
    child: &mut Child,
) -> (Vec<CommandSample>, Vec<CommandRejection>, RejectCounts) {
    let mut commands = CommandSubscriber::new(c, joints).unwrap();
    let mut state = StatePublisher::new(c).unwrap();
    let (mut accepted, mut rejected) = (Vec::new(), Vec::new());
    let mut command_seq = 0;
    let start = Instant::now();
    let mut step = 0;
    loop {
        step += 1;
        while let Some(r) = commands.poll() {
            match r {
                Ok(cmd) => {
                    command_seq = cmd.seq;
                    accepted.push(cmd);
                }
                Err(e) => rejected.push(e),
            }
        }
        state
            .publish(|s| {
                s.seq = step;
                s.command_seq = command_seq;
                s.n_joints = joints as u32;
                s.n_links = 1;
                if let Some(last) = accepted.last() {
                    s.joint_position = last.joint_target;
                }
            })
            .unwrap();
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "python exited with {status}");
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "python never finished"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    (accepted, rejected, commands.rejections())
}

#[test]
fn rust_receives_python_commands_and_rejects_bad_ones() {
    if !have_python_iceoryx2() {
        return;
    }
    let c = ShmConfig {
        prefix: prefix("commands"),
        ..ShmConfig::default()
    };
    // the node side exists before the sender starts
    let mut child = {
        let _probe = CommandSubscriber::new(&c, 3).unwrap();
        let (child, _) = python("tests/python/iceoryx2_send_commands.py", &[&c.prefix]);
        child
    };
    let (accepted, rejected, counts) = serve_commands(&c, 3, &mut child);
    assert_eq!(accepted.len(), 2, "{accepted:?}");
    let (a, b) = (&accepted[0], &accepted[1]);
    assert_eq!((a.seq, a.stamp_ns, a.n_joints, a.mode), (1, 1001, 3, 0));
    assert_eq!(a.joint_target[..4], [0.01, 0.02, -0.03, 0.0]);
    assert!(a.max_effort[0].is_nan());
    assert_eq!(a.max_effort[1..3], [5.0, 10.0]);
    assert_eq!((b.seq, b.stamp_ns), (8, 1008));
    assert_eq!(b.joint_target[..3], [0.04, -0.05, 0.06]);
    assert_eq!(b.max_effort[0], 2.5);
    assert!(b.max_effort[1].is_nan());
    assert_eq!(b.max_effort[2], 0.0);

    assert_eq!(rejected.len(), 7, "{rejected:?}");
    assert!(
        matches!(rejected[0], CommandRejection::NonFiniteTarget { joint: 0, value } if value.is_nan())
    );
    assert_eq!(
        rejected[1],
        CommandRejection::NonFiniteTarget {
            joint: 1,
            value: f64::INFINITY
        }
    );
    assert_eq!(
        rejected[2],
        CommandRejection::JointCount {
            got: 2,
            expected: 3
        }
    );
    assert_eq!(
        rejected[3],
        CommandRejection::JointCount {
            got: 40,
            expected: 3
        }
    );
    assert_eq!(rejected[4], CommandRejection::Mode(7));
    assert_eq!(
        rejected[5],
        CommandRejection::BadEffort {
            joint: 1,
            value: -1.0
        }
    );
    assert_eq!(
        rejected[6],
        CommandRejection::SeqNotIncreasing { seq: 1, last: 1 }
    );
    assert_eq!(
        (
            counts.non_finite_target,
            counts.joint_count,
            counts.mode,
            counts.bad_effort,
            counts.seq_not_increasing
        ),
        (2, 2, 1, 1, 1)
    );
}

/// The shipped commander sends its sequence and waits until each is applied.
#[test]
fn launch_commander_drives_the_node_side() {
    if !have_python_iceoryx2() {
        return;
    }
    let c = ShmConfig {
        prefix: prefix("commander"),
        ..ShmConfig::default()
    };
    let mut child = {
        let _probe = CommandSubscriber::new(&c, 2).unwrap();
        Command::new("python3")
            .arg(repo().join("launch_scripts/iceoryx2_commander.py"))
            .args(["--prefix", &c.prefix, "--hold", "0.2"])
            .args(["--targets", "0.04,0.04", "0.02,-0.02", "0.01,0.01"])
            .args(["--max-effort", "5,6"])
            .stdout(Stdio::null())
            .spawn()
            .unwrap()
    };
    let (accepted, rejected, _) = serve_commands(&c, 2, &mut child);
    assert!(rejected.is_empty(), "{rejected:?}");
    let targets: Vec<[f64; 2]> = accepted
        .iter()
        .map(|a| [a.joint_target[0], a.joint_target[1]])
        .collect();
    assert_eq!(targets, vec![[0.04, 0.04], [0.02, -0.02], [0.01, 0.01]]);
    assert!(accepted.iter().all(|a| a.max_effort[..2] == [5.0, 6.0]));
    assert!(accepted.windows(2).all(|w| w[1].seq == w[0].seq + 1));
}

/// The shipped subscriber prints what it receives; killing it with SIGKILL
/// does not disturb the publisher, and a new subscriber gets the new samples.
#[test]
fn launch_subscriber_prints_samples_and_its_death_does_not_stop_the_publisher() {
    if !have_python_iceoryx2() {
        return;
    }
    let c = ShmConfig {
        prefix: prefix("subscriber"),
        ..ShmConfig::default()
    };
    let mut publisher = StatePublisher::new(&c).unwrap();
    let (mut child, mut out) = python(
        "launch_scripts/iceoryx2_subscriber.py",
        &["--prefix", &c.prefix, "--every", "1"],
    );
    assert_eq!(
        read_line(&mut out),
        format!("subscribed to {}/state", c.prefix)
    );
    let mut k = 0;
    let mut first = String::new();
    while first.is_empty() {
        k += 1;
        publisher
            .publish(|s| {
                s.seq = k;
                s.stamp_ns = k * 1_000_000;
                s.n_joints = 2;
                s.joint_position[..2].copy_from_slice(&[0.25, -0.125]);
                s.n_links = 1;
                s.link_wrench[0][..3].copy_from_slice(&[3.0, 4.0, 0.0]);
                s.flags = STATE_FLAG_CONTACT;
                s.support_wrench[2] = -2.5;
            })
            .unwrap();
        if k == 1 {
            first = read_line(&mut out);
        }
    }
    println!("{first}");
    assert!(first.starts_with("seq        1 "), "{first}");
    for part in [
        "q [+0.25000 -0.12500]",
        "contact yes",
        "|F|    5.000 N",
        "Fz   -2.500 N",
    ] {
        assert!(first.contains(part), "{part:?} not in {first:?}");
    }
    child.kill().unwrap();
    child.wait().unwrap();
    for _ in 0..500 {
        k += 1;
        publisher.publish(|s| s.seq = k).unwrap();
    }
    let sub = StateSubscriber::open(&c, "t_after_kill", 4, Duration::from_secs(2)).unwrap();
    publisher.publish(|s| s.seq = k + 1).unwrap();
    let mut last = 0;
    while let Some(s) = sub.try_recv().unwrap() {
        last = s.seq;
    }
    assert_eq!(last, k + 1);
}
