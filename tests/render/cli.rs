//! `ik-playground screenshot` end to end: a small rig written here, rendered headless; the
//! PNG decodes, has the requested size and shows the joint colours. Usage and input errors
//! exit with 2 and 1 and one line on stderr.
//!
//! Needs a wgpu adapter (llvmpipe or lavapipe is enough); without one the rendering tests
//! fail with a message naming the packages to install.
#![cfg(feature = "gui")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A y-up arm: free root, ball shoulder (swing-limited), pin elbow, prism slide, fixed tip,
/// and a fixed side branch.
const RIG: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[
{"name":"root","translation":[0,0.15,0],"children":[1,5],"extras":{"ik":{"joint":"free"}}},
{"name":"shoulder","translation":[0,0.45,0],"children":[2],"extras":{"ik":{"joint":"ball","swing":0.7}}},
{"name":"elbow","translation":[0,0.5,0],"children":[3],"extras":{"ik":{"joint":"revolute","axis":[0,0,1],"limits":[-2.2,0.4]}}},
{"name":"slide","translation":[0.35,0,0],"children":[4],"extras":{"ik":{"joint":"prismatic","axis":[1,0,0],"limits":[0,0.15]}}},
{"name":"tip","translation":[0.15,0,0],"extras":{"ik":{"joint":"fixed"}}},
{"name":"side","translation":[-0.3,0.1,0.1],"extras":{"ik":{"joint":"fixed"}}}]}"#;

fn work_dir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("render_cli_{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("arm.gltf"), RIG).expect("rig written");
    dir
}

fn run(dir: &Path, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ik-playground"));
    cmd.current_dir(dir).args(args);
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // Mesa's Vulkan WSI complains on stderr without one (see DESIGN.md §3).
        let xdg = dir.join("xdg");
        std::fs::create_dir_all(&xdg).expect("runtime dir");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700))
                .expect("chmod 700");
        }
        cmd.env("XDG_RUNTIME_DIR", xdg);
    }
    cmd.output().expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The `error: ...` lines on stderr (the GL backend may log driver chatter besides them).
fn error_lines(o: &Output) -> Vec<String> {
    stderr(o)
        .lines()
        .filter(|l| l.starts_with("error"))
        .map(str::to_owned)
        .collect()
}

fn is_amber(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0;
    r > 150 && g > 70 && g < 200 && b < 90 && r > g + 40
}

fn is_cyan(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0;
    b > 130 && g > 110 && r < 110 && b > r + 60
}

#[test]
fn screenshot_writes_a_png_of_the_requested_size_with_the_joint_colours() {
    let dir = work_dir("ok");
    let o = run(
        &dir,
        &[
            "screenshot",
            "arm.gltf",
            "--out",
            "shot.png",
            "--size",
            "320x200",
            "--goal",
            "tip=0.3,0.9,0.2",
            "--select",
            "elbow",
        ],
    );
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        stderr(&o)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("320x200") && stdout.contains("shot.png"),
        "{stdout}"
    );
    let img = image::open(dir.join("shot.png"))
        .expect("PNG decodes")
        .to_rgba8();
    assert_eq!(img.dimensions(), (320, 200));
    let amber = img.pixels().filter(|p| is_amber(p)).count();
    let cyan = img.pixels().filter(|p| is_cyan(p)).count();
    assert!(amber > 20, "pin joint colour: {amber} pixels");
    assert!(cyan > 10, "ball joint colour: {cyan} pixels");
    let first = img.get_pixel(0, 0);
    assert!(
        img.pixels().filter(|p| *p != first).count() > 5000,
        "not blank"
    );
    // Atomic write: no temporary file is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn default_size_is_1280x720() {
    let dir = work_dir("default_size");
    let o = run(&dir, &["screenshot", "arm.gltf", "--out", "big.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(dir.join("big.png")).expect("PNG decodes");
    assert_eq!((img.width(), img.height()), (1280, 720));
}

#[test]
fn unknown_effector_is_a_one_line_error() {
    let dir = work_dir("bad_effector");
    let o = run(
        &dir,
        &[
            "screenshot",
            "arm.gltf",
            "--out",
            "x.png",
            "--goal",
            "hand=0,1,0",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let errors = error_lines(&o);
    assert_eq!(errors.len(), 1, "{}", stderr(&o));
    assert!(errors[0].contains("no joint 'hand'"), "{}", errors[0]);
    assert!(!dir.join("x.png").exists());
}

#[test]
fn missing_rig_and_unwritable_output_are_errors() {
    let dir = work_dir("io");
    let o = run(&dir, &["screenshot", "nope.gltf", "--out", "x.png"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(error_lines(&o).len(), 1, "{}", stderr(&o));
    let o = run(
        &dir,
        &[
            "screenshot",
            "arm.gltf",
            "--out",
            "no/such/dir/x.png",
            "--size",
            "16x16",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let errors = error_lines(&o);
    assert_eq!(errors.len(), 1, "{}", stderr(&o));
    assert!(errors[0].contains("no/such/dir/x.png"), "{}", errors[0]);
}

#[test]
fn malformed_arguments_are_usage_errors() {
    let dir = work_dir("usage");
    for args in [
        &["screenshot", "arm.gltf", "--out", "x.png", "--size", "12x"][..],
        &["screenshot", "arm.gltf", "--out", "x.png", "--size", "0x10"],
        &[
            "screenshot",
            "arm.gltf",
            "--out",
            "x.png",
            "--goal",
            "tip=1,2",
        ],
        &["screenshot", "arm.gltf", "--out", "x.png", "--goal", "tip"],
        &[
            "screenshot",
            "arm.gltf",
            "--out",
            "x.png",
            "--solver",
            "magic",
        ],
        &["screenshot", "arm.gltf"],
    ] {
        let o = run(&dir, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let first = stderr(&o).lines().next().unwrap_or_default().to_owned();
        assert!(first.starts_with("error:"), "{args:?}: {first}");
    }
}
