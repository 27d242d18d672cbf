//! URDF hands: forward kinematics of the shipped hands against poses worked
//! out by hand (mimic included), the loader's coverage (continuous joints,
//! `package://` meshes in binary/ASCII STL and OBJ, mimic chains with the
//! leader later in the file), `rheograsp hand` JSON, and the URDF error
//! cases (clear message naming the element, non-zero exit, no panic).

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::{Isometry3, Point3, Vector3};
use rheograsp::hand::{
    load_urdf_file, load_urdf_str, CollisionShape, HandError, LoadOptions, PackageResolver,
};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rheograsp"))
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b}");
}

fn close_v(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64, what: &str) {
    assert!((a - b).norm() <= tol, "{what}: {a:?} vs {b:?}");
}

fn no_packages() -> LoadOptions {
    LoadOptions {
        packages: PackageResolver::default(),
    }
}

/// Rotation about the unit axis (0, s, 0) by angle θ, built from Rodrigues'
/// formula directly (not from nalgebra's axis-angle).
fn rot_y_sign(s: f64, th: f64) -> nalgebra::Matrix3<f64> {
    let (c, sn) = (th.cos(), (s * th).sin());
    nalgebra::Matrix3::new(c, 0.0, sn, 0.0, 1.0, 0.0, -sn, 0.0, c)
}

#[test]
fn parallel_gripper_fk_with_mimic() {
    let m = load_urdf_file(&repo("urdf/parallel_gripper.urdf"), &no_packages()).unwrap();
    assert_eq!(m.links[m.root].name, "base_link");
    let q_open = 0.031;
    let (q, clamped) = m
        .joint_positions(&[("left_finger_joint".into(), q_open)])
        .unwrap();
    assert!(clamped.is_empty());
    let x = m.forward_kinematics(&q);
    let li = |n: &str| m.link_index(n).unwrap();
    // left pad's inner face at y = +q, right at y = -q (mimic, multiplier 1, axis -y)
    close_v(
        &x[li("left_finger")].translation.vector,
        &Vector3::new(0.0, q_open, 0.07),
        1e-15,
        "left finger",
    );
    close_v(
        &x[li("right_finger")].translation.vector,
        &Vector3::new(0.0, -q_open, 0.07),
        1e-15,
        "right finger (mimic)",
    );
    close_v(
        &x[li("grasp_center")].translation.vector,
        &Vector3::new(0.0, 0.0, 0.11),
        1e-15,
        "grasp center",
    );
    // pad collision: centre at (0, q + 0.0015, 0.07 + 0.04) with a 3 mm thickness
    let lf = &m.links[li("left_finger")];
    let pad = lf
        .collisions
        .iter()
        .find(|c| c.name.as_deref() == Some("left_pad"))
        .unwrap();
    let p = (x[li("left_finger")] * pad.x_lc).translation.vector;
    close_v(
        &p,
        &Vector3::new(0.0, q_open + 0.0015, 0.11),
        1e-15,
        "left pad",
    );
    match &pad.shape {
        CollisionShape::Box { size } => close_v(size, &Vector3::new(0.02, 0.003, 0.02), 0.0, "pad"),
        other => panic!("pad is {other:?}"),
    }
    // Effort/travel as documented: 0..40 mm, 140 N generalized (70 N grip)
    let j = &m.joints[m.joint_index("left_finger_joint").unwrap()];
    let l = j.limits.unwrap();
    assert_eq!((l.lower, l.upper, l.effort), (0.0, 0.04, 140.0));
    let r = &m.joints[m.joint_index("right_finger_joint").unwrap()];
    assert_eq!(
        r.mimic.unwrap().leader,
        m.joint_index("left_finger_joint").unwrap()
    );
    // Realistic masses: 0.75 kg + 2 x 60 g
    close(m.total_mass(), 0.87, 1e-12, "mass");
}

