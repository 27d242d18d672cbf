#![allow(clippy::needless_range_loop)] // link index loops mirror the FK formulas
//! Grasp dynamics of URDF hands on a rapier multibody (and the kinematic
//! mode): poses agree with forward kinematics, closing on nothing reaches
//! the target within the velocity limit, a finger stalls where the load
//! equals its effort limit (constant loads and contact springs coupled in
//! the staggered scheme, with and without the implicit stiffness estimate),
//! the mimic finger shares the drive, and the base carries every link.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rheograsp::hand::sim::BaseMotion;
use rheograsp::hand::{
    load_urdf_file, load_urdf_str, HandInputs, HandModel, HandSim, HandSimOptions, LoadOptions,
    SimMode, Wrench,
};

const H: f64 = 1e-3;

fn shipped(name: &str) -> HandModel {
    load_urdf_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("urdf")
            .join(name),
        &LoadOptions::default(),
    )
    .unwrap()
}

/// One prismatic finger (50 g) closing along −y (q decreasing), 20 N.
const ONE_FINGER: &str = r#"<robot name="one">
  <link name="base"><inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
  <link name="finger"><inertial><origin xyz="0 0.005 0.02"/><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="2e-6"/></inertial>
    <collision><origin xyz="0 0.005 0.02"/><geometry><box size="0.02 0.01 0.04"/></geometry></collision></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="finger"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="20" velocity="0.1"/></joint>
</robot>"#;

fn one_finger() -> HandModel {
    load_urdf_str(
        ONE_FINGER,
        Path::new("one.urdf"),
        Path::new("."),
        &LoadOptions::default(),
    )
    .unwrap()
}

fn sim(model: HandModel, q0: Option<Vec<f64>>, mode: SimMode) -> HandSim {
    HandSim::new(
        model,
        HandSimOptions {
            mode,
            initial_positions: q0,
            ..Default::default()
        },
    )
    .unwrap()
}

