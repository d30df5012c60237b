//! Several JOINTS_n / WEIGHTS_n sets on one vertex, with u8 and u16 joint indices and float and
//! normalised-u8 weights, in a glTF written here: every influence is read, the weights are
//! normalised over all sets, and the renderer's model keeps the heaviest eight (renormalised)
//! and blends them as the vertex shader does.

use base64::Engine as _;
use ik_playground::io::gltf::load_gltf_from_slice;
use ik_playground::io::gltf::mesh::primitives;

const JOINTS: usize = 12;

/// Per vertex (3 vertices): twelve influences, joint k with raw weight (k + 1 + vertex).
fn raw_weight(vertex: usize, k: usize) -> f32 {
    (k + 1 + vertex) as f32
}

fn file() -> String {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut push = |bytes: Vec<u8>, bin: &mut Vec<u8>| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push((bin.len(), bytes.len()));
        bin.extend(bytes);
        views.len() - 1
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let positions = push(
        f32s(&[0.0, 0.5, 0.0, 1.0, 0.5, 0.0, 0.0, 0.5, 1.0]),
        &mut bin,
    );
    // set 0: u8 joints 0..4, float weights; set 1: u16 joints 4..8, float weights;
    // set 2: u8 joints 8..12, normalised u8 weights
    let mut j0 = Vec::new();
    let mut w0 = Vec::new();
    let mut j1 = Vec::new();
    let mut w1 = Vec::new();
    let mut j2 = Vec::new();
    let mut w2 = Vec::new();
    for v in 0..3 {
        for k in 0..4 {
            j0.push(k as u8);
            w0.extend(raw_weight(v, k).to_le_bytes());
            j1.extend((4 + k as u16).to_le_bytes());
            w1.extend(raw_weight(v, 4 + k).to_le_bytes());
            j2.push(8 + k as u8);
            w2.push(raw_weight(v, 8 + k) as u8);
        }
    }
    let vj0 = push(j0, &mut bin);
    let vw0 = push(w0, &mut bin);
    let vj1 = push(j1, &mut bin);
    let vw1 = push(w1, &mut bin);
    let vj2 = push(j2, &mut bin);
    let vw2 = push(w2, &mut bin);
    let view_json: Vec<String> = views
        .iter()
        .map(|(o, l)| format!(r#"{{"buffer":0,"byteOffset":{o},"byteLength":{l}}}"#))
        .collect();
    let acc = |view: usize, ct: u32, ty: &str, norm: bool| {
        format!(
            r#"{{"bufferView":{view},"componentType":{ct},"count":3,"type":"{ty}"{}}}"#,
            if norm { r#","normalized":true"# } else { "" }
        )
    };
    let accessors = [
        format!(
            r#"{{"bufferView":{positions},"componentType":5126,"count":3,"type":"VEC3","min":[0,0.5,0],"max":[1,0.5,1]}}"#
        ),
        acc(vj0, 5121, "VEC4", false),
        acc(vw0, 5126, "VEC4", false),
        acc(vj1, 5123, "VEC4", false),
        acc(vw1, 5126, "VEC4", false),
        acc(vj2, 5121, "VEC4", false),
        acc(vw2, 5121, "VEC4", true),
    ];
    // a chain of joints, one unit apart along y, then the mesh node
    let mut nodes: Vec<String> = (0..JOINTS)
        .map(|k| {
            let child = if k + 1 < JOINTS {
                format!(r#","children":[{}]"#, k + 1)
            } else {
                String::new()
            };
            let t = if k == 0 { 0.0 } else { 1.0 };
            format!(r#"{{"name":"j{k}","translation":[0,{t},0]{child}}}"#)
        })
        .collect();
    nodes.push(r#"{"name":"mesh","mesh":0,"skin":0}"#.into());
    let joints: Vec<String> = (0..JOINTS).map(|k| k.to_string()).collect();
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,{mesh}]}}],
        "nodes":[{nodes}],
        "skins":[{{"joints":[{joints}]}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"JOINTS_0":1,"WEIGHTS_0":2,
            "JOINTS_1":3,"WEIGHTS_1":4,"JOINTS_2":5,"WEIGHTS_2":6}}}}]}}],
        "accessors":[{accessors}],
        "bufferViews":[{views}],
        "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{data}"}}]}}"#,
        mesh = JOINTS,
        nodes = nodes.join(","),
        joints = joints.join(","),
        accessors = accessors.join(","),
        views = view_json.join(","),
        len = bin.len(),
        data = base64::engine::general_purpose::STANDARD.encode(&bin),
    )
}

