//! Hostile rig files, generated here (nothing third-party): a million nodes, a hierarchy 100 000
//! deep, non-finite and overflowing transforms, a skin whose joint indices are out of range, a
//! 2 GB declared buffer. Each is refused with a message naming the file and the problem, or
//! loaded, without a panic, a stack overflow or an attempt to allocate what the file declares.

use std::path::{Path, PathBuf};

use ik_playground::io::load_rig;
use ik_playground::kinematics::forward_kinematics;
use serde_json::{json, Value};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("writes the test file");
    p
}

fn doc(nodes: Value, extra: Value) -> String {
    let mut d = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
    });
    if let (Some(d), Some(e)) = (d.as_object_mut(), extra.as_object()) {
        for (k, v) in e {
            d.insert(k.clone(), v.clone());
        }
    }
    d.to_string()
}

/// `bytes` as a base64 `data:` URI.
fn data(bytes: &[u8]) -> String {
    use base64::Engine as _;
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

fn refused(path: &Path, needles: &[&str]) {
    let err = match load_rig(path) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => e.to_string(),
    };
    let file = path.file_name().and_then(|f| f.to_str()).unwrap_or("?");
    assert!(err.contains(file), "the message names the file: {err}");
    for n in needles {
        assert!(err.contains(n), "'{n}' missing from: {err}");
    }
    assert!(err.len() < 400, "a message, not a dump: {err}");
}

#[test]
fn a_million_nodes_load_or_are_refused_cleanly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let n = 1_000_000usize;
    let mut nodes = vec![json!({"children": (1..n).collect::<Vec<_>>()})];
    nodes
        .extend((1..n).map(|i| json!({"name": format!("n{i}"), "translation": [0.001, 0.0, 0.0]})));
    let path = write(
        dir.path(),
        "million.gltf",
        &doc(Value::Array(nodes), json!({})),
    );
    match load_rig(&path) {
        Ok(rf) => {
            assert_eq!(rf.rig.len(), n);
            let mut w = Vec::new();
            forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut w);
            assert!(w.iter().all(|t| t.translation.is_finite()));
        }
        Err(e) => {
            // refused before it is parsed (too many JSON values) or after (too many nodes)
            let e = e.to_string();
            assert!(
                e.contains("million.gltf") && (e.contains("nodes") || e.contains("JSON values")),
                "{e}"
            );
        }
    }
}

#[test]
fn a_hierarchy_100_000_deep_loads_without_overflowing_the_stack() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = 100_000usize;
    let nodes: Vec<Value> = (0..d)
        .map(|i| {
            if i + 1 < d {
                json!({"children": [i + 1], "translation": [0.0, 1e-5, 0.0]})
            } else {
                json!({"name": "tip"})
            }
        })
        .collect();
    let path = write(
        dir.path(),
        "deep.gltf",
        &doc(Value::Array(nodes), json!({})),
    );
    // run on a small stack: recursion over the hierarchy would overflow it
    let handle = std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(move || {
            load_rig(&path)
                .map(|rf| rf.rig.len())
                .map_err(|e| e.to_string())
        })
        .expect("spawns");
    let loaded = handle.join().expect("no stack overflow, no panic");
    match loaded {
        Ok(len) => assert_eq!(len, d),
        Err(e) => assert!(e.contains("deep.gltf"), "{e}"),
    }
}

#[test]
fn non_finite_and_overflowing_transforms_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    // JSON has no NaN or infinity: the literal is a syntax error, 1e999 out of range
    let nan = write(
        dir.path(),
        "nan.gltf",
        r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"translation":[NaN,0,0]}]}"#,
    );
    refused(&nan, &["JSON"]);
    let big = write(
        dir.path(),
        "bigexp.gltf",
        r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"translation":[1e999,0,0]}]}"#,
    );
    refused(&big, &["JSON", "out of range"]);
    // beyond float32
    let huge = write(
        dir.path(),
        "huge.gltf",
        &doc(json!([{"scale": [1e300, 1.0, 1.0]}]), json!({})),
    );
    refused(&huge, &["node 0", "scale", "float32"]);
    // each finite, the product not: world transforms overflow
    let nodes: Vec<Value> = (0..12)
        .map(|i| {
            if i < 11 {
                json!({"children": [i + 1], "scale": [1e37, 1e37, 1e37]})
            } else {
                json!({"translation": [1.0, 0.0, 0.0]})
            }
        })
        .collect();
    let overflow = write(
        dir.path(),
        "overflow.gltf",
        &doc(Value::Array(nodes), json!({})),
    );
    match load_rig(&overflow) {
        Err(e) => assert!(e.to_string().contains("overflow.gltf"), "{e}"),
        Ok(rf) => {
            // loaded: then its world transforms must say so rather than hold NaN silently
            let mut w = Vec::new();
            forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut w);
            panic!(
                "a rig whose rest pose overflows loaded (last translation {:?})",
                w.last().map(|t| t.translation)
            );
        }
    }
}

#[test]
fn skin_joint_indices_out_of_range_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = write(
        dir.path(),
        "skin.gltf",
        &doc(
            json!([{"children": [1]}, {}]),
            json!({"skins": [{"joints": [0, 1, 7]}]}),
        ),
    );
    refused(&path, &["skin 0", "node 7"]);
}

