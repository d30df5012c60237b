//! URDF robots: the shared example-robot-data descriptions load with their link / joint / DOF
//! counts and meshes; package resolution; hostile files; one-line errors.

use std::path::{Path, PathBuf};

use ik_playground::io::gltf::load_rig_from_slice;
use ik_playground::io::urdf::{self, Options};
use ik_playground::io::{load_rig, load_rig_allowing};

use super::common::{scratch, shared};

const ROBOTS: &str = "urdf/example-robot-data/robots";

fn robots() -> Option<PathBuf> {
    let d = shared(ROBOTS);
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped: {} is absent", d.display());
        None
    }
}

/// (file, links, URDF joints, DOFs = Pinocchio's nv with mimic=True); robots without a
/// working mimic coupling only (the mimic ones come with the core's mimic support).
const COUNTS: &[(&str, usize, usize, usize)] = &[
    (
        "double_pendulum_description/urdf/double_pendulum.urdf",
        3,
        2,
        2,
    ),
    (
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
        3,
        2,
        2,
    ),
    (
        "double_pendulum_description/urdf/double_pendulum_simple.urdf",
        4,
        3,
        2,
    ),
    ("panda_description/urdf/panda.urdf", 13, 12, 8),
    ("panda_description/urdf/panda_collision.urdf", 13, 12, 8),
    ("so_arm_description/urdf/so100.urdf", 7, 6, 6),
    ("so_arm_description/urdf/so101.urdf", 8, 7, 6),
    ("solo_description/robots/solo.urdf", 13, 12, 8),
    ("solo_description/robots/solo12.urdf", 17, 16, 12),
    ("talos_data/robots/talos_left_arm.urdf", 17, 16, 7),
    ("talos_data/robots/talos_full_v2.urdf", 60, 59, 32),
    ("talos_data/robots/talos_full_v2_box.urdf", 60, 59, 32),
    ("talos_data/robots/talos_reduced.urdf", 60, 59, 32),
    ("talos_data/robots/talos_reduced_box.urdf", 60, 59, 32),
    ("talos_data/robots/talos_reduced_corrected.urdf", 60, 59, 32),
];

#[test]
fn shared_robots_load_with_their_counts_and_meshes() {
    let Some(dir) = robots() else { return };
    for &(rel, links, joints, dofs) in COUNTS {
        let path = dir.join(rel);
        let rf = load_rig(&path).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(
            rf.rig.len(),
            links + joints,
            "{rel}: rig joints = links + URDF joints"
        );
        assert_eq!(rf.rig.dof_count(), dofs, "{rel}: DOFs");
        assert!(rf.z_up, "{rel}: a URDF is Z up");
        assert_eq!(rf.path, path);
        assert!(
            !rf.warnings.iter().any(|w| w.contains("not drawn")),
            "{rel}: {:?}",
            rf.warnings
        );
        let c = urdf::to_glb(&path, &[]).expect("converts");
        assert!(c.meshes_missing.is_empty(), "{rel}: {:?}", c.meshes_missing);
        // every mesh file read is an input
        assert!(rf.inputs.len() > c.meshes_found.min(1), "{rel}");
    }
}

/// The bounds of every POSITION accessor of a converted robot.
fn bounds(json: &serde_json::Value) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for a in json["accessors"].as_array().into_iter().flatten() {
        if let (Some(mn), Some(mx)) = (a["min"].as_array(), a["max"].as_array()) {
            for k in 0..3 {
                lo[k] = lo[k].min(mn[k].as_f64().unwrap());
                hi[k] = hi[k].max(mx[k].as_f64().unwrap());
            }
        }
    }
    (lo, hi)
}

#[test]
fn every_mesh_format_loads_in_metres() {
    let Some(dir) = robots() else { return };
    // DAE (panda visuals), OBJ and STL (solo), STL (so101): link-frame extents of a few cm to
    // about a metre, never millimetres read as metres
    for rel in [
        "panda_description/urdf/panda.urdf",
        "solo_description/robots/solo12.urdf",
        "so_arm_description/urdf/so101.urdf",
    ] {
        let path = dir.join(rel);
        let bytes = std::fs::read(&path).unwrap();
        let c = urdf::convert_with(&path, &bytes, &[], Options { mimic: false })
            .unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert!(
            c.meshes_found > 0 && c.meshes_missing.is_empty(),
            "{rel}: {:?}",
            c.warnings
        );
        let (lo, hi) = bounds(&c.json);
        for k in 0..3 {
            let extent = hi[k] - lo[k];
            assert!(
                extent > 0.01 && extent < 1.5,
                "{rel}: axis {k} extent {extent}"
            );
        }
        let rf = load_rig_from_slice(&c.glb, None, rel).expect("the GLB loads");
        assert!(rf.rig.len() > 5);
    }
}