fn pose_err(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

/// A tilted revolute joint under a rotated origin, a continuous joint and a
/// mimic with gain and offset: rapier's joint frames and signs must give
/// the same link poses as the URDF forward kinematics.
const TWISTED: &str = r#"<robot name="twisted">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.01 0 0"/><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="l2"><inertial><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0 0.01 0"/><mass value="0.05"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <link name="l4"/>
  <joint name="a" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.02 -0.01 0.03" rpy="0.3 -0.2 0.5"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <joint name="b" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.04 0 0" rpy="0 0.4 0"/><axis xyz="1 0 0"/></joint>
  <joint name="c" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.02" rpy="0.1 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-0.02" upper="0.02" effort="5" velocity="0.5"/>
    <mimic joint="a" multiplier="0.01" offset="0.003"/></joint>
  <joint name="d" type="fixed"><parent link="l3"/><child link="l4"/><origin xyz="0 0 0.01" rpy="0 0 1"/></joint>
</robot>"#;

#[test]
fn rapier_poses_match_forward_kinematics() {
    let m = load_urdf_str(
        TWISTED,
        Path::new("t.urdf"),
        Path::new("."),
        &LoadOptions::default(),
    )
    .unwrap();
    let (q0, _) = m
        .joint_positions(&[("a".into(), 0.6), ("b".into(), -2.0)])
        .unwrap();
    let x_wb = Isometry3::from_parts(
        Translation3::new(0.1, 0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.2, 0.1, -0.4),
    );
    let mut s = HandSim::new(
        m.clone(),
        HandSimOptions {
            gravity: Vector3::zeros(),
            initial_positions: Some(q0.clone()),
            initial_base_pose: x_wb,
            ..Default::default()
        },
    )
    .unwrap();
    let st = s.step(H, &HandInputs::default()).unwrap().clone();
    for (i, _) in m.joints.iter().enumerate() {
        assert!(
            (st.joint_positions[i] - q0[i]).abs() < 1e-9,
            "joint {i}: {} vs {}",
            st.joint_positions[i],
            q0[i]
        );
    }
    let x = m.forward_kinematics(&q0);
    for (li, l) in m.links.iter().enumerate() {
        let (dp, da) = pose_err(&st.link_poses[li], &(x_wb * x[li]));
        assert!(dp < 1e-9 && da < 1e-9, "{}: {dp} m, {da} rad", l.name);
    }
    // the mimic joint's coupling holds while the leader moves
    let inputs = s.targets_by_name(&[("a", -0.4), ("b", 1.0)]).unwrap();
    for _ in 0..1500 {
        s.step(H, &inputs).unwrap();
    }
    let st = s.state();
    let (ia, ic) = (m.joint_index("a").unwrap(), m.joint_index("c").unwrap());
    assert!(
        (st.joint_positions[ia] + 0.4).abs() < 1e-4,
        "a = {}",
        st.joint_positions[ia]
    );
    assert!((st.joint_positions[ic] - (0.01 * st.joint_positions[ia] + 0.003)).abs() < 1e-7);
    let (q, _) = m
        .joint_positions(&[
            ("a".into(), st.joint_positions[ia]),
            ("b".into(), st.joint_positions[m.joint_index("b").unwrap()]),
        ])
        .unwrap();
    let x = m.forward_kinematics(&q);
    for (li, l) in m.links.iter().enumerate() {
        let (dp, da) = pose_err(&st.link_poses[li], &(x_wb * x[li]));
        assert!(dp < 1e-7 && da < 1e-6, "{}: {dp} m, {da} rad", l.name);
    }
}

#[test]
fn closing_on_nothing_reaches_the_target_within_the_velocity_limit() {
    // gripper: 40 mm open -> 10 mm, 0.1 m/s limit: 0.3 s of travel
    let m = shipped("parallel_gripper.urdf");
    let (il, ir) = (
        m.joint_index("left_finger_joint").unwrap(),
        m.joint_index("right_finger_joint").unwrap(),
    );
    let mut q0 = vec![0.0; m.joints.len()];
    q0[il] = 0.04;
    for mode in [SimMode::Dynamic, SimMode::Kinematic] {
        let mut s = sim(m.clone(), Some(q0.clone()), mode);
        let inputs = s.targets_by_name(&[("left_finger_joint", 0.01)]).unwrap();
        let mut vmax: f64 = 0.0;
        let mut at_half = 0.0;
        for k in 0..800 {
            let st = s.step(H, &inputs).unwrap();
            vmax = vmax.max(st.joint_velocities[il].abs());
            if k == 149 {
                at_half = st.joint_positions[il];
            }
        }
        let st = s.state();
        assert!(
            (st.joint_positions[il] - 0.01).abs() < 2e-5,
            "{mode:?}: {}",
            st.joint_positions[il]
        );
        assert!(
            (st.joint_positions[ir] - st.joint_positions[il]).abs() < 1e-9,
            "mimic follows"
        );
        assert!(vmax <= 0.1 * 1.05, "{mode:?}: velocity limit, got {vmax}");
        // after 0.15 s the set-point is at 40 - 15 mm; the finger tracks it
        assert!((at_half - 0.025).abs() < 1.5e-3, "{mode:?}: {at_half}");
        assert!(st.joint_velocities[il].abs() < 1e-3);
    }
    // three-finger hand under gravity: every joint to its target
    let m = shipped("three_finger_hand.urdf");
    let targets: Vec<(&str, f64)> = vec![
        ("left_proximal_joint", 0.8),
        ("left_distal_joint", 0.5),
        ("middle_proximal_joint", -0.3),
        ("middle_distal_joint", 0.4),
        ("right_proximal_joint", 1.0),
        ("right_distal_joint", 1.2),
    ];
    let mut s = sim(m.clone(), None, SimMode::Dynamic);
    let inputs = s.targets_by_name(&targets).unwrap();
    for _ in 0..2000 {
        s.step(H, &inputs).unwrap();
    }
    for (n, t) in &targets {
        let q = s.state().joint_positions[m.joint_index(n).unwrap()];
        assert!((q - t).abs() < 1e-4, "{n}: {q} vs {t}");
    }
}

fn push(model: &HandModel, link: &str, f: Vector3<f64>) -> Vec<Wrench> {
    let mut w = vec![Wrench::default(); model.links.len()];
    w[model.link_index(link).unwrap()].force = f;
    w
}

#[test]
fn a_constant_load_beyond_the_effort_limit_stalls_the_finger() {
    let m = one_finger();
    let i = m.joint_index("slide").unwrap();
    for mode in [SimMode::Dynamic, SimMode::Kinematic] {
        // closing (q -> 0.01) against +y loads of 15 N (< 20 N) and 25 N (> 20 N)
        for (load, reaches) in [(15.0, true), (25.0, false)] {
            let mut s = sim(m.clone(), Some(vec![0.03]), mode);
            let mut inputs = s.targets_by_name(&[("slide", 0.01)]).unwrap();
            inputs.external_wrenches = push(&m, "finger", Vector3::new(0.0, load, 0.0));
            for _ in 0..1500 {
                s.step(H, &inputs).unwrap();
            }
            let st = s.state();
            let (q, tau) = (st.joint_positions[i], st.joint_efforts[i]);
            if mode == SimMode::Kinematic {
                // ideal position control: there, and the effort is what it takes
                assert!((q - 0.01).abs() < 1e-12);
                assert!((tau + load).abs() < 1e-9, "kinematic effort {tau}");
                continue;
            }
            if reaches {
                assert!((q - 0.01).abs() < 1e-4, "{load} N: q = {q}");
                // the servo balances the load: τ = −F within 5 %
                assert!((tau + load).abs() < 0.05 * load, "{load} N: τ = {tau}");
            } else {
                // saturated at the effort limit, pushed back open to the stop
                assert!((tau + 20.0).abs() < 1e-12, "τ = {tau}");
                assert!(q > 0.03, "pushed open: q = {q}");
            }
        }
    }
}

/// Runs a finger closing on a contact spring of stiffness k (N/m) whose
/// surface is at q_wall, coupled in the staggered scheme: the force of
/// step n comes from the pose after step n−1. Returns (final force,
/// final q, peak-to-peak q over the last 0.2 s).
fn press_on_spring(k: f64, q_wall: f64, implicit: bool) -> (f64, f64, f64) {
    let m = one_finger();
    let i = m.joint_index("slide").unwrap();
    let fl = m.link_index("finger").unwrap();
    let mut s = sim(m.clone(), Some(vec![0.03]), SimMode::Dynamic);
    let mut inputs = s.targets_by_name(&[("slide", 0.0)]).unwrap();
    let mut f = 0.0;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    let n = 1500;
    for step in 0..n {
        let q = s.state().joint_positions[i];
        let pen = (q_wall - q).max(0.0);
        f = k * pen;
        inputs.external_wrenches = push(&m, "finger", Vector3::new(0.0, f, 0.0));
        if implicit {
            let mut ks = vec![None; m.links.len()];
            if pen > 0.0 {
                ks[fl] = Some(Matrix3::from_diagonal(&Vector3::new(0.0, k, 0.0)));
            }
            inputs.contact_stiffness = ks;
        }
        let q = s.step(H, &inputs).unwrap().joint_positions[i];
        if !q.is_finite() {
            return (f64::NAN, q, f64::INFINITY);
        }
        if step >= n - 200 {
            lo = lo.min(q);
            hi = hi.max(q);
        }
    }
    (f, s.state().joint_positions[i], hi - lo)
}

#[test]
fn closing_on_a_contact_stalls_at_the_effort_limit_without_chatter() {
    // soft food contact, 2e4 N/m: plain staggering is stable (ω_c h = 0.63)
    let (f, q, p2p) = press_on_spring(2e4, 0.02, false);
    assert!(
        (f - 20.0).abs() < 0.05 * 20.0,
        "force {f} N vs the 20 N effort limit"
    );
    assert!((q - (0.02 - 20.0 / 2e4)).abs() < 5e-5, "q = {q}");
    assert!(p2p < 1e-6, "chatter: {p2p} m peak to peak");
    // stiff contact, 1e6 N/m (ω_c h = 4.5): the lagged force alone chatters ...
    let (_, _, p2p_explicit) = press_on_spring(1e6, 0.02, false);
    // ... the implicit stiffness estimate settles it at the effort limit
    let (f, q, p2p) = press_on_spring(1e6, 0.02, true);
    assert!((f - 20.0).abs() < 0.05 * 20.0, "implicit: force {f} N");
    assert!((q - (0.02 - 20.0 / 1e6)).abs() < 2e-6, "implicit: q = {q}");
    assert!(p2p < 1e-7, "implicit: {p2p} m peak to peak");
    assert!(
        p2p_explicit > 100.0 * p2p.max(1e-9),
        "explicit lagged coupling at 1e6 N/m: {p2p_explicit}"
    );
}

#[test]
fn the_mimic_finger_shares_the_drive_squeeze_force_is_half_the_effort() {
    // both pads on springs: left pad pushed +y, right pad −y (the object);
    // the leader's 140 N generalized effort loads two fingers: 70 N each.
    let m = shipped("parallel_gripper.urdf");
    let il = m.joint_index("left_finger_joint").unwrap();
    let ir = m.joint_index("right_finger_joint").unwrap();
    let (ll, lr) = (
        m.link_index("left_finger").unwrap(),
        m.link_index("right_finger").unwrap(),
    );
    let mut q0 = vec![0.0; m.joints.len()];
    q0[il] = 0.03;
    let mut s = sim(m.clone(), Some(q0), SimMode::Dynamic);
    let mut inputs = s.targets_by_name(&[("left_finger_joint", 0.0)]).unwrap();
    let (k, half_width) = (5e4, 0.02);
    let (mut fl, mut fr) = (0.0, 0.0);
    for _ in 0..1500 {
        let st = s.state();
        fl = k * (half_width - st.joint_positions[il]).max(0.0);
        fr = k * (half_width - st.joint_positions[ir]).max(0.0);
        let mut w = vec![Wrench::default(); m.links.len()];
        w[ll].force = Vector3::new(0.0, fl, 0.0);
        w[lr].force = Vector3::new(0.0, -fr, 0.0);
        inputs.external_wrenches = w;
        s.step(H, &inputs).unwrap();
    }
    assert!((fl - 70.0).abs() < 0.05 * 70.0, "left pad {fl} N");
    assert!((fr - 70.0).abs() < 0.05 * 70.0, "right pad {fr} N");
    assert!(
        (s.state().joint_efforts[il] + 140.0).abs() < 1e-9,
        "saturated drive"
    );
    assert_eq!(
        s.state().joint_efforts[ir],
        0.0,
        "the mimic joint is passive"
    );
}

#[test]
fn base_motion_carries_every_link() {
    let m = shipped("parallel_gripper.urdf");
    let il = m.joint_index("left_finger_joint").unwrap();
    let mut q0 = vec![0.0; m.joints.len()];
    q0[il] = 0.02;
    let to = Isometry3::from_parts(
        Translation3::new(0.1, -0.05, 0.3),
        UnitQuaternion::from_euler_angles(0.0, 0.3, 0.5),
    );
    let motion = BaseMotion {
        from: Isometry3::identity(),
        to,
        start: 0.1,
        duration: 0.5,
    };
    for mode in [SimMode::Dynamic, SimMode::Kinematic] {
        let mut s = sim(m.clone(), Some(q0.clone()), mode);
        let mut inputs = s.targets_by_name(&[("left_finger_joint", 0.02)]).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..900 {
            let t = (k + 1) as f64 * H;
            inputs.base_pose = Some(motion.pose_at(t));
            let st = s.step(H, &inputs).unwrap();
            let (q, _) = m
                .joint_positions(&[("left_finger_joint".into(), st.joint_positions[il])])
                .unwrap();
            let x = m.forward_kinematics(&q);
            let x_wb = st.link_poses[m.root];
            let (dp, da) = pose_err(&x_wb, &motion.pose_at(t));
            assert!(dp < 1e-12 && da < 1e-12, "{mode:?} base at t = {t}: {dp} m");
            for li in 0..m.links.len() {
                let (dp, da) = pose_err(&st.link_poses[li], &(x_wb * x[li]));
                worst = worst.max(dp);
                assert!(
                    dp < 1e-7 && da < 1e-7,
                    "{mode:?} link {li} at t = {t}: {dp} m {da} rad"
                );
            }
            // the finger holds its opening while carried (servo against inertia and gravity)
            assert!(
                (st.joint_positions[il] - 0.02).abs() < 2e-4,
                "{mode:?} q = {}",
                st.joint_positions[il]
            );
        }
        let st = s.state();
        let (dp, _) = pose_err(&st.link_poses[m.root], &to);
        assert!(dp < 1e-12);
        let gc = st.link_poses[m.link_index("grasp_center").unwrap()]
            .translation
            .vector;
        let expect = to * nalgebra::Point3::new(0.0, 0.0, 0.11);
        assert!(
            (gc - expect.coords).norm() < 1e-7,
            "{mode:?}: grasp centre {gc:?}"
        );
        // at rest again: link velocities ~ 0
        for v in &st.link_linear_velocities {
            assert!(v.norm() < 1e-2, "{mode:?}: {v:?}");
        }
        let _ = worst;
    }
}

/// Generalized forces of constant world wrenches (about link origins) and
/// of the links' weights on the actuated joints, by virtual work:
/// `Q_j = Σ_L f_L · ∂p_L/∂q_j + t_L · ∂θ_L/∂q_j + m_L g · ∂c_L/∂q_j`, the
/// derivatives by central differences of the URDF forward kinematics (the
/// mimic joints follow their leader inside `joint_positions`). Independent
/// of the simulator's Jacobian code.
fn virtual_work(
    m: &HandModel,
    x_wb: &Isometry3<f64>,
    q_named: &[(String, f64)],
    w: &[Wrench],
    g: &Vector3<f64>,
) -> Vec<(usize, f64)> {
    let eps = 1e-6;
    let poses = |named: &[(String, f64)]| {
        let (q, clamped) = m.joint_positions(named).unwrap();
        assert!(clamped.is_empty(), "keep away from the limits");
        m.forward_kinematics(&q)
            .into_iter()
            .map(|x| x_wb * x)
            .collect::<Vec<_>>()
    };
    let mut out = Vec::new();
    for (k, (name, v)) in q_named.iter().enumerate() {
        let mut plus = q_named.to_vec();
        let mut minus = q_named.to_vec();
        plus[k].1 = v + eps;
        minus[k].1 = v - eps;
        let (xp, xm) = (poses(&plus), poses(&minus));
        let mut qj = 0.0;
        for li in 0..m.links.len() {
            let dp = (xp[li].translation.vector - xm[li].translation.vector) / (2.0 * eps);
            let dth = (xp[li].rotation * xm[li].rotation.inverse()).scaled_axis() / (2.0 * eps);
            qj += w[li].force.dot(&dp) + w[li].torque.dot(&dth);
            if let Some(i) = &m.links[li].inertial {
                let c = |x: &Isometry3<f64>| (x * i.x_li).translation.vector;
                let dc = (c(&xp[li]) - c(&xm[li])) / (2.0 * eps);
                qj += i.mass * g.dot(&dc);
            }
        }
        out.push((m.joint_index(name).unwrap(), qj));
    }
    out
}

/// Wrenches of a few newtons and centinewton-metres on every link but the
/// base, different on each.
fn some_wrenches(m: &HandModel, scale: f64) -> Vec<Wrench> {
    (0..m.links.len())
        .map(|li| {
            if li == m.root {
                return Wrench::default();
            }
            let t = li as f64;
            Wrench {
                force: scale
                    * Vector3::new(
                        (1.3 * t).sin(),
                        (0.7 * t + 1.0).cos(),
                        0.5 - (0.9 * t).sin(),
                    ),
                torque: 0.01 * scale * Vector3::new((2.1 * t).cos(), (1.1 * t).sin(), 0.3),
            }
        })
        .collect()
}

/// Kinematic mode: the efforts are the generalized forces the joints must
/// supply, `τ = −Jᵀ w` (weights included); dynamic mode, once at rest: the
/// servos hold the same loads. Both shipped hands, a tilted base.
#[test]
fn efforts_at_rest_are_the_static_generalized_forces() {
    let x_wb = Isometry3::from_parts(
        Translation3::new(0.05, -0.02, 0.4),
        UnitQuaternion::from_euler_angles(0.3, -0.5, 0.8),
    );
    let g = Vector3::new(0.0, 0.0, -9.81);
    // (hand file, targets, wrench scale)
    type Case<'a> = (&'a str, Vec<(&'a str, f64)>, f64);
    let cases: Vec<Case> = vec![
        (
            "three_finger_hand.urdf",
            vec![
                ("left_proximal_joint", 0.6),
                ("left_distal_joint", 0.4),
                ("middle_proximal_joint", -0.2),
                ("middle_distal_joint", 0.3),
                ("right_proximal_joint", 0.9),
                ("right_distal_joint", 0.7),
            ],
            0.5,
        ),
        (
            "parallel_gripper.urdf",
            vec![("left_finger_joint", 0.025)],
            10.0,
        ),
    ];
    for (file, targets, scale) in cases {
        let m = shipped(file);
        let w = some_wrenches(&m, scale);
        let named: Vec<(String, f64)> = targets.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        let q_exp = virtual_work(&m, &x_wb, &named, &w, &g);
        let (q0, _) = m.joint_positions(&named).unwrap();
        for mode in [SimMode::Kinematic, SimMode::Dynamic] {
            let mut s = HandSim::new(
                m.clone(),
                HandSimOptions {
                    mode,
                    gravity: g,
                    initial_positions: Some(q0.clone()),
                    initial_base_pose: x_wb,
                    ..Default::default()
                },
            )
            .unwrap();
            let mut inputs = s.targets_by_name(&targets).unwrap();
            inputs.external_wrenches = w.clone();
            for _ in 0..3000 {
                s.step(H, &inputs).unwrap();
            }
            let st = s.state();
            for &(j, qj) in &q_exp {
                let tau = st.joint_efforts[j];
                let tol = match mode {
                    SimMode::Kinematic => 1e-7 * qj.abs().max(1e-3),
                    // at rest: the servo's integral holds the load
                    SimMode::Dynamic => 1e-5 * qj.abs().max(1e-2),
                };
                assert!(
                    (tau + qj).abs() < tol,
                    "{file} {mode:?} {}: τ = {tau}, −Q = {}",
                    m.joints[j].name,
                    -qj
                );
                assert!(
                    (st.joint_positions[j] - q0[j]).abs() < 1e-4,
                    "{file} {mode:?} {} at {} vs {}",
                    m.joints[j].name,
                    st.joint_positions[j],
                    q0[j]
                );
            }
            // the mimic joints follow exactly, their efforts are 0
            for (j, joint) in m.joints.iter().enumerate() {
                if let Some(mm) = joint.mimic {
                    let want = mm.multiplier * st.joint_positions[mm.leader] + mm.offset;
                    assert!((st.joint_positions[j] - want).abs() < 1e-9);
                    assert_eq!(st.joint_efforts[j], 0.0);
                }
            }
        }
    }
}

#[test]
fn option_defaults_are_the_documented_ones_and_bad_inputs_are_named() {
    let o = HandSimOptions::default();
    assert_eq!(o.mode, SimMode::Dynamic);
    assert_eq!(o.gravity, Vector3::new(0.0, 0.0, -9.81));
    assert_eq!(o.servo_bandwidth, 25.0);
    assert_eq!(o.servo_damping_ratio, 1.0);
    assert_eq!(o.drive_damping_ratio, 0.1);
    assert_eq!(o.min_link_mass, 1e-3);
    assert_eq!(o.initial_positions, None);
    assert_eq!(o.initial_base_pose, Isometry3::identity());
    o.validate().unwrap();
    for (bad, field) in [
        (
            HandSimOptions {
                servo_bandwidth: 0.0,
                ..Default::default()
            },
            "servo_bandwidth",
        ),
        (
            HandSimOptions {
                drive_damping_ratio: -0.1,
                ..Default::default()
            },
            "drive_damping_ratio",
        ),
        (
            HandSimOptions {
                min_link_mass: f64::NAN,
                ..Default::default()
            },
            "min_link_mass",
        ),
        (
            HandSimOptions {
                initial_positions: Some(vec![0.0, 0.0]),
                ..Default::default()
            },
            "initial_positions",
        ),
    ] {
        let e = HandSim::new(one_finger(), bad).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
    let m = one_finger();
    let mut s = sim(m.clone(), None, SimMode::Dynamic);
    let hold = s.hold();
    assert!(s
        .step(0.0, &hold)
        .unwrap_err()
        .to_string()
        .contains("step h"));
    let mut inputs = s.hold();
    inputs.external_wrenches = vec![Wrench::default(); 1];
    let e = s.step(H, &inputs).unwrap_err().to_string();
    assert!(e.contains("external_wrenches"), "{e}");
    inputs.external_wrenches = push(&m, "finger", Vector3::new(f64::NAN, 0.0, 0.0));
    let e = s.step(H, &inputs).unwrap_err().to_string();
    assert!(e.contains("`finger`"), "{e}");
    let e = s
        .step(H, &s.targets_by_name(&[("slide", f64::INFINITY)]).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("slide"), "{e}");
    assert!(s.targets_by_name(&[("nope", 0.0)]).is_err());
    // nothing of the bad steps was applied
    assert_eq!(s.state().t, 0.0);
}

/// A step rejected for a bad input changes nothing: a valid target given
/// for an earlier joint in the same call is not applied either (the
/// targets, set-points, joint values and time stay as they were), in both
/// modes, for each kind of bad input.
#[test]
fn a_rejected_command_leaves_every_set_point_unchanged() {
    let m = shipped("three_finger_hand.urdf");
    let nj = m.joints.len();
    let j = |n: &str| m.joint_index(n).unwrap();
    for mode in [SimMode::Dynamic, SimMode::Kinematic] {
        let mut s = sim(m.clone(), None, mode);
        // half-way through a closing move, so that the set-points are in motion
        let go = s
            .targets_by_name(&[
                ("left_proximal_joint", 0.8),
                ("left_distal_joint", 0.6),
                ("right_proximal_joint", 0.8),
            ])
            .unwrap();
        for _ in 0..100 {
            s.step(H, &go).unwrap();
        }
        let before = (
            s.joint_targets(),
            s.joint_setpoints(),
            s.state().joint_positions.clone(),
            s.state().t,
        );
        assert!(before.1[j("left_proximal_joint")].unwrap() > 0.05);
        let bads: Vec<(&str, HandInputs)> = vec![
            ("a non-finite target after a valid one", {
                let mut t = vec![None; nj];
                t[j("left_proximal_joint")] = Some(0.1);
                t[j("right_distal_joint")] = Some(f64::NAN);
                HandInputs {
                    targets: t,
                    ..Default::default()
                }
            }),
            ("a negative effort limit", {
                let mut t = vec![None; nj];
                t[j("left_proximal_joint")] = Some(0.0);
                let mut e = vec![None; nj];
                e[j("right_proximal_joint")] = Some(-1.0);
                HandInputs {
                    targets: t,
                    max_effort: e,
                    ..Default::default()
                }
            }),
            ("a non-finite base pose", {
                let mut t = vec![None; nj];
                t[j("middle_proximal_joint")] = Some(0.3);
                HandInputs {
                    targets: t,
                    base_pose: Some(Isometry3::translation(f64::NAN, 0.0, 0.0)),
                    ..Default::default()
                }
            }),
            ("a non-finite contact stiffness", {
                let mut t = vec![None; nj];
                t[j("left_distal_joint")] = Some(0.0);
                let mut k = vec![None; m.links.len()];
                k[m.link_index("right_distal").unwrap()] =
                    Some(Matrix3::from_diagonal_element(f64::INFINITY));
                HandInputs {
                    targets: t,
                    contact_stiffness: k,
                    ..Default::default()
                }
            }),
        ];
        for (what, bad) in bads {
            assert!(s.step(H, &bad).is_err(), "{mode:?}: {what} accepted");
            let after = (
                s.joint_targets(),
                s.joint_setpoints(),
                s.state().joint_positions.clone(),
                s.state().t,
            );
            assert_eq!(after, before, "{mode:?}: {what} changed the hand");
        }
        // and the move carries on as if nothing had happened
        s.step(H, &go).unwrap();
        assert_eq!(s.joint_targets(), before.0);
    }
}

/// Dynamic mode, the one-finger hand: closing with a 5 N effort limit onto
/// a contact spring (2·10⁴ N/m at q = 20 mm) stalls at 5 N while the
/// set-point runs on to the closed target. An "open" command that gives no
/// effort limit must (a) move open at once — the joint never closes further
/// into the contact, the drive never pushes closed as hard as the 5 N of
/// the stall and the finger is out of the contact within 40 ms (before the
/// fix it pushed 20 N closed, 1 mm deeper, for 0.2 s) — and
/// (b) use the URDF's 20 N limit, not the last command's 5 N: once out of
/// contact a 10 N closing load (more than 5 N) is held at the open target.
#[test]
fn open_after_a_stall_moves_open_at_once_with_the_urdf_effort() {
    let m = one_finger();
    let i = m.joint_index("slide").unwrap();
    let (k, q_wall) = (2e4, 0.02);
    let mut s = sim(m.clone(), Some(vec![0.03]), SimMode::Dynamic);
    let mut close = s.targets_by_name(&[("slide", 0.0)]).unwrap();
    close.max_effort = vec![Some(5.0)];
    let spring = |q: f64| k * (q_wall - q).max(0.0);
    for _ in 0..800 {
        let q = s.state().joint_positions[i];
        close.external_wrenches = push(&m, "finger", Vector3::new(0.0, spring(q), 0.0));
        s.step(H, &close).unwrap();
    }
    let q_stall = s.state().joint_positions[i];
    assert!(
        (spring(q_stall) - 5.0).abs() < 0.05 * 5.0,
        "stalled at {} N",
        spring(q_stall)
    );
    let lead = q_stall - s.joint_setpoints()[i].unwrap();
    assert!(lead > 0.01, "the set-point ran ahead by {lead} m");
    // open, no effort limit given
    let mut open = s.targets_by_name(&[("slide", 0.03)]).unwrap();
    let mut min_effort = f64::INFINITY;
    let mut reached = None;
    let mut left = None;
    for step in 0..800 {
        let q = s.state().joint_positions[i];
        // 10 N closing load (−y) once the finger has left the contact
        let load = if q > q_wall + 1e-3 { -10.0 } else { 0.0 };
        open.external_wrenches = push(&m, "finger", Vector3::new(0.0, spring(q) + load, 0.0));
        let st = s.step(H, &open).unwrap();
        let q = st.joint_positions[i];
        min_effort = min_effort.min(st.joint_efforts[i]);
        assert!(
            q >= q_stall - 1e-7,
            "step {step}: the joint closed from {q_stall} to {q}"
        );
        if step == 5 {
            assert!(q > q_stall + 1e-6, "not opening after 5 ms: {q}");
        }
        if reached.is_none() && (q - 0.03).abs() < 5e-5 {
            reached = Some(step);
        }
        if left.is_none() && q > q_wall + 1e-3 {
            left = Some(step);
        }
        open.targets = Vec::new();
    }
    assert!(
        min_effort > -5.0 - 1e-9,
        "the drive pushed closed with {min_effort} N after the open command"
    );
    // out of the contact (1.25 mm) within 40 ms: before the fix the
    // set-point needed 0.2 s to come back from the closed target
    let left = left.expect("never left the contact");
    assert!(left < 40, "left the contact after {left} steps");
    // at the target once the servo's integral has taken up the 10 N load
    // (a proportional error of 10 N / (m ω²) ≈ 8 mm when it comes)
    let reached = reached.expect("the open target was never reached");
    assert!(reached < 600, "reached after {reached} steps");
    let st = s.state();
    assert!((st.joint_positions[i] - 0.03).abs() < 5e-5);
    assert!(
        (st.joint_efforts[i] - 10.0).abs() < 0.05 * 10.0,
        "holds the 10 N load with {} N (the URDF limit is 20 N, the last command's 5 N)",
        st.joint_efforts[i]
    );
}