#[test]
fn three_finger_hand_fk() {
    let m = load_urdf_file(&repo("urdf/three_finger_hand.urdf"), &no_packages()).unwrap();
    assert_eq!(m.links[m.root].name, "palm_link");
    assert_eq!(m.actuated_joints().count(), 6);
    let (t1, t2) = (0.4_f64, 0.7_f64);
    let (r1, r2) = (0.3_f64, 0.2_f64);
    let (m1, m2) = (-0.3_f64, 0.5_f64);
    let (q, _) = m
        .joint_positions(&[
            ("left_proximal_joint".into(), t1),
            ("left_distal_joint".into(), t2),
            ("right_proximal_joint".into(), r1),
            ("right_distal_joint".into(), r2),
            ("middle_proximal_joint".into(), m1),
            ("middle_distal_joint".into(), m2),
        ])
        .unwrap();
    let x = m.forward_kinematics(&q);
    let li = |n: &str| m.link_index(n).unwrap();
    // left finger: axis -y, curls towards +x: a point (0, 0, -L) of a phalanx
    // at angle θ goes to (L sin θ, 0, -L cos θ).
    let p_ld = Vector3::new(-0.06 + 0.045 * t1.sin(), 0.0, -0.045 * t1.cos());
    close_v(
        &x[li("left_distal")].translation.vector,
        &p_ld,
        1e-15,
        "left distal origin",
    );
    let tip = x[li("left_distal")] * Point3::new(0.0, 0.0, -0.035);
    let p_tip = p_ld + Vector3::new(0.035 * (t1 + t2).sin(), 0.0, -0.035 * (t1 + t2).cos());
    close_v(&tip.coords, &p_tip, 1e-15, "left fingertip");
    let r = x[li("left_distal")].rotation.to_rotation_matrix();
    assert!((r.matrix() - rot_y_sign(-1.0, t1 + t2)).norm() < 1e-14);
    // right finger: axis +y, curls towards -x.
    let p_rd = Vector3::new(0.06 - 0.045 * r1.sin(), 0.0, -0.045 * r1.cos());
    close_v(
        &x[li("right_distal")].translation.vector,
        &p_rd,
        1e-15,
        "right distal",
    );
    let tip = x[li("right_distal")] * Point3::new(0.0, 0.0, -0.035);
    let p_tip = p_rd + Vector3::new(-0.035 * (r1 + r2).sin(), 0.0, -0.035 * (r1 + r2).cos());
    close_v(&tip.coords, &p_tip, 1e-15, "right fingertip");
    // middle finger (the short one: 30 mm + 25 mm): axis +y, a point
    // (0, 0, -L) at angle θ goes to (-L sin θ, 0, -L cos θ).
    let p_md = Vector3::new(-0.03 * m1.sin(), 0.0, -0.03 * m1.cos());
    close_v(
        &x[li("middle_distal")].translation.vector,
        &p_md,
        1e-15,
        "middle distal",
    );
    let tip = x[li("middle_distal")] * Point3::new(0.0, 0.0, -0.025);
    let p_tip = p_md + Vector3::new(-0.025 * (m1 + m2).sin(), 0.0, -0.025 * (m1 + m2).cos());
    close_v(&tip.coords, &p_tip, 1e-15, "middle fingertip");
    // straight, the fingertip spheres (r = 8 mm) reach 63 mm (middle) and
    // 88 mm (sides) below the palm
    let (q0, _) = m.joint_positions(&[]).unwrap();
    let x0 = m.forward_kinematics(&q0);
    for (link, reach) in [
        ("middle_distal", 0.063),
        ("left_distal", 0.088),
        ("right_distal", 0.088),
    ] {
        let l = &m.links[li(link)];
        let c = l
            .collisions
            .iter()
            .find(|c| matches!(c.shape, CollisionShape::Sphere { .. }))
            .unwrap();
        let p = x0[li(link)] * c.x_lc * Point3::origin();
        close(p.z - 0.008, -reach, 1e-15, link);
    }
    // 0.4 kg palm, side phalanges 30 g + 20 g, middle 20 g + 15 g
    close(m.total_mass(), 0.535, 1e-12, "mass");
    // every finger lies in the plane y = 0 (the 2D closing plane)
    for l in &m.links {
        let xl = x[m.link_index(&l.name).unwrap()];
        assert!(xl.translation.vector.y.abs() < 1e-15, "{}", l.name);
    }
}

