//! Every `shaders/*.wgsl`, with `shaders/common.wgsl` prepended as the renderer embeds it,
//! parses and validates with naga (the version wgpu uses), the entry points the renderer names
//! exist, and the `Frame` and `Material` uniforms have the sizes of `FrameUniforms` and
//! `MaterialUniform` on the Rust side.
#![cfg(feature = "gui")]

use std::path::Path;

use ik_playground::render::{FrameUniforms, MaterialUniform, COMMON_WGSL, SHADERS};
use wgpu::naga;

fn validate(name: &str, source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string_with_path(source, name)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string_with_path(source, name)));
    module
}

fn struct_span(module: &naga::Module, name: &str) -> Option<u32> {
    module.types.iter().find_map(|(_, ty)| match &ty.inner {
        naga::TypeInner::Struct { span, .. } if ty.name.as_deref() == Some(name) => Some(*span),
        _ => None,
    })
}

fn frame_span(module: &naga::Module) -> Option<u32> {
    struct_span(module, "Frame")
}

#[test]
fn every_shader_file_parses_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("shaders/ exists") {
        let path = entry.expect("readable entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let name = path.display().to_string();
        let own = std::fs::read_to_string(&path).expect("readable shader");
        let source = if path.file_name().and_then(|n| n.to_str()) == Some("common.wgsl") {
            own
        } else {
            format!("{COMMON_WGSL}{own}")
        };
        let module = validate(&name, &source);
        if let Some(span) = frame_span(&module) {
            assert_eq!(
                span as usize,
                std::mem::size_of::<FrameUniforms>(),
                "{name}: struct Frame is out of sync with FrameUniforms"
            );
        }
        if let Some(span) = struct_span(&module, "Material") {
            assert_eq!(
                span as usize,
                std::mem::size_of::<MaterialUniform>(),
                "{name}: struct Material is out of sync with MaterialUniform"
            );
        }
        count += 1;
    }
    assert!(
        count >= SHADERS.len(),
        "found {count} shaders in {}",
        dir.display()
    );
}

#[test]
fn embedded_shaders_are_the_files_and_have_the_entry_points() {
    let entry_points: &[(&str, &[&str])] = &[
        ("background.wgsl", &["vs_main", "fs_main"]),
        ("mesh.wgsl", &["vs_solid", "fs_solid", "vs_tri", "fs_tri"]),
        ("line.wgsl", &["vs_line", "fs_line"]),
        ("skin.wgsl", &["vs_skin", "fs_skin"]),
    ];
    for (name, source) in SHADERS {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("shaders")
            .join(name);
        let on_disk = std::fs::read_to_string(&path).expect("embedded shader exists on disk");
        assert_eq!(&format!("{COMMON_WGSL}{on_disk}"), source, "{name}");
        let module = validate(name, source);
        let expected = entry_points
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, e)| *e)
            .unwrap_or_else(|| panic!("{name}: list its entry points in this test"));
        for e in expected {
            assert!(
                module.entry_points.iter().any(|ep| ep.name == *e),
                "{name} lacks entry point {e}"
            );
        }
        assert!(
            frame_span(&module).is_some(),
            "{name} declares struct Frame"
        );
    }
}
