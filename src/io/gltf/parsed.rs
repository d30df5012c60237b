//! The parsed document: every object the rig is made from, checked, in typed form
//! ([`Parsed::parse`] runs the checks in dependency order: buffers, views, accessors, meshes,
//! nodes, hierarchy, scenes, skins).

use serde_json::{Map, Value};

use super::accessors::AccessorInfo;
use super::buffers::{BufferInfo, ViewInfo};
use super::container::Container;
use super::error::{bad, labelled, quoted, R};
use super::json::{collection, kind_name, Obj};
use super::nodes::NodeInfo;
use super::validate::{MeshInfo, SkinInfo};
use crate::io::files::{FileRef, Folders};

/// The most nodes a glTF document may have.
pub const MAX_NODES: usize = 100_000;

/// A glTF document as the rig is made from it: every object it needs, parsed and checked, with
/// the warnings so far.
pub(super) struct Parsed<'v> {
    pub(super) warnings: Vec<String>,
    /// The external files read or referred to (buffers, images).
    pub(super) inputs: Vec<FileRef>,
    pub(super) folders: Option<Folders>,
    /// Bytes of external buffer files read so far (see [`crate::io::files::MAX_EXTERNAL_BUFFERS`]).
    pub(super) external_bytes: u64,
    pub(super) buffers: Vec<BufferInfo>,
    pub(super) views: Vec<ViewInfo>,
    pub(super) accessors: Vec<AccessorInfo>,
    pub(super) meshes: Vec<MeshInfo>,
    pub(super) nodes: Vec<NodeInfo<'v>>,
    pub(super) parent: Vec<Option<usize>>,
    pub(super) root_of: Vec<usize>,
    /// Pre/post order numbers of a walk over the forest, for O(1) ancestor tests.
    pub(super) tin: Vec<usize>,
    pub(super) tout: Vec<usize>,
    pub(super) scenes: Vec<Vec<usize>>,
    pub(super) scene: Option<usize>,
    pub(super) skins: Vec<SkinInfo>,
}

impl<'v> Parsed<'v> {
    pub(super) fn node_label(&self, i: usize) -> String {
        labelled("node", i, self.nodes[i].name)
    }

    pub(super) fn skin_label(&self, k: usize) -> String {
        labelled("skin", k, self.skins[k].name.as_deref())
    }

    pub(super) fn is_ancestor_or_self(&self, a: usize, n: usize) -> bool {
        self.tin[a] <= self.tin[n] && self.tout[n] <= self.tout[a]
    }

    pub(super) fn parse(
        root_value: &'v Value,
        container: &Container<'_>,
        folders: Option<&Folders>,
        mut warnings: Vec<String>,
    ) -> R<Parsed<'v>> {
        let root = root_value
            .as_object()
            .ok_or_else(|| bad("the top level is not an object"))?;
        check_asset(root, &mut warnings)?;
        check_extensions(root, &mut warnings)?;

        let w = &mut warnings;
        let buffer_objs = collection(root, "buffers", "buffer", true, w)?;
        let view_objs = collection(root, "bufferViews", "bufferView", true, w)?;
        let accessor_objs = collection(root, "accessors", "accessor", true, w)?;
        let mesh_objs = collection(root, "meshes", "mesh", true, w)?;
        let node_objs = collection(root, "nodes", "node", true, w)?;
        if node_objs.len() > MAX_NODES {
            return Err(bad(format!(
                "the file has {} nodes, more than the {MAX_NODES} a rig file may have",
                node_objs.len()
            )));
        }
        let scene_objs = collection(root, "scenes", "scene", true, w)?;
        let skin_objs = collection(root, "skins", "skin", true, w)?;
        let camera_count = collection(root, "cameras", "camera", false, w)?.len();
        for (key, singular) in [
            ("animations", "animation"),
            ("images", "image"),
            ("materials", "material"),
            ("samplers", "sampler"),
            ("textures", "texture"),
        ] {
            collection(root, key, singular, false, w)?;
        }