/// A binary STL of the given triangles.
fn write_binary_stl(path: &Path, tris: &[[[f32; 3]; 3]]) {
    let mut b = vec![0u8; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0f32; 3].iter().flat_map(|v| v.to_le_bytes()));
        for v in t {
            b.extend(v.iter().flat_map(|c| c.to_le_bytes()));
        }
        b.extend(0u16.to_le_bytes());
    }
    std::fs::write(path, b).unwrap();
}

fn write_ascii_stl(path: &Path, tris: &[[[f32; 3]; 3]]) {
    let mut s = String::from("solid cube\n");
    for t in tris {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for v in t {
            s += &format!("      vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s += "endsolid cube\n";
    std::fs::write(path, s).unwrap();
}

/// Triangles of the axis-aligned box [lo, hi].
fn box_tris(lo: [f32; 3], hi: [f32; 3]) -> Vec<[[f32; 3]; 3]> {
    let c = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[c(q[0]), c(q[1]), c(q[2])], [c(q[0]), c(q[2]), c(q[3])]])
        .collect()
}

fn write_obj_box(path: &Path, lo: [f32; 3], hi: [f32; 3]) {
    let mut s = String::from("# box\n");
    for i in 0..8 {
        s += &format!(
            "v {} {} {}\n",
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] }
        );
    }
    for q in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        s += &format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    std::fs::write(path, s).unwrap();
}

/// A workspace with package `finger_meshes` holding the meshes, and a URDF
/// with a continuous joint, a chain of mimics whose leader comes last, and
/// package:// and relative mesh collisions.
fn workspace() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let pkg = dir.path().join("src").join("finger_meshes");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::write(
        pkg.join("package.xml"),
        "<package format=\"3\"><name>finger_meshes</name></package>\n",
    )
    .unwrap();
    // a 20 x 10 x 40 mm box, corner at the origin, in mm (scaled by 0.001)
    write_binary_stl(
        &pkg.join("meshes/pad.STL"),
        &box_tris([0.0; 3], [20.0, 10.0, 40.0]),
    );
    write_ascii_stl(
        &pkg.join("meshes/tip_ascii.stl"),
        &box_tris([-0.01; 3], [0.01; 3]),
    );
    let urdf_dir = dir.path().join("robot");
    std::fs::create_dir_all(urdf_dir.join("meshes")).unwrap();
    write_obj_box(
        &urdf_dir.join("meshes/knuckle.OBJ"),
        [-0.005; 3],
        [0.005, 0.005, 0.02],
    );
    let urdf = r#"<?xml version="1.0"?>
<robot name="chain">
  <link name="base"/>
  <link name="wrist">
    <collision>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://finger_meshes/meshes/pad.STL" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <link name="a"><collision><geometry><mesh filename="package://finger_meshes/meshes/tip_ascii.stl" scale="1 2 3"/></geometry></collision></link>
  <link name="b"><collision><geometry><mesh filename="meshes/knuckle.OBJ"/></geometry></collision></link>
  <link name="c"><collision><geometry><capsule radius="0.005" length="0.02"/></geometry></collision></link>
  <joint name="j3" type="prismatic">
    <parent link="b"/><child link="c"/>
    <axis xyz="0 0 2"/>
    <limit lower="0" upper="0.001" effort="10" velocity="1"/>
    <mimic joint="j2" multiplier="2" offset="0.1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.05"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="-1"/>
  </joint>
  <joint name="wrist_roll" type="continuous">
    <parent link="base"/><child link="wrist"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="wrist"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
