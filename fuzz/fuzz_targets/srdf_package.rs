//! The SRDF and `package.xml` readers, on arbitrary bytes. The input is up to three parts
//! separated by [`SEPARATOR`]: a URDF, the SRDF beside it (`robot.srdf`, read for default goals
//! and the opening state) and the `package.xml` of the folder that holds both (a package that
//! `package://` mesh URIs may name). `fuzz/run.sh` seeds it with the shared robots and their
//! SRDFs. Any outcome but a panic, a hang, a stack overflow or an out-of-memory is fine.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use ik_playground::io::urdf::{self, packages};
use libfuzzer_sys::fuzz_target;

/// Between the parts of an input.
const SEPARATOR: &[u8] = b"\n@@IKP-PART@@\n";

fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("ikp-fuzz-srdf-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a scratch folder");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    let mut parts = Vec::new();
    let mut rest = data;
    while parts.len() < 2 {
        match rest.windows(SEPARATOR.len()).position(|w| w == SEPARATOR) {
            Some(i) => {
                parts.push(&rest[..i]);
                rest = &rest[i + SEPARATOR.len()..];
            }
            None => break,
        }
    }
    parts.push(rest);
    let _ = packages::package_name(parts.last().copied().unwrap_or_default());
    for (k, name) in ["robot.srdf", "package.xml"].iter().enumerate() {
        let path = dir.join(name);
        match parts.get(k + 1) {
            Some(bytes) => std::fs::write(&path, bytes).expect("writes"),
            None => {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
    let _ = urdf::convert(&dir.join("robot.urdf"), parts[0], &[]);
});
