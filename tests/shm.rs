//! The iceoryx2 channel on its own (Rust on both ends): configuration,
//! layout, validation, QoS, and restart after `kill -9`.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use rheograsp::shm::*;

/// A prefix no other test (or running node) uses.
fn prefix(test: &str) -> String {
    format!("rheograsp_test_{}_{test}", std::process::id())
}

fn config(test: &str) -> ShmConfig {
    ShmConfig {
        prefix: prefix(test),
        ..ShmConfig::default()
    }
}

#[test]
fn defaults_are_what_the_docs_say() {
    let c = ShmConfig::default();
    assert_eq!(c.prefix, "rheograsp");
    assert_eq!(c.node_name, "rheograsp");
    assert_eq!(c.state_buffer, 64);
    assert_eq!(c.state_history, 1);
    assert_eq!(c.state_subscribers, 8);
    assert_eq!(c.event_listeners, 16);
    assert_eq!(c.command_buffer, 64);
    assert_eq!(c.command_publishers, 8);
    assert!(c.cleanup_dead_nodes);
    c.validate().unwrap();
    assert_eq!(c.state_service(), "rheograsp/state");
    assert_eq!(c.state_event_service(), "rheograsp/state/event");
    assert_eq!(c.command_service(), "rheograsp/command");
}

#[test]
fn config_from_toml_and_bad_fields_named() {
    let c: ShmConfig = toml::from_str("prefix = \"robot1/rheograsp\"\nstate_buffer = 8").unwrap();
    c.validate().unwrap();
    assert_eq!(c.command_service(), "robot1/rheograsp/command");
    assert!(toml::from_str::<ShmConfig>("state_bufer = 8").is_err());

    let cases: Vec<(ShmConfig, &str)> = vec![
        (
            ShmConfig {
                prefix: String::new(),
                ..Default::default()
            },
            "prefix",
        ),
        (
            ShmConfig {
                prefix: "/abs".into(),
                ..Default::default()
            },
            "prefix",
        ),
        (
            ShmConfig {
                prefix: "a//b".into(),
                ..Default::default()
            },
            "prefix",
        ),
        (
            ShmConfig {
                node_name: String::new(),
                ..Default::default()
            },
            "node_name",
        ),
        (
            ShmConfig {
                state_buffer: 0,
                ..Default::default()
            },
            "state_buffer",
        ),
        (
            ShmConfig {
                state_buffer: 5000,
                ..Default::default()
            },
            "state_buffer",
        ),
        (
            ShmConfig {
                state_history: 65,
                ..Default::default()
            },
            "state_history",
        ),
        (
            ShmConfig {
                state_subscribers: 0,
                ..Default::default()
            },
            "state_subscribers",
        ),
        (
            ShmConfig {
                event_listeners: 65,
                ..Default::default()
            },
            "event_listeners",
        ),
        (
            ShmConfig {
                command_buffer: 0,
                ..Default::default()
            },
            "command_buffer",
        ),
        (
            ShmConfig {
                command_publishers: 0,
                ..Default::default()
            },
            "command_publishers",
        ),
    ];
    for (c, field) in cases {
        let e = c.validate().expect_err(field);
        assert!(
            matches!(e, ShmError::Config { field: f, .. } if f == field),
            "{e}"
        );
        assert!(e.to_string().contains(field), "{e}");
    }
}

