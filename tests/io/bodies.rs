//! Bodies in the model: a URDF's `<collision>` shapes and `<inertial>` become the links' bodies
//! (shapes, not triangles; collision meshes as mesh shapes), they survive a posed save and an
//! export, and a glTF's `extras.ik.body` with bad numbers is refused by node.

use std::path::{Path, PathBuf};

use glam::{DMat3, DQuat, DVec3, EulerRot};
use ik_playground::io::gltf::load_rig_from_slice;
use ik_playground::io::gltf::save::{posed_bytes, Container};
use ik_playground::io::{self, Rules};
use ik_playground::kinematics::{Body, Rig, Shape};

use super::common::scratch;

/// A robot whose link `b` has one collision shape of every kind (two with origins), a collision
/// mesh, a broken box (dropped with a warning) and an inertial with a turned frame; link `a` is
/// massless.
fn robot(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("tri.stl"), super::urdf::stl_bytes()).unwrap();
    let p = dir.join("bodies.urdf");
    std::fs::write(
        &p,
        r#"<robot name="r">
          <link name="a"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
          <link name="b">
            <inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 1.5707963267948966"/><mass value="2"/>
              <inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/></inertial>
            <collision><origin xyz="0 0 0.5" rpy="0.3 0 0"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
            <collision><geometry><sphere radius="0.05"/></geometry></collision>
            <collision><origin xyz="1 0 0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></collision>
            <collision><geometry><capsule radius="0.03" length="0.2"/></geometry></collision>
            <collision><geometry><mesh filename="tri.stl" scale="2 2 2"/></geometry></collision>
            <collision><geometry><box size="0 1 1"/></geometry></collision>
          </link>
          <joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 1"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        </robot>"#,
    )
    .unwrap();
    p
}

fn body<'r>(rig: &'r Rig, name: &str) -> Option<&'r Body> {
    rig.body(rig.find(name).expect(name))
}

/// The four primitive shapes, in the file's order, with their origins.
fn check_primitive_shapes(b: &Body) {
    let shapes: Vec<&Shape> = b.colliders.iter().map(|c| &c.shape).collect();
    assert_eq!(
        &shapes[..4],
        &[
            &Shape::Box {
                size: DVec3::new(0.1, 0.2, 0.3)
            },
            &Shape::Sphere { radius: 0.05 },
            &Shape::Cylinder {
                radius: 0.02,
                length: 0.4
            },
            &Shape::Capsule {
                radius: 0.03,
                length: 0.2
            },
        ]
    );
    let turned = DQuat::from_euler(EulerRot::ZYX, 0.0, 0.0, 0.3);
    assert!((b.colliders[0].translation - DVec3::new(0.0, 0.0, 0.5)).length() < 1e-12);
    assert!(b.colliders[0].rotation.angle_between(turned) < 1e-9);
    assert_eq!(b.colliders[2].translation, DVec3::X);
    let i = b.inertial.expect("b's inertial");
    assert_eq!(i.mass, 2.0);
    assert!((i.com - DVec3::new(0.1, 0.2, 0.3)).length() < 1e-12);
    // a quarter turn about Z swaps the x and y moments
    let want = DMat3::from_diagonal(DVec3::new(2.0, 1.0, 3.0));
    assert!(
        (i.inertia - want)
            .to_cols_array()
            .iter()
            .all(|d| d.abs() < 1e-9),
        "{:?}",
        i.inertia
    );
}

#[test]
fn a_urdfs_collisions_and_inertials_are_the_links_bodies() {
    let dir = scratch("bodies-urdf");
    let p = robot(&dir);
    let opened = io::open(&p, &Rules::default()).expect("opens");
    let rig = &opened.file.rig;
    assert!(
        body(rig, "a").is_none(),
        "a massless link without shapes has no body"
    );
    let b = body(rig, "b").expect("b has a body");
    check_primitive_shapes(b);
    // the mesh, scaled, after the primitive shapes; the broken box dropped with a warning
    assert_eq!(b.colliders.len(), 5, "{:?}", b.colliders);
    let Shape::Mesh(m) = &b.colliders[4].shape else {
        panic!("a mesh shape: {:?}", b.colliders[4].shape)
    };
    assert_eq!(m.triangles.len(), 1);
    assert!(m
        .vertices
        .iter()
        .any(|v| (*v - DVec3::new(0.2, 0.0, 0.0)).length() < 1e-6));
    assert!(
        opened
            .file
            .warnings
            .iter()
            .any(|w| w.contains("collision 5")),
        "{:?}",
        opened.file.warnings
    );
    // the converted GLB draws no primitive shapes: only the mesh is a collision primitive
    let asset = opened.asset.as_ref().expect("the gltf crate reads it");
    let marked = asset
        .document
        .meshes()
        .flat_map(|m| m.primitives().collect::<Vec<_>>())
        .filter(|p| {
            p.extras()
                .as_ref()
                .is_some_and(|e| e.get().contains("collision"))
        })
        .count();
    assert_eq!(marked, 1);
}

#[test]
fn bodies_survive_a_posed_save_and_an_export() {
    let dir = scratch("bodies-save");
    let p = robot(&dir);
    let opened = io::open(&p, &Rules::default()).expect("opens");
    let rig = &opened.file.rig;
    let mut q = rig.rest_pose();
    q[0] = 0.5;
    let (bytes, _) = posed_bytes(&opened.bytes, None, "r", rig, &q, Container::Glb).expect("saves");
    let out = dir.join("saved.glb");
    std::fs::write(&out, &bytes).unwrap();
    let again = io::open(&out, &Rules::default()).expect("the saved file opens");
    assert_eq!(
        body(&again.file.rig, "b"),
        body(rig, "b"),
        "shapes, mesh and mass kept"
    );
    // a fresh export has no meshes: the primitive shapes and the mass stay
    let exported = ik_playground::io::gltf::export::rig_to_gltf(rig, "test");
    let text = serde_json::to_vec(&exported).unwrap();
    let back = load_rig_from_slice(&text, None, "exported.gltf").expect("loads");
    let b = body(&back.rig, "b").expect("a body");
    assert_eq!(b.colliders.len(), 4);
    check_primitive_shapes(b);
}

#[test]
fn bad_bodies_in_extras_are_refused_by_node() {
    for (body, says) in [
        (
            r#"{"shapes": [{"shape": "box", "size": [1, -1, 1]}]}"#,
            "shape 0",
        ),
        (r#"{"shapes": [{"shape": "cone", "radius": 1}]}"#, "cone"),
        (
            r#"{"shapes": [{"shape": "sphere", "radius": 1, "size": 2}]}"#,
            "size",
        ),
        (r#"{"mass": -2}"#, "mass"),
        (r#"{"com": [0, 0, 0]}"#, "need a mass"),
        (r#"{"mass": 1, "inertia": [1, 0, 0]}"#, "inertia"),
        (r#"{"weight": 1}"#, "weight"),
    ] {
        let gltf = format!(
            r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}], "scene": 0,
               "nodes": [{{"name": "root", "extras": {{"ik": {{"joint": "fixed", "body": {body}}}}}}}]}}"#
        );
        let e = load_rig_from_slice(gltf.as_bytes(), None, "b.gltf")
            .expect_err(body)
            .to_string();
        assert!(
            e.contains("b.gltf") && e.contains("'root'") && e.contains(says),
            "{body}: {e}"
        );
    }
}
