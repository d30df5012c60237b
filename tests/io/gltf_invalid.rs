//! The Khronos validator's bad-input corpus (`../shared/gltf-invalid`): every file loads or
//! fails cleanly (one-line error that starts with the path), never panics and takes under 2 s;
//! files the validator rejects in the categories a rig loader reads must be rejected, and the
//! files it accepts there must load. A file that loads is also opened as the window opens it
//! (animations, meshes, images decoded for the GPU), inside the same time limit.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use ik_playground::io::load_rig;

/// Categories (`base/<cat>/…`) whose errors concern what a rig loader reads.
const STRICT: [&str; 8] = [
    "json",
    "glb",
    "buffer",
    "buffer_view",
    "accessor",
    "node",
    "skin",
    "scene",
];

/// Categories outside [`STRICT`] where this loader rejects every file with validator errors
/// anyway, because they concern skinning data (pinned so that a regression shows).
const ALSO_REJECTED: [&str; 4] = [
    "base/skin_data/invalid_ibm.gltf",
    "base/mesh/unequal_joints.gltf",
    "base/mesh_data/joints_weights_complex.gltf",
    "base/mesh_data/joints_no_weights.gltf",
];

const LIMIT: Duration = Duration::from_secs(2);

/// The corpus's folder, where its manifest is there; otherwise says `skipped`.
fn corpus() -> Option<PathBuf> {
    let manifest = crate::common::shared_or_skip("gltf-invalid/MANIFEST.tsv")?;
    manifest.parent().map(Path::to_path_buf)
}

struct Row {
    rel: String,
    errors: usize,
    codes: String,
}

fn manifest(dir: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(dir.join("MANIFEST.tsv")).expect("MANIFEST.tsv is readable");
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let cols: Vec<&str> = l.split('\t').collect();
            Row {
                rel: cols[0].to_string(),
                errors: cols
                    .get(1)
                    .and_then(|c| c.parse().ok())
                    .expect("numErrors column"),
                codes: cols.get(5).unwrap_or(&"").to_string(),
            }
        })
        .collect()
}

enum Outcome {
    Loaded(usize),
    Failed(String),
    Panicked(String),
}

/// Loads `path` on its own thread so that a hang is reported instead of blocking the test.
fn run(path: &Path) -> Option<(Outcome, Duration)> {
    let (tx, rx) = mpsc::channel();
    let p = path.to_path_buf();
    std::thread::spawn(move || {
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| {
            let rf = load_rig(&p)?;
            // what the window does on top: clips, the mesh model, the textures
            #[cfg(feature = "gui")]
            {
                let doc = ik_playground::app::Document::open(&p, &[])?;
                assert_eq!(doc.rig().len(), rf.rig.len());
            }
            Ok::<_, ik_playground::io::LoadError>(rf)
        });
        let outcome = match r {
            Ok(Ok(rf)) => Outcome::Loaded(rf.rig.len()),
            Ok(Err(e)) => Outcome::Failed(e.to_string()),
            Err(_) => Outcome::Panicked("panicked".into()),
        };
        let _ = tx.send((outcome, t.elapsed()));
    });
    rx.recv_timeout(Duration::from_secs(20)).ok()
}

fn category(rel: &str) -> &str {
    rel.strip_prefix("base/")
        .and_then(|r| r.split('/').next())
        .unwrap_or("")
}

#[test]
fn invalid_corpus_loads_or_fails_cleanly() {
    let Some(dir) = corpus() else {
        return;
    };
    let rows = manifest(&dir);
    assert!(
        rows.len() >= 200,
        "only {} rows in MANIFEST.tsv",
        rows.len()
    );
    let mut offenders = Vec::new();
    let (mut loaded, mut failed) = (0, 0);
    let mut slowest = (Duration::ZERO, String::new());
    for row in &rows {
        let path = dir.join(&row.rel);
        let strict = STRICT.contains(&category(&row.rel));
        let must_fail = row.errors > 0 && (strict || ALSO_REJECTED.contains(&row.rel.as_str()));
        let must_load = row.errors == 0 && strict;
        let Some((outcome, took)) = run(&path) else {
            offenders.push(format!("{}: did not finish within 20 s", row.rel));
            continue;
        };
        if took > slowest.0 {
            slowest = (took, row.rel.clone());
        }
        if took > LIMIT {
            offenders.push(format!("{}: took {took:?}", row.rel));
        }
        match outcome {
            Outcome::Panicked(m) => offenders.push(format!("{}: {m}", row.rel)),
            Outcome::Loaded(joints) => {
                loaded += 1;
                if must_fail {
                    offenders.push(format!(
                        "{}: loaded ({joints} joints) but the validator reports {} error(s): {}",
                        row.rel, row.errors, row.codes
                    ));
                }
            }
            Outcome::Failed(msg) => {
                failed += 1;
                let label = path.display().to_string();
                if !msg.starts_with(&format!("{label}: ")) || msg.contains('\n') {
                    offenders.push(format!(
                        "{}: error is not one line starting with the path: {msg:?}",
                        row.rel
                    ));
                }
                if must_load {
                    offenders.push(format!(
                        "{}: valid for the validator but rejected: {msg}",
                        row.rel
                    ));
                }
                println!("{}\t{msg}", row.rel);
            }
        }
    }
    println!(
        "{} files: {loaded} loaded, {failed} rejected; slowest {} ({:?})",
        rows.len(),
        slowest.1,
        slowest.0
    );
    assert!(
        offenders.is_empty(),
        "{} offending file(s):\n{}",
        offenders.len(),
        offenders.join("\n")
    );
}

/// `ik-playground info` on every invalid file: exit 0 (it loads) or 1 with one line on stderr
/// that names the file — never a panic (exit 101), never a hang.
#[test]
fn info_reports_every_invalid_file_cleanly() {
    let Some(dir) = corpus() else {
        return;
    };
    let bin = env!("CARGO_BIN_EXE_ik-playground");
    let mut offenders = Vec::new();
    for row in manifest(&dir) {
        let path = dir.join(&row.rel);
        let start = std::time::Instant::now();
        let out = match std::process::Command::new(bin)
            .arg("info")
            .arg(&path)
            .output()
        {
            Ok(o) => o,
            Err(e) => panic!("cannot run {bin}: {e}"),
        };
        let took = start.elapsed();
        let stderr = String::from_utf8_lossy(&out.stderr);
        match out.status.code() {
            Some(0) => {}
            Some(1) => {
                let lines: Vec<&str> = stderr.lines().collect();
                let names = path.file_name().and_then(|f| f.to_str()).unwrap_or("?");
                if lines.len() != 1 || !lines[0].contains(names) {
                    offenders.push(format!("{}: stderr {stderr:?}", row.rel));
                }
            }
            other => offenders.push(format!("{}: exit {other:?}, stderr {stderr:?}", row.rel)),
        }
        if took > LIMIT + Duration::from_secs(1) {
            offenders.push(format!("{}: took {took:?}", row.rel));
        }
    }
    assert!(
        offenders.is_empty(),
        "{} offending file(s):\n{}",
        offenders.len(),
        offenders.join("\n")
    );
}