        let mut doc = Parsed {
            warnings,
            inputs: Vec::new(),
            folders: folders.cloned(),
            external_bytes: 0,
            buffers: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
            meshes: Vec::new(),
            nodes: Vec::new(),
            parent: Vec::new(),
            root_of: Vec::new(),
            tin: Vec::new(),
            tout: Vec::new(),
            scenes: Vec::new(),
            scene: None,
            skins: Vec::new(),
        };
        doc.parse_buffers(&buffer_objs, container, folders)?;
        doc.note_images(root, folders);
        doc.parse_views(&view_objs)?;
        doc.parse_accessors(&accessor_objs)?;
        doc.parse_meshes(&mesh_objs)?;
        doc.parse_nodes(&node_objs, skin_objs.len(), camera_count)?;
        doc.build_hierarchy()?;
        let scene_key = Obj {
            map: root,
            what: "the top level".into(),
        };
        doc.parse_scenes(&scene_objs, &scene_key)?;
        doc.parse_skins(&skin_objs)?;
        doc.check_skin_scenes()?;
        doc.check_vertex_joints()?;
        Ok(doc)
    }
}
fn check_asset(root: &Map<String, Value>, warnings: &mut Vec<String>) -> R<()> {
    let asset = match root.get("asset") {
        Some(Value::Object(m)) => Obj {
            map: m,
            what: "asset".into(),
        },
        Some(v) => {
            return Err(bad(format!(
                "asset must be an object, not {}",
                kind_name(v)
            )))
        }
        None => return Err(bad("asset is missing")),
    };
    let parse = |key: &str| -> R<Option<(u64, u64)>> {
        let Some(s) = asset.string(key)? else {
            return Ok(None);
        };
        let mut it = s.splitn(2, '.');
        let num = |p: Option<&str>| {
            p.filter(|p| !p.is_empty() && p.bytes().all(|c| c.is_ascii_digit()))
                .and_then(|p| p.parse::<u64>().ok())
        };
        match (num(it.next()), num(it.next())) {
            (Some(a), Some(b)) => Ok(Some((a, b))),
            _ => Err(bad(format!(
                "asset.{key} {} is not of the form <major>.<minor>",
                quoted(s)
            ))),
        }
    };
    let version = parse("version")?.ok_or_else(|| bad("asset.version is missing"))?;
    if version.0 != 2 {
        return Err(bad(format!(
            "asset.version {}.{} is not glTF 2.x",
            version.0, version.1
        )));
    }
    if version.1 > 0 {
        warnings.push(format!(
            "asset.version 2.{} is newer than 2.0; loading as 2.0",
            version.1
        ));
    }
    if let Some(min) = parse("minVersion")? {
        if min > version {
            return Err(bad(format!(
                "asset.minVersion {}.{} is greater than asset.version",
                min.0, min.1
            )));
        }
        if min > (2, 0) {
            warnings.push(format!(
                "asset.minVersion {}.{} is newer than 2.0; loading as 2.0",
                min.0, min.1
            ));
        }
    }
    Ok(())
}

/// The extensions this loader implements, the only ones a file may list in
/// `extensionsRequired`: VRM 0.x's `VRM` and VRM 1.0's `VRMC_vrm` (their humanoid bones name the
/// default goals' roles, see [`super::hints`]). Nothing else is read — not `KHR_materials_*`,
/// `KHR_texture_transform`, `KHR_mesh_quantization` (a mesh's positions and normals are read as
/// float only), Draco or meshopt compression — so a file that requires any other extension is
/// refused, as the glTF specification asks of a loader that does not support one.
pub const IMPLEMENTED_EXTENSIONS: [&str; 2] = ["VRM", "VRMC_vrm"];