#[test]
fn panda_writes_its_mimic_coupling_and_srdf_goal() {
    let Some(dir) = robots() else { return };
    let path = dir.join("panda_description/urdf/panda.urdf");
    let c = urdf::to_glb(&path, &[]).expect("converts");
    let nodes = c.json["nodes"].as_array().unwrap();
    let f2 = nodes
        .iter()
        .find(|n| n["name"] == "panda_finger_joint2")
        .expect("the follower");
    assert_eq!(
        f2["extras"]["ik"]["mimic"],
        serde_json::json!({"joint": "panda_finger_joint1", "multiplier": 1.0, "offset": 0.0})
    );
    assert_eq!(f2["extras"]["urdf"]["type"], "prismatic");
    let j1 = nodes.iter().find(|n| n["name"] == "panda_joint1").unwrap();
    assert_eq!(j1["extras"]["ik"]["joint"], "revolute");
    assert!(j1["extras"]["urdf"]["velocity"].as_f64().unwrap() > 0.0);
    assert_eq!(c.json["asset"]["extras"]["ik"]["up"], "z");
    let goals = c.json["asset"]["extras"]["ik"]["default_goals"]
        .as_array()
        .expect("goals from the SRDF");
    assert!(
        goals
            .iter()
            .any(|g| g["effector"] == "panda_hand_tcp" && g["chain_root"] == "panda_joint1"),
        "{goals:?}"
    );
    assert!(c.srdf.is_some());
}

fn robot_with_mesh(dir: &Path, mesh: &str) -> PathBuf {
    let p = dir.join("r.urdf");
    std::fs::write(
        &p,
        format!(
            r#"<robot name="r"><link name="a"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>
            <link name="b"><visual><origin xyz="0 0 1"/><geometry><box size="1 2 3"/></geometry>
            <material name="red"/></visual><visual><geometry><cylinder radius="0.5" length="2"/></geometry></visual>
            <visual><geometry><sphere radius="0.1"/></geometry></visual></link>
            <material name="red"><color rgba="1 0 0 1"/></material>
            <joint name="b" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 2"/></joint></robot>"#
        ),
    )
    .unwrap();
    p
}