/// The layout has no padding, and every field's size is count × element size.
#[test]
fn layout_is_packed_and_sizes_follow_the_capacities() {
    let expected_state = [
        ("stamp_ns", 8),
        ("seq", 8),
        ("command_seq", 8),
        ("n_joints", 4),
        ("n_links", 4),
        ("n_nodes", 4),
        ("flags", 4),
        ("joint_position", 32 * 8),
        ("joint_velocity", 32 * 8),
        ("joint_effort", 32 * 8),
        ("link_wrench", 16 * 6 * 8),
        ("support_wrench", 6 * 8),
        ("node_position", 16_384 * 3 * 4),
        ("node_contact", 16_384),
    ];
    let expected_command = [
        ("stamp_ns", 8),
        ("seq", 8),
        ("n_joints", 4),
        ("mode", 4),
        ("joint_target", 32 * 8),
        ("max_effort", 32 * 8),
    ];
    for (layout, expected, size) in [
        (
            state_layout(),
            &expected_state[..],
            std::mem::size_of::<StateSample>(),
        ),
        (
            command_layout(),
            &expected_command[..],
            std::mem::size_of::<CommandSample>(),
        ),
    ] {
        let mut offset = 0;
        assert_eq!(layout.len(), expected.len());
        for (f, (name, bytes)) in layout.iter().zip(expected) {
            assert_eq!((f.name, f.size, f.offset), (*name, *bytes, offset));
            offset += bytes;
        }
        assert_eq!(offset, size);
    }
    assert_eq!(std::mem::size_of::<StateSample>(), STATE_SAMPLE_SIZE);
    assert_eq!(std::mem::size_of::<CommandSample>(), COMMAND_SAMPLE_SIZE);
    // the names iceoryx2 matches across languages
    // SAFETY: type_name only returns the attribute's string
    unsafe {
        assert_eq!(
            <StateSample as ZeroCopySend>::type_name(),
            "rheograsp::StateSample"
        );
        assert_eq!(
            <CommandSample as ZeroCopySend>::type_name(),
            "rheograsp::CommandSample"
        );
    }
}

#[test]
fn command_validation_reasons() {
    let good = CommandSample::position(1, 0, &[0.1, 0.2]);
    validate_command(&good, 2).unwrap();
    let with = |f: &dyn Fn(&mut CommandSample)| {
        let mut c = good;
        f(&mut c);
        validate_command(&c, 2).unwrap_err()
    };
    assert_eq!(
        with(&|c| c.n_joints = 3),
        CommandRejection::JointCount {
            got: 3,
            expected: 2
        }
    );
    assert_eq!(with(&|c| c.mode = 1), CommandRejection::Mode(1));
    assert!(matches!(
        with(&|c| c.joint_target[1] = f64::NAN),
        CommandRejection::NonFiniteTarget { joint: 1, .. }
    ));
    assert!(matches!(
        with(&|c| c.joint_target[0] = f64::NEG_INFINITY),
        CommandRejection::NonFiniteTarget { joint: 0, .. }
    ));
    assert!(matches!(
        with(&|c| c.max_effort[1] = -0.5),
        CommandRejection::BadEffort { joint: 1, .. }
    ));
    assert!(matches!(
        with(&|c| c.max_effort[0] = f64::INFINITY),
        CommandRejection::BadEffort { joint: 0, .. }
    ));
    // entries past n_joints are not looked at
    let mut c = good;
    c.joint_target[5] = f64::NAN;
    validate_command(&c, 2).unwrap();
    // NaN effort = URDF limit, zero effort is allowed
    c.max_effort[0] = 0.0;
    validate_command(&c, 2).unwrap();
    let too_many = CommandSample {
        n_joints: 40,
        ..good
    };
    assert!(matches!(
        validate_command(&too_many, 40),
        Err(CommandRejection::JointCount { got: 40, .. })
    ));
}

fn fill_step(s: &mut StateSample, k: u64) {
    s.stamp_ns = k * 1_000;
    s.seq = k;
    s.command_seq = k / 3;
    s.n_joints = 2;
    s.n_links = 1;
    s.n_nodes = 10;
    s.joint_position[1] = k as f64;
    s.node_position[9] = [k as f32, 1.0, 2.0];
    s.node_contact[9] = 1;
}

#[test]
fn state_samples_arrive_in_order_with_their_values_and_an_event() {
    let c = config("roundtrip");
    let mut publisher = StatePublisher::new(&c).unwrap();
    let sub = StateSubscriber::open(&c, "t_sub", 64, Duration::from_secs(2)).unwrap();
    for k in 1..=50 {
        publisher.publish(|s| fill_step(s, k)).unwrap();
    }
    assert_eq!(publisher.published(), 50);
    assert!(sub.wait_event(Duration::from_secs(1)).unwrap() >= 1);
    for k in 1..=50 {
        let s = sub.try_recv().unwrap().expect("sample");
        assert_eq!((s.seq, s.stamp_ns, s.command_seq), (k, k * 1_000, k / 3));
        assert_eq!(s.joint_position[..3], [0.0, k as f64, 0.0]);
        assert_eq!(s.node_position[9], [k as f32, 1.0, 2.0]);
        assert_eq!(s.node_contact[9], 1);
        // the loaned sample was zeroed: nothing of earlier samples remains
        assert!(s.node_position[10..].iter().all(|p| *p == [0.0; 3]));
        assert!(s.link_wrench.iter().flatten().all(|v| *v == 0.0));
    }
    assert!(sub.try_recv().unwrap().is_none());
}