#[test]
fn every_set_is_read_and_weights_are_normalised_over_all_of_them() {
    let json = file();
    let asset = load_gltf_from_slice(json.as_bytes(), None, "sets.gltf").expect("loads");
    let prims = primitives(&asset).expect("meshes read");
    assert_eq!(prims.len(), 1);
    let p = &prims[0];
    for (v, inf) in p.influences.iter().enumerate() {
        assert_eq!(
            inf.len(),
            JOINTS,
            "vertex {v}: every influence of every set"
        );
        // weights of set 2 are normalised u8: raw/255; the others as written
        let raw: Vec<f32> = (0..JOINTS)
            .map(|k| {
                if k >= 8 {
                    raw_weight(v, k) / 255.0
                } else {
                    raw_weight(v, k)
                }
            })
            .collect();
        let sum: f32 = raw.iter().sum();
        for &(j, w) in inf {
            let want = raw[j as usize] / sum;
            assert!(
                (w - want).abs() < 1e-6,
                "vertex {v} joint {j}: {w} vs {want}"
            );
        }
    }
}

#[cfg(feature = "gui")]
#[test]
fn the_renderer_keeps_the_heaviest_eight_and_blends_them() {
    use glam::{DMat4, DVec3};
    use ik_playground::kinematics::forward_kinematics;
    use ik_playground::render::model::MAX_INFLUENCES;
    use ik_playground::render::MeshModel;
    let json = file();
    let asset = load_gltf_from_slice(json.as_bytes(), None, "sets.gltf").expect("loads");
    let prims = primitives(&asset).expect("meshes read");
    let model = MeshModel::from_asset(&asset).expect("model");
    let rf = &asset.rig_file;
    let mut q = rf.rig.rest_pose();
    for (i, v) in q.iter_mut().enumerate() {
        *v = 0.1 * ((i % 5) as f64 - 2.0);
    }
    let mut world = Vec::new();
    forward_kinematics(&rf.rig, &q, &mut world);
    let mut palette = Vec::new();
    model.fill_palette(&world, &mut palette);
    let got = model.skin_cpu(&palette);
    let skin = &rf.skins[0];
    for (v, inf) in prims[0].influences.iter().enumerate() {
        let mut top = inf.clone();
        top.sort_by(|a, b| b.1.total_cmp(&a.1));
        top.truncate(MAX_INFLUENCES);
        let sum: f32 = top.iter().map(|(_, w)| w).sum();
        let pos = prims[0].positions[v];
        let pos = DVec3::new(pos[0].into(), pos[1].into(), pos[2].into());
        let want: DVec3 = top
            .iter()
            .map(|&(j, w)| {
                let m = DMat4::from(world[skin.joints[j as usize]])
                    * skin.inverse_bind_matrices[j as usize];
                m.transform_point3(pos) * f64::from(w / sum)
            })
            .sum();
        assert!(
            (got[v].as_dvec3() - want).length() < 1e-5,
            "vertex {v}: {} vs {want}",
            got[v]
        );
        let kept: f32 = model.vertices[v].weights.iter().sum();
        assert!((kept - 1.0).abs() < 1e-6);
        // the four lightest (set 2's normalised bytes, ≈ 0.04 each) were dropped
        for &(j, _) in inf.iter().filter(|i| !top.contains(i)) {
            assert!(j >= 8, "vertex {v}: joint {j} dropped");
            assert_eq!(
                model.joint_weight(v, skin.joints[j as usize]),
                0.0,
                "vertex {v} joint {j}"
            );
        }
        assert_eq!(inf.len() - top.len(), 4);
    }
}