#[test]
fn a_2_gb_declared_buffer_is_refused_without_allocating_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("big.bin"), [0u8; 16]).expect("writes");
    let path = write(
        dir.path(),
        "bigbuf.gltf",
        &doc(
            json!([{}]),
            json!({"buffers": [{"byteLength": 2_147_483_648u64, "uri": "big.bin"}]}),
        ),
    );
    refused(&path, &["buffer 0", "2147483648"]);
    // embedded: a data URI cannot hold what it declares either
    let path = write(
        dir.path(),
        "bigdata.gltf",
        &doc(
            json!([{}]),
            json!({"buffers": [{"byteLength": 2_147_483_648u64,
                "uri": "data:application/octet-stream;base64,AAAA"}]}),
        ),
    );
    refused(&path, &["buffer 0"]);
}

/// Images with neither `uri` nor `bufferView`, or a `bufferView` without `mimeType` (the `gltf`
/// crate's `Image::source` unwraps both; found by `cargo fuzz`), and an image that is not an
/// image: the file opens, the image is reported, nothing panics.
#[test]
fn broken_images_are_reported_not_fatal() {
    use ik_playground::io::gltf::mesh::image_bytes;
    use ik_playground::io::load_gltf;
    let dir = tempfile::tempdir().expect("tempdir");
    let text = doc(
        json!([{"name": "root"}]),
        json!({
            "images": [
                {},
                {"bufferView": 0},
                {"uri": data(b"not a png")},
            ],
            "bufferViews": [{"buffer": 0, "byteLength": 4}],
            "buffers": [{"byteLength": 4, "uri": data(b"abcd")}],
        }),
    );
    let path = write(dir.path(), "images.gltf", &text);
    let asset = load_gltf(&path).expect("loads");
    let e0 = image_bytes(&asset, 0).expect_err("no source");
    assert!(e0.contains("neither a uri nor a bufferView"), "{e0}");
    // a view without a MIME type still gives its bytes (decoders sniff the format)
    assert_eq!(image_bytes(&asset, 1).expect("bytes").0, b"abcd");
    assert_eq!(image_bytes(&asset, 2).expect("bytes").0, b"not a png");
    assert!(image_bytes(&asset, 3).is_err());
    #[cfg(feature = "gui")]
    {
        let doc = ik_playground::app::Document::open(&path, &[]).expect("the window opens it");
        assert_eq!(doc.rig().len(), 1);
    }
}

/// Animation channels the `gltf` crate's validation lets through and its accessors unwrap or
/// assert on: an unknown `path`, a target node that does not exist, times and values of the
/// wrong accessor types (found by `cargo fuzz` and the invalid corpus). The channels that remain
/// are read; nothing panics.
#[test]
fn broken_animation_channels_are_skipped() {
    use ik_playground::io::gltf::animation::{clips, pose_at};
    use ik_playground::io::load_gltf;
    let dir = tempfile::tempdir().expect("tempdir");
    use std::f32::consts::FRAC_1_SQRT_2;
    // times [0, 1]; rotations (x, y, z, w) identity and a quarter turn about z
    let mut bytes = Vec::new();
    for v in [
        0.0f32,
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        FRAC_1_SQRT_2,
        FRAC_1_SQRT_2,
    ] {
        bytes.extend(v.to_le_bytes());
    }
    let text = doc(
        json!([{"name": "root", "children": [1]}, {"name": "arm", "translation": [0, 1, 0],
                "extras": {"ik": {"joint": "revolute", "axis": [0, 0, 1]}}}]),
        json!({
            "animations": [{
                "samplers": [{"input": 0, "output": 1}, {"input": 1, "output": 0}],
                "channels": [
                    {"sampler": 0, "target": {"node": 1, "path": "rotatio"}},
                    {"sampler": 0, "target": {"node": 7, "path": "rotation"}},
                    {"sampler": 0, "target": {"node": 1, "path": "rotation"}},
                    {"sampler": 1, "target": {"node": 1, "path": "rotation"}},
                ],
            }],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR",
                 "min": [0], "max": [1]},
                {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC4"},
            ],
            "bufferViews": [
                {"buffer": 0, "byteLength": 8},
                {"buffer": 0, "byteOffset": 8, "byteLength": 32},
            ],
            "buffers": [{"byteLength": 40, "uri": data(&bytes)}],
        }),
    );
    let path = write(dir.path(), "anim.gltf", &text);
    let asset = load_gltf(&path).expect("loads");
    let c = clips(&asset).expect("the clips are read");
    assert_eq!(c.len(), 1, "the clip with one good channel");
    let q = pose_at(&asset, 0, 1.0).expect("samples");
    let arm = asset.rig_file.rig.find("arm").expect("arm");
    let dof = asset.rig_file.rig.dof_range(arm).start;
    assert!((q[dof] - std::f64::consts::FRAC_PI_2).abs() < 1e-5, "{q:?}");
}

/// Mesh attributes of the wrong type (POSITION as VEC4, found by `cargo fuzz`: the `gltf`
/// crate's reader asserts on it) are refused by the mesh reader naming the attribute; the rig
/// still loads.
#[test]
fn mistyped_mesh_attributes_are_refused() {
    use ik_playground::io::gltf::mesh::primitives;
    use ik_playground::io::load_gltf;
    let dir = tempfile::tempdir().expect("tempdir");
    let bytes = vec![0u8; 48];
    let uri = data(&bytes);
    let text = doc(
        json!([{"name": "root", "mesh": 0}]),
        json!({
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC4",
                           "min": [0, 0, 0], "max": [0, 0, 0]}],
            "bufferViews": [{"buffer": 0, "byteLength": 48}],
            "buffers": [{"byteLength": 48, "uri": uri}],
        }),
    );
    let path = write(dir.path(), "vec4.gltf", &text);
    let asset = load_gltf(&path).expect("the rig loads");
    let err = primitives(&asset).expect_err("refused").to_string();
    assert!(
        err.contains("vec4.gltf") && err.contains("POSITION is Vec4"),
        "{err}"
    );
}