</robot>
"#;
    let path = urdf_dir.join("chain.urdf");
    std::fs::write(&path, urdf).unwrap();
    (dir, path)
}

#[test]
fn continuous_joint_package_meshes_and_mimic_chain_load() {
    let (dir, path) = workspace();
    // package found through the search path (like ROS_PACKAGE_PATH entries)
    let opts = LoadOptions {
        packages: PackageResolver {
            search_path: vec![dir.path().join("src")],
            ..Default::default()
        },
    };
    let m = load_urdf_file(&path, &opts).unwrap();
    let wrist = m.link_index("wrist").unwrap();
    let cont = &m.joints[m.joint_index("wrist_roll").unwrap()];
    assert!(
        cont.limits.is_none(),
        "continuous joint without <limit> has no limits"
    );
    // binary STL (upper-case extension), scaled mm -> m: hull corners of the box
    match &m.links[wrist].collisions[0].shape {
        CollisionShape::Mesh { vertices, .. } => {
            assert_eq!(vertices.len(), 8);
            let max = vertices
                .iter()
                .fold(Vector3::repeat(f64::MIN), |a, v| a.sup(&v.coords));
            let min = vertices
                .iter()
                .fold(Vector3::repeat(f64::MAX), |a, v| a.inf(&v.coords));
            close_v(&max, &Vector3::new(0.02, 0.01, 0.04), 1e-9, "STL hull max");
            close_v(&min, &Vector3::zeros(), 1e-12, "STL hull min");
        }
        other => panic!("{other:?}"),
    }
    // ASCII STL with anisotropic scale 1 2 3
    let a = m.link_index("a").unwrap();
    match &m.links[a].collisions[0].shape {
        CollisionShape::Mesh { vertices, .. } => {
            let max = vertices
                .iter()
                .fold(Vector3::repeat(f64::MIN), |acc, v| acc.sup(&v.coords));
            close_v(
                &max,
                &Vector3::new(0.01, 0.02, 0.03),
                1e-9,
                "ASCII STL scaled",
            );
        }
        other => panic!("{other:?}"),
    }
    // OBJ relative to the URDF folder
    let b = m.link_index("b").unwrap();
    assert!(
        matches!(&m.links[b].collisions[0].shape, CollisionShape::Mesh { vertices, .. } if vertices.len() == 8)
    );
    // mimic chain: j2 = -j1, j3 = 2 j2 + 0.1 -- not clamped to j3's [0, 0.001]
    let (q, _) = m
        .joint_positions(&[("j1".into(), 0.3), ("wrist_roll".into(), 7.0)])
        .unwrap();
    let j = |n: &str| q[m.joint_index(n).unwrap()];
    close(j("j2"), -0.3, 1e-15, "j2");
    close(
        j("j3"),
        2.0 * -0.3 + 0.1,
        1e-15,
        "j3 follows exactly, beyond its own limits",
    );
    close(
        j("wrist_roll"),
        7.0,
        0.0,
        "continuous joints are not clamped",
    );
    // FK through the chain: c = base * Rz(7) * T(0,0,0.1) * Rx(0.3) * T(0,0,0.05) * Rx(-0.3) * T(axis * j3)
    let x = m.forward_kinematics(&q);
    let pc = x[m.link_index("c").unwrap()].translation.vector;
    let rz = |t: f64| Isometry3::rotation(Vector3::z() * t);
    let rx = |t: f64| Isometry3::rotation(Vector3::x() * t);
    let tr = |v: Vector3<f64>| Isometry3::translation(v.x, v.y, v.z);
    let expect = rz(7.0)
        * tr(Vector3::new(0.0, 0.0, 0.1))
        * rx(0.3)
        * tr(Vector3::new(0.0, 0.0, 0.05))
        * rx(-0.3)
        * tr(Vector3::new(0.0, 0.0, -0.5));
    close_v(&pc, &expect.translation.vector, 1e-14, "link c");
}