fn check_extensions(root: &Map<String, Value>, warnings: &mut Vec<String>) -> R<()> {
    for key in ["extensionsUsed", "extensionsRequired"] {
        match root.get(key) {
            None => {}
            Some(Value::Array(a))
                if key == "extensionsRequired" && a.iter().all(Value::is_string) =>
            {
                let mut seen = std::collections::HashSet::new();
                let missing: Vec<&str> = a
                    .iter()
                    .filter_map(Value::as_str)
                    .filter(|n| !IMPLEMENTED_EXTENSIONS.contains(n) && seen.insert(*n))
                    .collect();
                if !missing.is_empty() {
                    let names: Vec<String> = missing.iter().map(|n| quoted(n)).collect();
                    return Err(bad(format!(
                        "extensionsRequired names {} {}, which this loader does not implement \
                         (a required extension cannot be ignored; implemented: {})",
                        if names.len() == 1 {
                            "extension"
                        } else {
                            "extensions"
                        },
                        names.join(", "),
                        IMPLEMENTED_EXTENSIONS.join(", ")
                    )));
                }
            }
            Some(Value::Array(a)) if a.iter().all(Value::is_string) => {}
            Some(_) => warnings.push(format!("{key} is not an array of strings; ignored")),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{err, load};

    #[test]
    fn structural_errors_name_objects() {
        let cases = [
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"a","children":[1]},{"name":"b","children":[0]}]}"#,
                "part of a cycle",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"children":[2]},{"children":[2]},{"name":"kid"}]}"#,
                "node 2 ('kid') is a child of both node 0 and node 1",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"r","rotation":[1,1,1,1]}]}"#,
                "node 0 ('r'): rotation is not a unit quaternion",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"t","translation":[1e39,0,0]}]}"#,
                "node 0 ('t'): translation[0]",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"c","children":[5]}]}"#,
                "node 0 ('c'): children[0] refers to node 5",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[]}"#,
                "nodes is an empty array",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"children":[1]},{}],"scenes":[{"nodes":[1]}]}"#,
                "scene 0: lists node 1, which is a child of node 0",
            ),
            (r#"{"asset":{"version":"1.0"}}"#, "asset.version 1.0"),
            (r#"{}"#, "asset is missing"),
            (r#"[]"#, "not an object"),
            (
                r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AA=="}]}"#,
                "buffer 0: byteLength is 4 but data URI has only 1 bytes",
            ),
            (
                r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"x.bin"}]}"#,
                "without a base folder",
            ),
            (
                r#"{"asset":{"version":"2.0"},"extensionsUsed":["EXT_unknown_thing"],"extensionsRequired":["EXT_unknown_thing"],"nodes":[{"name":"a"}]}"#,
                "extensionsRequired names extension 'EXT_unknown_thing', which this loader does not implement",
            ),
            (
                r#"{"asset":{"version":"2.0"},"extensionsRequired":["VRM","KHR_mesh_quantization","KHR_texture_transform"],"nodes":[{"name":"a"}]}"#,
                "extensions 'KHR_mesh_quantization', 'KHR_texture_transform', which",
            ),
        ];
        for (json, want) in cases {
            let e = err(json);
            assert!(e.starts_with("test.gltf: "), "{e}");
            assert!(e.contains(want), "{json}: {e} should contain {want}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn required_extensions_that_are_implemented_load() {
        for ext in super::IMPLEMENTED_EXTENSIONS {
            let json = format!(
                r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["{ext}"],"extensionsRequired":["{ext}"],"nodes":[{{"name":"a"}}]}}"#
            );
            let rf = load(&json).unwrap_or_else(|e| panic!("{ext}: {e}"));
            assert_eq!(rf.rig.len(), 1);
        }
        // used but not required: a warning-free load, whatever the extension
        let rf = load(
            r#"{"asset":{"version":"2.0"},"extensionsUsed":["EXT_unknown_thing"],"nodes":[{"name":"a"}]}"#,
        )
        .expect("loads");
        assert!(rf.warnings.is_empty(), "{:?}", rf.warnings);
    }

    /// Numbers in messages have at most six significant digits, however many the file wrote
    /// (`1e-320` would otherwise print as 320 digits, `0.1 + 0.2` as 17).
    #[test]
    fn numbers_in_messages_are_short() {
        let pin = |extra: &str| {
            format!(
                r#"{{"asset":{{"version":"2.0"}},"nodes":[{{"name":"j","extras":{{"ik":{{"joint":"revolute",{extra}}}}}}}]}}"#
            )
        };
        let cases = [
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"t","translation":[1.2345678901234567e39,0,0]}]}"#.to_string(),
                "translation[0] = 1.23457e39 is not a finite float32 value",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"r","rotation":[0.30000000000000004,0,0,0.1]}]}"#.to_string(),
                "rotation is not a unit quaternion (length 0.316228)",
            ),
            (
                r#"{"asset":{"version":"2.0"},"nodes":[{"name":"m","matrix":[1,0,0,0.30000000000000004,0,1,0,0,0,0,1,0,0,0,0,1]}]}"#.to_string(),
                "is not affine (last row [0.3, 0, 0, 1])",
            ),
            (
                pin(r#""axis":[0,0,1],"limits":[0.30000000000000004,1e-320]"#),
                "limits [0.3, 1e-320] has lo > hi",
            ),
            (
                pin(r#""axis":[1e-320,0,0.30000000000000004e-300]"#),
                "axis [1e-320, 0, 3e-301] has zero (or non-finite) length",
            ),
        ];
        for (json, want) in cases {
            let e = err(&json);
            assert!(e.contains(want), "{json}: {e} should contain {want}");
            let longest_digits = e
                .split(|c: char| !c.is_ascii_digit())
                .map(str::len)
                .max()
                .unwrap_or(0);
            assert!(longest_digits <= 6, "{e}");
        }
    }
}