#[test]
fn inconsistent_counts_are_not_sent() {
    let c = config("counts");
    let mut publisher = StatePublisher::new(&c).unwrap();
    let sub = StateSubscriber::open(&c, "t_sub", 4, Duration::from_secs(2)).unwrap();
    let e = publisher.publish(|s| s.n_nodes = 16_385).unwrap_err();
    assert!(matches!(e, ShmError::InvalidState(_)), "{e}");
    assert!(sub.try_recv().unwrap().is_none());
    assert_eq!(publisher.published(), 0);
}

/// QoS: a subscriber that does not read loses its oldest samples; the
/// publisher never fails or waits.
#[test]
fn slow_subscriber_loses_oldest_samples_not_the_publisher() {
    let c = ShmConfig {
        state_buffer: 4,
        ..config("slow")
    };
    let mut publisher = StatePublisher::new(&c).unwrap();
    let sub = StateSubscriber::open(&c, "t_slow", 4, Duration::from_secs(2)).unwrap();
    for k in 1..=200 {
        publisher.publish(|s| fill_step(s, k)).unwrap();
    }
    let mut seqs = Vec::new();
    while let Some(s) = sub.try_recv().unwrap() {
        seqs.push(s.seq);
    }
    assert_eq!(seqs, vec![197, 198, 199, 200]);
}

#[test]
fn late_subscriber_gets_the_latest_sample_as_history() {
    let c = config("history");
    let mut publisher = StatePublisher::new(&c).unwrap();
    for k in 1..=5 {
        publisher.publish(|s| fill_step(s, k)).unwrap();
    }
    let sub = StateSubscriber::open(&c, "t_late", 4, Duration::from_secs(2)).unwrap();
    let _ = sub.wait_event(Duration::from_millis(1));
    // history is delivered on the publisher's next send
    publisher.publish(|s| fill_step(s, 6)).unwrap();
    let mut seqs = Vec::new();
    while let Some(s) = sub.try_recv().unwrap() {
        seqs.push(s.seq);
    }
    assert_eq!(seqs, vec![5, 6]);
}

#[test]
fn commands_are_checked_per_sender_and_counted() {
    let c = config("senders");
    let mut node_side = CommandSubscriber::new(&c, 2).unwrap();
    let a = CommandPublisher::open(&c, "t_planner_a", Duration::from_secs(2)).unwrap();
    let b = CommandPublisher::open(&c, "t_planner_b", Duration::from_secs(2)).unwrap();
    a.send(&CommandSample::position(1, 0, &[0.1, 0.2])).unwrap();
    b.send(&CommandSample::position(1, 0, &[0.3, 0.4])).unwrap(); // own sequence
    a.send(&CommandSample::position(1, 0, &[9.0, 9.0])).unwrap(); // replay
    a.send(&CommandSample::position(2, 0, &[f64::NAN, 0.0]))
        .unwrap();
    a.send(&CommandSample::position(3, 0, &[0.5])).unwrap(); // 1 joint
    a.send(&CommandSample::position(0, 0, &[0.0, 0.0])).unwrap(); // 0 never valid... from a
    a.send(&CommandSample::position(4, 0, &[0.5, 0.6])).unwrap();

    let mut accepted = Vec::new();
    let mut rejected = Vec::new();
    while let Some(r) = node_side.poll() {
        match r {
            Ok(c) => accepted.push((c.seq, c.joint_target[0], c.joint_target[1])),
            Err(e) => rejected.push(e),
        }
    }
    // order is kept per sender, not across senders
    accepted.sort_by(|x, y| x.partial_cmp(y).unwrap());
    assert_eq!(accepted, vec![(1, 0.1, 0.2), (1, 0.3, 0.4), (4, 0.5, 0.6)]);
    assert_eq!(rejected.len(), 4, "{rejected:?}");
    assert_eq!(
        rejected[0],
        CommandRejection::SeqNotIncreasing { seq: 1, last: 1 }
    );
    assert!(matches!(
        rejected[1],
        CommandRejection::NonFiniteTarget { joint: 0, .. }
    ));
    assert_eq!(
        rejected[2],
        CommandRejection::JointCount {
            got: 1,
            expected: 2
        }
    );
    assert_eq!(
        rejected[3],
        CommandRejection::SeqNotIncreasing { seq: 0, last: 1 }
    );
    let n = node_side.rejections();
    assert_eq!(
        (
            n.seq_not_increasing,
            n.non_finite_target,
            n.joint_count,
            n.total()
        ),
        (2, 1, 1, 4)
    );
    assert_eq!(node_side.accepted(), 3);
    assert!(node_side.take_last_rejection().is_some());
    assert!(node_side.take_last_rejection().is_none());
}