/// A binary STL of one triangle whose header starts with "solid".
pub(crate) fn stl_bytes() -> Vec<u8> {
    let mut b = b"solid but binary".to_vec();
    b.resize(80, b' ');
    b.extend_from_slice(&1u32.to_le_bytes());
    for v in [
        [0.0f32, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [0.1, 0.0, 0.0],
        [0.0, 0.2, 0.0],
    ] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.extend_from_slice(&[0, 0]);
    b
}

#[test]
fn primitives_materials_and_names() {
    let dir = scratch("urdf-prims");
    std::fs::write(dir.join("tri.stl"), stl_bytes()).unwrap();
    let p = robot_with_mesh(&dir, "tri.stl");
    let c = urdf::to_glb(&p, &[]).expect("converts");
    assert_eq!(c.meshes_found, 1, "{:?}", c.warnings);
    // the joint keeps its name, the link named like it gets a suffix; continuous = unlimited
    // pin, axis normalised
    let nodes = c.json["nodes"].as_array().unwrap();
    assert!(nodes.iter().any(|n| n["name"] == "b#link"), "renamed link");
    let j = nodes
        .iter()
        .find(|n| n["name"] == "b")
        .expect("the joint keeps its name");
    assert_eq!(
        j["extras"]["ik"],
        serde_json::json!({"joint": "revolute", "axis": [0.0, 0.0, 1.0]})
    );
    // the robot-level material's colour
    let mats = c.json["materials"].as_array().unwrap();
    assert!(mats
        .iter()
        .any(|m| m["pbrMetallicRoughness"]["baseColorFactor"]
            == serde_json::json!([1.0, 0.0, 0.0, 1.0])));
    let (lo, hi) = bounds(&c.json);
    assert!(
        (hi[2] - 2.5).abs() < 1e-5 && (lo[2] + 1.0).abs() < 1e-5,
        "{lo:?} {hi:?}"
    );
    let rf = load_rig(&p).expect("loads");
    assert_eq!(rf.rig.len(), 3);
    assert_eq!(rf.rig.dof_count(), 1);
    assert!(rf.inputs.iter().any(|i| i.path.ends_with("tri.stl")));
}

#[test]
fn hostile_files_are_refused_without_blocking() {
    use std::os::unix::fs::symlink;
    let dir = scratch("urdf-hostile");
    let outside = scratch("urdf-hostile-outside");
    std::fs::write(outside.join("secret.stl"), stl_bytes()).unwrap();
    let fifo = dir.join("fifo.urdf");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid C string.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let e = load_rig(&fifo).expect_err("a FIFO").to_string();
    assert!(e.contains("FIFO"), "{e}");
    let e = urdf::to_glb(Path::new("/dev/zero"), &[])
        .expect_err("a device")
        .to_string();
    assert!(e.contains("device"), "{e}");
    std::fs::write(dir.join("mesh-fifo.stl"), b"").unwrap();
    std::fs::remove_file(dir.join("mesh-fifo.stl")).unwrap();
    let c2 =
        std::ffi::CString::new(dir.join("mesh-fifo.stl").as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid C string.
    assert_eq!(unsafe { libc::mkfifo(c2.as_ptr(), 0o600) }, 0);
    symlink(outside.join("secret.stl"), dir.join("link-out.stl")).unwrap();
    let abs = outside.join("secret.stl").display().to_string();
    let up = format!(
        "../{}/secret.stl",
        outside.file_name().unwrap().to_string_lossy()
    );
    for (mesh, want) in [
        ("mesh-fifo.stl", "FIFO"),
        ("/dev/zero", "outside"),
        (abs.as_str(), "outside"),
        (&format!("file://{abs}"), "outside"),
        (up.as_str(), "outside"),
        ("link-out.stl", "outside"),
        ("missing.stl", "cannot read"),
        ("package://nowhere/m.stl", "package 'nowhere' not found"),
    ] {
        let p = robot_with_mesh(&dir, mesh);
        let rf = load_rig(&p).unwrap_or_else(|e| panic!("{mesh}: the robot still loads: {e}"));
        assert!(
            rf.warnings
                .iter()
                .any(|w| w.contains(want) && w.contains("link 'a'")),
            "{mesh}: {:?}",
            rf.warnings
        );
        assert!(
            !rf.inputs.iter().any(|i| i.path.ends_with("secret.stl")),
            "{mesh}"
        );
    }
    // allowing the outside folder lets the absolute path in
    let p = robot_with_mesh(&dir, &abs);
    let rf = load_rig_allowing(&p, std::slice::from_ref(&outside)).expect("loads");
    assert!(
        !rf.warnings.iter().any(|w| w.contains("not drawn")),
        "{:?}",
        rf.warnings
    );
}

#[test]
fn packages_resolve_by_folder_name_and_package_xml() {
    let dir = scratch("urdf-packages");
    let ws = dir.join("ws");
    std::fs::create_dir_all(ws.join("pkg_folder/meshes")).unwrap();
    std::fs::create_dir_all(dir.join("robot")).unwrap();
    std::fs::write(
        ws.join("pkg_folder/package.xml"),
        "<package><name>my_meshes</name></package>",
    )
    .unwrap();
    std::fs::write(ws.join("pkg_folder/meshes/tri.stl"), stl_bytes()).unwrap();
    let p = robot_with_mesh(&dir.join("robot"), "package://my_meshes/meshes/tri.stl");
    // not found without the search root
    let rf = load_rig(&p).expect("loads");
    assert!(rf
        .warnings
        .iter()
        .any(|w| w.contains("package 'my_meshes' not found")));
    // a search root (--package-path / --allow-dir): its sub-folder's package.xml names it
    let rf = load_rig_allowing(&p, std::slice::from_ref(&ws)).expect("loads");
    assert!(
        !rf.warnings.iter().any(|w| w.contains("not drawn")),
        "{:?}",
        rf.warnings
    );
    assert!(rf.inputs.iter().any(|i| i.path.ends_with("package.xml")));
    // by the URDF's ancestors: a package root (it holds a package.xml) named like the package
    // (a folder without a package.xml is no package: tests/io/urdf_wild.rs)
    std::fs::create_dir_all(ws.join("pkg_folder/urdf")).unwrap();
    let p = robot_with_mesh(
        &ws.join("pkg_folder/urdf"),
        "package://pkg_folder/meshes/tri.stl",
    );
    let rf = load_rig(&p).expect("loads");
    assert!(
        !rf.warnings.iter().any(|w| w.contains("not drawn")),
        "{:?}",
        rf.warnings
    );
}

#[test]
fn malformed_urdfs_give_one_line_errors() {
    let dir = scratch("urdf-malformed");
    let cases = [
        ("x.urdf.xacro", "<robot name='r'><link name='a'/></robot>", "is a xacro file"),
        ("broken.urdf", "<robot name='r'><link name='a'>", "malformed XML"),
        (
            "missing.urdf",
            "<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/><child link='zz'/></joint></robot>",
            "joint 'j': its child link 'zz' does not exist",
        ),
        ("roots.urdf", "<robot name='r'><link name='a'/><link name='b'/></robot>", "link 'a' is not connected"),
    ];
    for (name, text, want) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let e = load_rig(&p).expect_err(name).to_string();
        assert!(e.starts_with(&p.display().to_string()), "{e}");
        assert!(e.contains(want), "{name}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
}

/// A robot with an SRDF opens in its opening state (the Panda's `group_state name="default"`,
/// its ready pose), not at all zeros (a straight arm pinned on two limits).
#[test]
#[allow(clippy::approx_constant)] // the SRDF's own numbers (0.785398, 1.5707), not π/4 and π/2
fn a_robot_opens_in_its_srdf_default_state() {
    let path = shared("urdf/example-robot-data/robots/panda_description/urdf/panda.urdf");
    if !path.is_file() {
        eprintln!("skipped: {} not found", path.display());
        return;
    }
    let rf = load_rig(&path).expect("loads");
    let q = rf.pose.clone().expect("the SRDF's default state");
    let value = |name: &str| {
        let j = rf.rig.find(name).expect("joint");
        rf.rig.joint_value(j, &q).expect("a value")
    };
    assert!((value("panda_joint2") + 0.785398).abs() < 1e-12);
    assert!((value("panda_joint4") + 2.35619).abs() < 1e-12);
    assert!((value("panda_joint6") - 1.5707).abs() < 1e-12);
    assert!((value("panda_finger_joint1") - 0.001).abs() < 1e-12);
    assert_eq!(value("panda_finger_joint2"), value("panda_finger_joint1"));
    // without an SRDF: the rest pose
    let solo = shared("urdf/example-robot-data/robots/so_arm_description/urdf/so100.urdf");
    if solo.is_file() {
        assert!(load_rig(&solo).expect("loads").pose.is_none());
    }
}

/// A leader that mimics another: the follower is driven by the joint at the end of the chain,
/// the couplings composed; mimic joints that loop are refused.
#[test]
fn mimic_chains_compose_and_loops_are_refused() {
    let dir = scratch("urdf-mimic-chain");
    let joint = |name: &str, parent: &str, child: &str, mimic: &str| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><origin xyz="0.1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>{mimic}</joint>"#
        )
    };
    let write = |file: &str, b: &str, c: &str| {
        let p = dir.join(file);
        std::fs::write(
            &p,
            format!(
                r#"<robot name="m"><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>{}{}{}</robot>"#,
                joint("a", "l0", "l1", ""),
                joint("b", "l1", "l2", b),
                joint("c", "l2", "l3", c),
            ),
        )
        .expect("write");
        p
    };
    let chained = write(
        "chain.urdf",
        r#"<mimic joint="a" multiplier="2" offset="0.1"/>"#,
        r#"<mimic joint="b" multiplier="-1" offset="0.2"/>"#,
    );
    let rf = load_rig(&chained).expect("loads");
    let rig = &rf.rig;
    assert_eq!(rig.dof_count(), 1, "b and c follow a");
    let q = [0.7];
    let v = |n: &str| {
        rig.joint_value(rig.find(n).expect("joint"), &q)
            .expect("value")
    };
    assert!((v("b") - (2.0 * 0.7 + 0.1)).abs() < 1e-12);
    assert!((v("c") - (-(2.0 * 0.7 + 0.1) + 0.2)).abs() < 1e-12);
    let looped = write(
        "loop.urdf",
        r#"<mimic joint="c"/>"#,
        r#"<mimic joint="b"/>"#,
    );
    let e = load_rig(&looped)
        .expect_err("a loop drives nothing")
        .to_string();
    assert!(e.contains("loop") && e.lines().count() == 1, "{e}");
}