#[test]
fn package_found_through_ros_package_path_and_ament_share() {
    let (dir, path) = workspace();
    let text = std::fs::read_to_string(&path).unwrap();
    // ROS_PACKAGE_PATH semantics: the package anywhere below an entry
    let opts = LoadOptions {
        packages: PackageResolver {
            ros_package_path: vec![dir.path().to_path_buf()],
            ..Default::default()
        },
    };
    // Load from a string placed elsewhere, so the URDF's ancestors do not find it.
    let elsewhere = tempfile::tempdir().unwrap();
    let base = path.parent().unwrap().to_path_buf();
    // relative OBJ still needs the real folder; use a copy of the text with it removed
    let text_pkg_only = text.replace(
        r#"<link name="b"><collision><geometry><mesh filename="meshes/knuckle.OBJ"/></geometry></collision></link>"#,
        r#"<link name="b"/>"#,
    );
    load_urdf_str(
        &text_pkg_only,
        Path::new("chain.urdf"),
        elsewhere.path(),
        &opts,
    )
    .unwrap();
    // AMENT_PREFIX_PATH semantics: <prefix>/share/<pkg>
    let prefix = tempfile::tempdir().unwrap();
    let share = prefix.path().join("share");
    std::fs::create_dir_all(&share).unwrap();
    copy_dir(
        &dir.path().join("src/finger_meshes"),
        &share.join("finger_meshes"),
    );
    let opts = LoadOptions {
        packages: PackageResolver {
            ament_prefix_path: vec![prefix.path().to_path_buf()],
            ..Default::default()
        },
    };
    load_urdf_str(
        &text_pkg_only,
        Path::new("chain.urdf"),
        elsewhere.path(),
        &opts,
    )
    .unwrap();
    // nowhere: a clear error naming the package and the link
    let e = load_urdf_str(
        &text_pkg_only,
        Path::new("chain.urdf"),
        elsewhere.path(),
        &no_packages(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("finger_meshes") && e.contains("link `wrist`"),
        "{e}"
    );
    let _ = base;
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn cli_prints_posed_hand_json_and_warns_on_clamping() {
    let out = bin()
        .args(["hand"])
        .arg(repo("urdf/parallel_gripper.urdf"))
        .args(["--joint", "left_finger_joint=0.05"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("left_finger_joint") && err.contains("clamped to 0.04"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["root"], "base_link");
    let joints = v["joints"].as_array().unwrap();
    let left = joints
        .iter()
        .find(|j| j["name"] == "left_finger_joint")
        .unwrap();
    assert_eq!(left["type"], "prismatic");
    assert_eq!(left["position"], 0.04);
    assert_eq!(left["limits"]["upper"], 0.04);
    assert!(left["mimic"].is_null());
    let right = joints
        .iter()
        .find(|j| j["name"] == "right_finger_joint")
        .unwrap();
    assert_eq!(right["mimic"]["joint"], "left_finger_joint");
    assert_eq!(right["position"], 0.04);
    assert_eq!(right["axis"], serde_json::json!([0.0, -1.0, 0.0]));
    let fixed = joints.iter().find(|j| j["type"] == "fixed").unwrap();
    assert!(fixed["limits"].is_null());
    let links = v["links"].as_array().unwrap();
    let rf = links.iter().find(|l| l["name"] == "right_finger").unwrap();
    assert_eq!(rf["pose"]["xyz"], serde_json::json!([0.0, -0.04, 0.07]));
    assert_eq!(
        rf["pose"]["quat_xyzw"],
        serde_json::json!([0.0, 0.0, 0.0, 1.0])
    );
    let pad = &rf["collisions"][1];
    assert_eq!(pad["shape"], "box");
    assert_eq!(pad["size"], serde_json::json!([0.02, 0.003, 0.02]));
    let pz = pad["pose"]["xyz"].as_array().unwrap();
    close(pz[1].as_f64().unwrap(), -0.0415, 1e-15, "right pad y");
    close(pz[2].as_f64().unwrap(), 0.11, 1e-15, "right pad z");

    // three-finger hand: quaternion of a rotation by θ about -y is (0, -sin θ/2, 0, cos θ/2)
    let out = bin()
        .arg("hand")
        .arg(repo("urdf/three_finger_hand.urdf"))
        .args([
            "--joint",
            "left_proximal_joint=0.6",
            "--joint",
            "middle_proximal_joint=-2",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("middle_proximal_joint") && err.contains("clamped to -0.6"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let lp = v["links"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"] == "left_proximal")
        .unwrap();
    let q: Vec<f64> = lp["pose"]["quat_xyzw"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let s = if q[3] < 0.0 { -1.0 } else { 1.0 };
    close(s * q[1], -(0.3f64).sin(), 1e-15, "qy");
    close(s * q[3], (0.3f64).cos(), 1e-15, "qw");
    close(q[0].abs() + q[2].abs(), 0.0, 1e-15, "qx, qz");
    // unknown joint: error, non-zero exit
    let out = bin()
        .arg("hand")
        .arg(repo("urdf/three_finger_hand.urdf"))
        .args(["--joint", "thumb=0.1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no joint `thumb`"));
}

const OK_HEAD: &str = r#"<robot name="r"><link name="a"/><link name="b"/>"#;

fn load_err(body: &str) -> String {
    let text = format!("{OK_HEAD}{body}</robot>");
    let e: HandError = load_urdf_str(&text, Path::new("bad.urdf"), Path::new("."), &no_packages())
        .expect_err(body);
    let s = e.to_string();
    assert!(s.starts_with("bad.urdf"), "the message names the file: {s}");
    s
}

#[test]
fn urdf_errors_name_the_element() {
    let j = |kind: &str, extra: &str| {
        format!(
            r#"<joint name="jj" type="{kind}"><parent link="a"/><child link="b"/>{extra}</joint>"#
        )
    };
    // no root: a cycle
    let e = load_err(
        r#"<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>"#,
    );
    assert!(
        e.contains("no root link") && e.contains("`ab`") && e.contains("`ba`"),
        "{e}"
    );
    // two roots
    let e = load_err("");
    assert!(
        e.contains("more than one root") && e.contains("`a`") && e.contains("`b`"),
        "{e}"
    );
    // a cycle below a root
    let text = r#"<robot name="r"><link name="r0"/><link name="a"/><link name="b"/><link name="c"/>
        <joint name="ra" type="fixed"><parent link="r0"/><child link="a"/></joint>
        <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
        <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
    let e = load_urdf_str(text, Path::new("bad.urdf"), Path::new("."), &no_packages())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cycle") && e.contains("`bc`") && e.contains("`cb`"),
        "{e}"
    );
    // unknown joint type
    let e = load_err(&j("ball", ""));
    assert!(
        e.contains("joint `jj`") && e.contains("unknown joint type \"ball\""),
        "{e}"
    );
    assert!(e.starts_with("bad.urdf:1:"), "line number: {e}");
    // floating / planar: rejected with a clear message
    for k in ["floating", "planar"] {
        let e = load_err(&j(k, ""));
        assert!(
            e.contains("joint `jj`") && e.contains("not supported"),
            "{e}"
        );
    }
    // mimic of a missing joint
    let e = load_err(&j(
        "revolute",
        r#"<limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="ghost"/>"#,
    ));
    assert!(
        e.contains("joint `jj`") && e.contains("no joint `ghost`"),
        "{e}"
    );
    // bad numbers, each naming the element and attribute
    for (extra, attr) in [
        (r#"<origin xyz="0 0 x"/>"#, "xyz"),
        (r#"<origin xyz="0 0"/>"#, "xyz"),
        (r#"<axis xyz="1 0 0 0"/>"#, "xyz"),
        (
            r#"<limit lower="0" upper="one" effort="1" velocity="1"/>"#,
            "upper",
        ),
        (
            r#"<limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="jj" multiplier="2x"/>"#,
            "multiplier",
        ),
    ] {
        let kind = if extra.contains("limit") {
            "revolute"
        } else {
            "continuous"
        };
        let e = load_err(&j(kind, extra));
        assert!(
            e.contains("joint `jj`") && e.contains(&format!("`{attr}`")),
            "{e}"
        );
    }
    let e = load_err(
        r#"<link name="c"><collision><geometry><sphere radius="0.0.1"/></geometry></collision></link>
           <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>"#,
    );
    assert!(
        e.contains("link `c` <sphere>") && e.contains("`radius`"),
        "{e}"
    );
    let e = load_err(
        r#"<link name="c"><inertial><mass value="heavy"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
           <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>"#,
    );
    assert!(
        e.contains("link `c` <mass>") && e.contains("`value`"),
        "{e}"
    );
    // missing mesh file
    let e = load_err(
        r#"<link name="c"><collision><geometry><mesh filename="meshes/none.stl"/></geometry></collision></link>
           <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>"#,
    );
    assert!(
        e.contains("link `c`") && e.contains("meshes/none.stl") && e.contains("not found"),
        "{e}"
    );
    // mimic cycle
    let text = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="p" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="q"/></joint>
        <joint name="q" type="revolute"><parent link="b"/><child link="c"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="p"/></joint></robot>"#;
    let e = load_urdf_str(text, Path::new("bad.urdf"), Path::new("."), &no_packages())
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycle") && e.contains("p -> q -> p"), "{e}");
    // a revolute joint without <limit>, an unknown link, two parents, malformed XML
    let e = load_err(&j("revolute", ""));
    assert!(e.contains("joint `jj`") && e.contains("<limit"), "{e}");
    let e =
        load_err(r#"<joint name="jx" type="fixed"><parent link="a"/><child link="zz"/></joint>"#);
    assert!(
        e.contains("joint `jx`") && e.contains("`zz` does not exist"),
        "{e}"
    );
    let text = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="ac" type="fixed"><parent link="a"/><child link="c"/></joint>
        <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#;
    let e = load_urdf_str(text, Path::new("bad.urdf"), Path::new("."), &no_packages())
        .unwrap_err()
        .to_string();
    assert!(e.contains("link `c` is the child of two joints"), "{e}");
    let e = load_urdf_str(
        "<robot><link name=\"a\"></robot>",
        Path::new("bad.urdf"),
        Path::new("."),
        &no_packages(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not well-formed XML"), "{e}");
}

#[test]
fn cli_urdf_errors_exit_nonzero_without_panic() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "noroot",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
            "no root link",
        ),
        (
            "tworoots",
            r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#,
            "more than one root",
        ),
        (
            "type",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint></robot>"#,
            "unknown joint type",
        ),
        (
            "mimic",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="prismatic"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="nope"/></joint></robot>"#,
            "no joint `nope`",
        ),
        (
            "mesh",
            r#"<robot name="r"><link name="a"><collision><geometry><mesh filename="package://nopkg/x.stl"/></geometry></collision></link></robot>"#,
            "package `nopkg` not found",
        ),
        (
            "number",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1 2 NaN"/></joint></robot>"#,
            "attribute `xyz`",
        ),
    ];
    for (name, text, expect) in cases {
        let p = dir.path().join(format!("{name}.urdf"));
        std::fs::write(&p, text).unwrap();
        let out = bin().arg("hand").arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(
            err.contains(expect) && err.contains(&format!("{name}.urdf")),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = bin()
        .arg("hand")
        .arg(dir.path().join("absent.urdf"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read the URDF file"));
}