/// A flood between two steps costs at most `command_buffer` slots; the newest wins.
#[test]
fn command_flood_is_bounded_and_the_newest_wins() {
    let c = ShmConfig {
        command_buffer: 16,
        ..config("flood")
    };
    let mut node_side = CommandSubscriber::new(&c, 1).unwrap();
    let planner = CommandPublisher::open(&c, "t_flood", Duration::from_secs(2)).unwrap();
    for seq in 1..=10_000u64 {
        planner
            .send(&CommandSample::position(seq, 0, &[seq as f64]))
            .unwrap();
    }
    let latest = node_side.try_recv_latest().unwrap();
    assert_eq!((latest.seq, latest.joint_target[0]), (10_000, 10_000.0));
    assert_eq!(node_side.accepted(), 16);
    assert!(node_side.try_recv().is_none());
}

#[test]
fn second_node_on_the_same_prefix_is_refused_with_the_service_named() {
    let c = config("twice");
    let _first = StatePublisher::new(&c).unwrap();
    let e = StatePublisher::new(&c).err().expect("second publisher");
    assert!(e.to_string().contains(&c.state_service()), "{e}");
    assert!(CommandSubscriber::new(&c, 0).is_err());
}

fn dead_nodes_of(pid: u32) -> usize {
    let mut n = 0;
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state {
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.process_id().value() as u32 == pid)
            {
                n += 1;
            }
        }
        CallbackProgression::Continue
    })
    .unwrap();
    n
}

/// `kill -9` leaves shared memory and registered ports behind; the next
/// start cleans them and works.
#[test]
fn restart_after_kill_9_works() {
    let c = config("kill9");
    let mut child = Command::new(env!("CARGO_BIN_EXE_rheograsp"))
        .args(["shm-bench", "--commands", "10000000", "--prefix", &c.prefix])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id();
    {
        // the child publishes: its services exist and are alive
        let sub = StateSubscriber::open(&c, "t_watch", 4, Duration::from_secs(20)).unwrap();
        let t = Instant::now();
        while sub.try_recv().unwrap().is_none() {
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "child never published"
            );
            let _ = sub.wait_event(Duration::from_millis(50));
        }
    }
    child.kill().unwrap(); // SIGKILL: no destructor runs
    child.wait().unwrap();
    let t = Instant::now();
    while dead_nodes_of(pid) == 0 {
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "killed node not seen as dead"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    // restart on the same prefix (the child held the only state publisher slot)
    let mut publisher = StatePublisher::new(&c).unwrap();
    let mut commands = CommandSubscriber::new(&c, 2).unwrap();
    assert_eq!(dead_nodes_of(pid), 0, "stale nodes not cleaned");
    let sub = StateSubscriber::open(&c, "t_after", 4, Duration::from_secs(2)).unwrap();
    let planner = CommandPublisher::open(&c, "t_planner", Duration::from_secs(2)).unwrap();
    planner
        .send(&CommandSample::position(7, 0, &[0.1, 0.2]))
        .unwrap();
    let applied = commands.try_recv().unwrap().seq;
    publisher
        .publish(|s| {
            s.seq = 1;
            s.command_seq = applied;
        })
        .unwrap();
    let s = sub.try_recv().unwrap().expect("sample after restart");
    assert_eq!((s.seq, s.command_seq), (1, 7));
}
