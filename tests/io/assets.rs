//! The rigs in `assets/` are what `src/io/builtin.rs` generates, and each loads back as the same
//! rig. `IK_UPDATE_ASSETS=1 cargo test --release --test io assets` rewrites them.

use std::path::Path;

use ik_playground::io::builtin::{self, BUILTINS};
use ik_playground::io::load_rig_from_slice;

#[test]
fn assets_are_generated_and_load_back() {
    let update = std::env::var_os("IK_UPDATE_ASSETS").is_some();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for b in BUILTINS {
        let text =
            builtin::generate_gltf(b.name).unwrap_or_else(|| panic!("no generator for {}", b.name));
        let path = dir.join(format!("{}.gltf", b.name));
        if update {
            std::fs::write(&path, &text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            continue;
        }
        let on_disk =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            on_disk == text && b.gltf == text,
            "{} differs from the generator: run IK_UPDATE_ASSETS=1 cargo test --release --test io assets",
            path.display()
        );
        let loaded =
            load_rig_from_slice(text.as_bytes(), None, b.name).unwrap_or_else(|e| panic!("{e}"));
        let generated = builtin::generate(b.name).unwrap_or_else(|| panic!("{}", b.name));
        assert_eq!(loaded.rig.len(), generated.len(), "{}", b.name);
        for (a, g) in loaded.rig.joints().iter().zip(generated.joints()) {
            assert_eq!(a.name, g.name);
            assert_eq!(a.parent, g.parent);
            assert_eq!(a.kind, g.kind, "{}", a.name);
            assert!(
                (a.rest.translation - g.rest.translation).length() < 1e-15,
                "{}",
                a.name
            );
            assert!(
                a.rest.rotation.abs_diff_eq(g.rest.rotation, 1e-15),
                "{}",
                a.name
            );
        }
    }
}

#[test]
fn builtins_have_the_documented_sizes() {
    let dofs = |n: &str| builtin::generate(n).map(|r| r.dof_count());
    assert_eq!(dofs("planar2"), Some(2));
    assert_eq!(dofs("lecture4"), Some(4));
    assert_eq!(dofs("arm7"), Some(7));
    assert_eq!(dofs("humanoid"), Some(46));
    let tentacle = builtin::generate("tentacle").map(|r| r.len());
    assert!(tentacle.is_some_and(|n| n >= 100));
}
