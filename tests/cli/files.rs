//! Files: nothing lost, nothing leaked, never stuck. The release binary against the families of
//! hostile and careless inputs a real user's folder can hold, each generated here in a
//! temporary folder: outputs aimed at inputs (by any spelling, through links), at devices, FIFOs
//! and folders; FIFOs, devices and folders as inputs; references that climb out of the rig's
//! folder; numbers out of range; duplicate names. Every run must finish within its time limit
//! and 1 GiB, never panic, exit with the documented code and one line, leave its inputs as they
//! were and leave no temporary file behind.

#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use ik_playground::io::builtin;
use serde_json::json;

/// What a run did.
struct Run {
    code: i32,
    stdout: String,
    stderr: String,
    max_rss: u64,
}

const LIMIT: Duration = Duration::from_secs(10);
#[cfg(feature = "gui")]
const WINDOW_LIMIT: Duration = Duration::from_secs(60);
const MEMORY: u64 = 1 << 30;

/// Runs the binary with `args` in `dir`, killing it past `limit`; measures its peak memory.
fn run_in(dir: &Path, args: &[&str], limit: Duration) -> Run {
    let out = dir.join(".run-stdout");
    let err = dir.join(".run-stderr");
    // reaped by wait4 below (which also gives its peak memory)
    #[allow(clippy::zombie_processes)]
    let mut child = Command::new(env!("CARGO_BIN_EXE_ik-playground"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).expect("stdout file"))
        .stderr(std::fs::File::create(&err).expect("stderr file"))
        .spawn()
        .expect("the binary runs");
    let pid = child.id() as libc::pid_t;
    let start = Instant::now();
    let (status, max_rss) = loop {
        let mut status = 0;
        // SAFETY: a zeroed rusage is a valid value to be filled in.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: waits for our own child, with valid pointers.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            break (status, usage.ru_maxrss as u64 * 1024);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} ran past {limit:?} (hung)");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        panic!("{args:?} was killed by signal {}", libc::WTERMSIG(status));
    };
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    let r = Run {
        code,
        stdout: read(&out),
        stderr: read(&err),
        max_rss,
    };
    let _ = std::fs::remove_file(out);
    let _ = std::fs::remove_file(err);
    assert_ne!(r.code, 101, "{args:?} panicked: {}", r.stderr);
    assert!(r.max_rss < MEMORY, "{args:?} used {} MiB", r.max_rss >> 20);
    r
}

fn run(dir: &Path, args: &[&str]) -> Run {
    run_in(dir, args, LIMIT)
}

/// Asserts an error run: exit `code`, one line on stderr containing every needle.
fn refused(r: &Run, code: i32, needles: &[&str], what: &str) {
    assert_eq!(r.code, code, "{what}: exit {} ({})", r.code, r.stderr);
    let lines: Vec<&str> = r.stderr.trim_end().lines().collect();
    if code == 1 {
        assert_eq!(lines.len(), 1, "{what}: one line: {:?}", r.stderr);
    }
    for n in needles {
        assert!(r.stderr.contains(n), "{what}: '{n}' not in {:?}", r.stderr);
    }
}

/// The files of a folder (names), without the runner's own.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("lists")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with(".run-"))
        .collect();
    v.sort();
    v
}

fn no_temporaries(dir: &Path) {
    let left: Vec<String> = listing(dir)
        .into_iter()
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(
        left.is_empty(),
        "temporary files left in {}: {left:?}",
        dir.display()
    );
}

/// Every file's bytes, to compare before and after.
fn snapshot(dir: &Path) -> Vec<(String, Option<Vec<u8>>)> {
    listing(dir)
        .into_iter()
        .map(|n| {
            let p = dir.join(&n);
            let bytes = std::fs::symlink_metadata(&p)
                .ok()
                .filter(|m| m.is_file())
                .and_then(|_| std::fs::read(&p).ok());
            (n, bytes)
        })
        .collect()
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).expect("path");
    // SAFETY: a valid C string.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

fn is_fifo(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_fifo())
}

fn is_root() -> bool {
    // SAFETY: no arguments.
    unsafe { libc::geteuid() == 0 }
}

/// A three-joint arm with an external buffer (`buf.bin`) and an image (`tex.png`), plus the
/// references `buffer_uri` / `image_uri` when given instead.
fn arm(buffer_uri: &str, image_uri: &str, limits: [f64; 2]) -> String {
    let pin = json!({"joint": "revolute", "axis": [0, 0, 1], "limits": limits});
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "base", "children": [1], "extras": {"ik": pin}},
            {"name": "elbow", "translation": [1, 0, 0], "children": [2], "extras": {"ik": pin}},
            {"name": "tip", "translation": [1, 0, 0]}
        ],
        "buffers": [{"uri": buffer_uri, "byteLength": 16}],
        "images": [{"uri": image_uri}]
    })
    .to_string()
}

const SECRET: &[u8] = b"SECRET-OUTSIDE-THE-RIG-FOLDER-0123456789";

/// A folder `root/rig` with `arm.gltf`, `buf.bin`, `tex.png`; and `root/secret.bin` outside it.
fn rig_folder(root: &Path) -> PathBuf {
    let dir = root.join("rig");
    std::fs::create_dir_all(&dir).expect("mkdir");
    std::fs::write(dir.join("arm.gltf"), arm("buf.bin", "tex.png", [-3.0, 3.0])).expect("write");
    std::fs::write(dir.join("buf.bin"), [7u8; 16]).expect("write");
    std::fs::write(dir.join("tex.png"), png_bytes()).expect("write");
    let mut secret = SECRET.to_vec();
    secret.resize(64, b'!');
    std::fs::write(root.join("secret.bin"), &secret).expect("write");
    dir
}

/// A 1 × 1 red PNG.
fn png_bytes() -> Vec<u8> {
    const PNG: &[u8] = &[
        0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A, 0x00, 0x00, 0x00, 0x0D, 0x49, 0x48, 0x44,
        0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00, 0x00, 0x90,
        0x77, 0x53, 0xDE, 0x00, 0x00, 0x00, 0x0C, 0x49, 0x44, 0x41, 0x54, 0x08, 0xD7, 0x63, 0xF8,
        0xCF, 0xC0, 0x00, 0x00, 0x03, 0x01, 0x01, 0x00, 0x18, 0xDD, 0x8D, 0xB0, 0x00, 0x00, 0x00,
        0x00, 0x49, 0x45, 0x4E, 0x44, 0xAE, 0x42, 0x60, 0x82,
    ];
    PNG.to_vec()
}

/// A tiny ik-bench/1 problem on the built-in planar arm in `dir`.
fn planar_targets(dir: &Path, dofs: &[&str], effectors: &[&str], cases: usize) -> PathBuf {
    std::fs::write(
        dir.join("planar2.gltf"),
        builtin::generate_gltf("planar2").expect("generator"),
    )
    .expect("write chain");
    let case = json!({"seed": vec![0.1; dofs.len()], "targets": vec![json!({"position": [0.5, 0.5, 0.0]}); effectors.len()]});
    let t = json!({
        "format": "ik-bench/1", "chain": "planar2.gltf", "effectors": effectors, "mode": "position",
        "dofs": dofs, "tolerance": {"position": 1e-5, "orientation": 1e-4},
        "cases": vec![case; cases],
    });
    let p = dir.join("t.targets.json");
    std::fs::write(&p, t.to_string()).expect("write targets");
    p
}

fn planar_track(dir: &Path) -> PathBuf {
    std::fs::write(
        dir.join("planar2.gltf"),
        builtin::generate_gltf("planar2").expect("generator"),
    )
    .expect("write chain");
    let t = json!({
        "format": "ik-bench-track/1", "chain": "planar2.gltf", "effectors": ["tip"],
        "mode": "position", "dofs": ["theta1", "theta2"], "start": [0.1, 0.2],
        "frames": [[{"position": [0.5, 0.5, 0.0]}], [{"position": [0.6, 0.4, 0.0]}]],
    });
    let p = dir.join("t.track.json");
    std::fs::write(&p, t.to_string()).expect("write track");
    p
}

#[test]
fn no_output_replaces_an_input_by_any_spelling() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    std::fs::hard_link(dir.join("arm.gltf"), dir.join("hard.gltf")).expect("hard link");
    std::os::unix::fs::symlink("arm.gltf", dir.join("link.gltf")).expect("symlink");
    std::fs::copy(dir.join("buf.bin"), dir.join("buf.glb")).expect("copy");
    std::fs::write(
        dir.join("arm2.gltf"),
        arm("buf.glb", "tex.png", [-3.0, 3.0]),
    )
    .expect("write");
    let before = snapshot(&dir);
    let goal = "--goal=tip=1,1,0";
    let cases: &[(&[&str], &str)] = &[
        (
            &["solve", "arm.gltf", goal, "--out", "arm.gltf"],
            "the file the rig came from",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "./arm.gltf"],
            "the file the rig came from",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "../rig/arm.gltf"],
            "the file the rig came from",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "hard.gltf"],
            "the file the rig came from",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "link.gltf"],
            "the file the rig came from",
        ),
        (
            &["solve", "link.gltf", goal, "--out", "arm.gltf"],
            "the file the rig came from",
        ),
        (
            &[
                "solve",
                "arm.gltf",
                goal,
                "--out",
                "o.glb",
                "--pose-json",
                "arm.gltf",
            ],
            "the file the rig came from",
        ),
        (
            &[
                "solve",
                "arm.gltf",
                goal,
                "--out",
                "o.glb",
                "--pose-json",
                "buf.bin",
            ],
            "buffer 0",
        ),
        (
            &["solve", "arm2.gltf", goal, "--out", "buf.glb"],
            "buffer 0",
        ),
        (
            &[
                "solve",
                "arm.gltf",
                goal,
                "--out",
                "o.glb",
                "--pose-json",
                "tex.png",
            ],
            "image 0",
        ),
        (
            &[
                "solve",
                "arm.gltf",
                goal,
                "--out",
                "o.glb",
                "--pose-json",
                "o.glb",
            ],
            "same file",
        ),
        (
            &[
                "solve",
                "arm.gltf",
                goal,
                "--out",
                "o.glb",
                "--pose-json",
                "./o.glb",
            ],
            "same file",
        ),
    ];
    for (args, needle) in cases {
        let r = run(&dir, args);
        let also = if *needle == "same file" {
            "own name"
        } else {
            "never written over"
        };
        refused(&r, 1, &[needle, also], &format!("{args:?}"));
        assert_eq!(snapshot(&dir), before, "{args:?} changed a file");
        no_temporaries(&dir);
    }
}

#[test]
fn bench_and_track_never_write_over_their_inputs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let t = planar_targets(d, &["theta1", "theta2"], &["tip"], 2);
    planar_track(d);
    let before = snapshot(d);
    for (args, needle) in [
        (
            &["bench", "t.targets.json", "--out", "planar2.gltf"][..],
            "the chain",
        ),
        (
            &["bench", "t.targets.json", "--out", "t.targets.json"],
            "t.targets.json",
        ),
        (
            &["bench", "t.targets.json", "--out", "./t.targets.json"],
            "t.targets.json",
        ),
        (
            &[
                "track",
                "t.track.json",
                "--iterations",
                "4",
                "--out",
                "t.track.json",
            ],
            "t.track.json",
        ),
        (
            &[
                "track",
                "t.track.json",
                "--iterations",
                "4",
                "--out",
                "planar2.gltf",
            ],
            "the chain",
        ),
    ] {
        let r = run(d, args);
        refused(&r, 1, &[needle, "never written over"], &format!("{args:?}"));
        assert_eq!(snapshot(d), before, "{args:?} changed a file");
        no_temporaries(d);
    }
    // and they do write where they may
    let r = run(d, &["bench", "t.targets.json", "--out", "s.json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(d.join("s.json").is_file());
    let _ = t;
}

#[test]
fn outputs_that_are_not_regular_files_are_refused() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    mkfifo(&dir.join("fifo.glb"));
    mkfifo(&dir.join("fifo.json"));
    mkfifo(&dir.join("fifo.png"));
    std::fs::create_dir(dir.join("folder.glb")).expect("mkdir");
    std::os::unix::fs::symlink("nothing-here.glb", dir.join("dangling.glb")).expect("symlink");
    let goal = "--goal=tip=1,1,0";
    for (args, needle) in [
        (
            &["solve", "arm.gltf", goal, "--out", "fifo.glb"][..],
            "FIFO",
        ),
        (
            &[
                "solve",
                "arm.gltf",
                goal,
                "--out",
                "o.glb",
                "--pose-json",
                "fifo.json",
            ],
            "FIFO",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "folder.glb"],
            "directory",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "dangling.glb"],
            "symbolic link",
        ),
        (
            &["solve", "arm.gltf", goal, "--out", "no/such/folder/o.glb"],
            "does not exist",
        ),
    ] {
        let r = run(&dir, args);
        refused(&r, 1, &[needle], &format!("{args:?}"));
        assert!(is_fifo(&dir.join("fifo.glb")) && is_fifo(&dir.join("fifo.json")));
        assert!(dir.join("folder.glb").is_dir());
        assert!(
            !dir.join("o.glb").exists(),
            "{args:?}: nothing is written when one output is refused"
        );
        no_temporaries(&dir);
    }
    if is_root() {
        // a device node of our own (a copy of /dev/null: c 1 3), never the system's
        let dev = dir.join("null.glb");
        let c = std::ffi::CString::new(dev.as_os_str().as_encoded_bytes()).expect("path");
        // SAFETY: a valid C string; makedev(1, 3).
        let made = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) };
        if made == 0 {
            let r = run(&dir, &["solve", "arm.gltf", goal, "--out", "null.glb"]);
            refused(&r, 1, &["device"], "a device output");
            use std::os::unix::fs::FileTypeExt;
            let m = std::fs::symlink_metadata(&dev).expect("still there");
            assert!(
                m.file_type().is_char_device(),
                "the device node was replaced"
            );
        } else {
            eprintln!("skipped the device-node output: mknod failed (no CAP_MKNOD here)");
        }
    } else {
        eprintln!("skipped the device-node output: not root");
    }
}

#[test]
fn a_symlinked_output_replaces_its_target_and_keeps_the_link() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    std::fs::write(dir.join("real.json"), b"old").expect("write");
    std::os::unix::fs::symlink("real.json", dir.join("pose.json")).expect("symlink");
    let r = run(
        &dir,
        &[
            "solve",
            "arm.gltf",
            "--goal=tip=1,1,0",
            "--out",
            "o.glb",
            "--pose-json",
            "pose.json",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(std::fs::symlink_metadata(dir.join("pose.json"))
        .expect("link")
        .file_type()
        .is_symlink());
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("real.json")).expect("read")).expect("json");
    assert_eq!(v["format"], "ik-playground-pose/1");
    no_temporaries(&dir);
}

#[test]
fn inputs_that_are_not_regular_files_are_refused_at_once() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    let d = dir.as_path();
    mkfifo(&d.join("fifo.gltf"));
    mkfifo(&d.join("fifo.bin"));
    mkfifo(&d.join("fifo.png"));
    std::fs::create_dir(d.join("folder.gltf")).expect("mkdir");
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.bin")).expect("symlink");
    std::fs::write(
        d.join("fifo-buffer.gltf"),
        arm("fifo.bin", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    std::fs::write(
        d.join("zero-buffer.gltf"),
        arm("zero.bin", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    std::fs::write(
        d.join("fifo-image.gltf"),
        arm("buf.bin", "fifo.png", [-3.0, 3.0]),
    )
    .expect("w");
    // a sparse file one byte over the cap, refused before a byte is read
    let big = d.join("big.glb");
    std::fs::File::create(&big)
        .expect("create")
        .set_len(ik_playground::io::files::MAX_RIG_FILE + 1)
        .expect("sparse");
    let goal = "--goal=tip=1,1,0";
    let cases: &[(&[&str], &[&str])] = &[
        (&["info", "fifo.gltf"], &["fifo.gltf", "FIFO"]),
        (&["info", "/dev/zero"], &["/dev/zero", "device"]),
        (&["info", "folder.gltf"], &["folder.gltf", "directory"]),
        (&["info", "big.glb"], &["big.glb", "at most 512 MiB"]),
        (&["info", "fifo-buffer.gltf"], &["fifo.bin", "FIFO"]),
        (&["info", "zero-buffer.gltf"], &["zero.bin"]),
        (&["solve", "fifo.gltf", goal, "--out", "o.glb"], &["FIFO"]),
        (&["solve", "/dev/zero", goal, "--out", "o.glb"], &["device"]),
        (
            &["solve", "fifo-buffer.gltf", goal, "--out", "o.glb"],
            &["fifo.bin"],
        ),
        (&["bench", "/dev/zero"], &["/dev/zero", "device"]),
        (&["bench", "fifo.gltf"], &["FIFO"]),
        (&["track", "/dev/zero", "--iterations", "4"], &["device"]),
    ];
    for (args, needles) in cases {
        let r = run(d, args);
        refused(&r, 1, needles, &format!("{args:?}"));
        no_temporaries(d);
    }
    // an image that is a FIFO costs the material its texture, not the run
    let r = run(d, &["solve", "fifo-image.gltf", goal, "--out", "o.glb"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains("image 0"),
        "a warning names the image: {}",
        r.stderr
    );
}

#[test]
fn bench_chains_that_are_fifos_or_devices_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    planar_targets(d, &["theta1", "theta2"], &["tip"], 1);
    std::fs::remove_file(d.join("planar2.gltf")).expect("rm");
    mkfifo(&d.join("planar2.gltf"));
    let r = run(d, &["bench", "t.targets.json"]);
    refused(&r, 1, &["planar2.gltf", "FIFO"], "a FIFO chain");
    for chain in ["/dev/zero", "../../../../../dev/zero", "/etc/passwd"] {
        let t: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("t.targets.json")).expect("r"))
                .expect("json");
        let mut t = t;
        t["chain"] = json!(chain);
        std::fs::write(d.join("c.targets.json"), t.to_string()).expect("w");
        let r = run(d, &["bench", "c.targets.json"]);
        refused(&r, 1, &["chain", "outside"], chain);
    }
}

#[test]
fn nothing_outside_the_rig_folder_is_read_or_reaches_an_output() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    let d = dir.as_path();
    let secret = root.path().join("secret.bin");
    std::os::unix::fs::symlink(&secret, d.join("inside-link.bin")).expect("symlink");
    let outside = [
        "../secret.bin".to_string(),
        "../../../../../../etc/passwd".to_string(),
        "/etc/passwd".to_string(),
        secret.display().to_string(),
        format!("file://{}", secret.display()),
        "inside-link.bin".to_string(),
        "sub/../../secret.bin".to_string(),
    ];
    let goal = "--goal=tip=1,1,0";
    for (k, uri) in outside.iter().enumerate() {
        // as a buffer: the load fails, naming the reference
        let name = format!("b{k}.gltf");
        std::fs::write(d.join(&name), arm(uri, "tex.png", [-3.0, 3.0])).expect("w");
        let r = run(d, &["solve", &name, goal, "--out", "o.glb"]);
        refused(&r, 1, &["buffer 0", "outside"], uri);
        assert!(!d.join("o.glb").exists());
        let r = run(d, &["info", &name]);
        refused(&r, 1, &["buffer 0", "outside"], uri);
        // as an image: a warning, and the bytes never reach the output
        let name = format!("i{k}.gltf");
        std::fs::write(d.join(&name), arm("buf.bin", uri, [-3.0, 3.0])).expect("w");
        let out = format!("i{k}.glb");
        let r = run(d, &["solve", &name, goal, "--out", &out]);
        assert_eq!(r.code, 0, "{uri}: {}", r.stderr);
        assert!(r.stderr.contains("image 0"), "{uri}: {}", r.stderr);
        let bytes = std::fs::read(d.join(&out)).expect("written");
        assert!(
            !bytes.windows(SECRET.len()).any(|w| w == SECRET),
            "{uri}: the secret reached the output"
        );
        assert!(!String::from_utf8_lossy(&bytes).contains("root:"), "{uri}");
    }
    // the message says nothing of whether an outside file exists, or of its size
    std::fs::write(
        d.join("x1.gltf"),
        arm("../secret.bin", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    std::fs::write(
        d.join("x2.gltf"),
        arm("../no-such.bin", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    let a = run(d, &["info", "x1.gltf"]).stderr;
    let b = run(d, &["info", "x2.gltf"]).stderr;
    assert_eq!(
        a.replace("x1.gltf", "X").replace("secret.bin", "Y"),
        b.replace("x2.gltf", "X").replace("no-such.bin", "Y")
    );
    assert!(!a.contains("64"), "the size leaked: {a}");
    // --allow-dir opens the parent folder, and only on request
    std::fs::write(
        d.join("ok.gltf"),
        arm("../secret.bin", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    let r = run(d, &["info", "ok.gltf", "--allow-dir", ".."]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn numbers_out_of_range_are_usage_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    planar_targets(d, &["theta1", "theta2"], &["tip"], 2);
    planar_track(d);
    let g = "--goal=tip=0.5,0.5,0";
    let cases: &[&[&str]] = &[
        &[
            "bench",
            "t.targets.json",
            "--restarts",
            "--budget-ms",
            "1e308",
        ],
        &[
            "bench",
            "t.targets.json",
            "--restarts",
            "--budget-ms",
            "inf",
        ],
        &[
            "bench",
            "t.targets.json",
            "--restarts",
            "--budget-ms",
            "nan",
        ],
        &["bench", "t.targets.json", "--restarts", "--budget-ms=-5"],
        &["bench", "t.targets.json", "--restarts", "--budget-ms", "0"],
        &[
            "bench",
            "t.targets.json",
            "--restarts",
            "--budget-ms",
            "60001",
        ],
        &["bench", "t.targets.json", "--max-iterations", "0"],
        &["bench", "t.targets.json", "--cases", "0"],
        &[
            "solve",
            "planar2",
            g,
            "--out",
            "o.glb",
            "--restarts",
            "--budget-ms",
            "inf",
        ],
        &[
            "solve",
            "planar2",
            g,
            "--out",
            "o.glb",
            "--restarts",
            "--budget-ms",
            "1e308",
        ],
        &["solve", "planar2", "--goal=tip=nan,0,0", "--out", "o.glb"],
        &["track", "t.track.json", "--iterations", "0"],
        &[
            "track",
            "t.track.json",
            "--iterations",
            "4",
            "--tolerance",
            "0",
        ],
        &[
            "track",
            "t.track.json",
            "--iterations",
            "4",
            "--tolerance=-1e-6",
        ],
        &[
            "track",
            "t.track.json",
            "--iterations",
            "4",
            "--tolerance",
            "nan",
        ],
        #[cfg(feature = "gui")]
        &[
            "screenshot",
            "planar2",
            "--out",
            "x.png",
            "--lab",
            "residual",
        ],
        #[cfg(feature = "gui")]
        &["screenshot", "planar2", "--out", "x.png", "--size", "0x10"],
    ];
    for args in cases {
        let r = run(d, args);
        assert_eq!(r.code, 2, "{args:?}: exit {} ({})", r.code, r.stderr);
    }
    assert!(!d.join("o.glb").exists() && !d.join("x.png").exists());
    // a big but allowed budget is taken
    let r = run(
        d,
        &[
            "bench",
            "t.targets.json",
            "--restarts",
            "--budget-ms",
            "60000",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn huge_joint_limits_do_not_panic_with_restarts() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let text = arm(
        "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAA==",
        "data:image/png;base64,AA==",
        [-1e308, 1e308],
    );
    std::fs::write(d.join("huge.gltf"), text).expect("w");
    for solver in ["lm", "fabrik", "ccd", "dls", "jt", "pinv", "sdls"] {
        for goal in ["--goal=tip=1,1,0", "--goal=tip=40,0,0"] {
            let r = run(
                d,
                &[
                    "solve",
                    "huge.gltf",
                    goal,
                    "--solver",
                    solver,
                    "--restarts",
                    "--budget-ms",
                    "30",
                    "--out",
                    "o.glb",
                ],
            );
            assert!(
                r.code == 0,
                "{solver} {goal}: exit {} ({})",
                r.code,
                r.stderr
            );
        }
    }
}

#[test]
fn duplicate_names_in_bench_files_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    planar_targets(d, &["theta1", "theta1"], &["tip"], 1);
    let r = run(d, &["bench", "t.targets.json"]);
    refused(
        &r,
        1,
        &["t.targets.json", "'theta1' appears twice"],
        "duplicate dofs",
    );
    planar_targets(d, &["theta1", "theta2"], &["tip", "tip"], 1);
    let r = run(d, &["bench", "t.targets.json"]);
    refused(&r, 1, &["'tip' appears twice"], "duplicate effectors");
    let track = planar_track(d);
    let mut t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&track).expect("r")).expect("json");
    t["dofs"] = json!(["theta2", "theta2"]);
    std::fs::write(&track, t.to_string()).expect("w");
    let r = run(d, &["track", "t.track.json", "--iterations", "4"]);
    refused(&r, 1, &["'theta2' appears twice"], "duplicate track dofs");
}

#[test]
fn empty_runs_and_odd_names_are_reported_plainly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    planar_targets(d, &["theta1", "theta2"], &["tip"], 0);
    let r = run(d, &["bench", "t.targets.json", "--out", "s.json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(!r.stdout.contains("NaN"), "{}", r.stdout);
    // a 255-byte output name (the longest a file system takes) is written
    let long = format!("{}.json", "n".repeat(250));
    let r = run(d, &["bench", "t.targets.json", "--out", &long]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(d.join(&long).is_file());
    no_temporaries(d);
    // a message names the file once
    let r = run(d, &["bench", "t.targets.json", "--out", "missing/s.json"]);
    refused(&r, 1, &["missing/s.json"], "no such folder");
    assert_eq!(
        r.stderr.matches("missing/s.json").count(),
        1,
        "{}",
        r.stderr
    );
}

#[test]
fn built_in_rigs_work_wherever_a_rig_is_taken() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let r = run(d, &["info", "humanoid"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("hand_l"));
    let r = run(d, &["info", "arm7", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("json");
    assert!(v["joint_count"].as_u64().is_some_and(|n| n > 3));
    let r = run(
        d,
        &["solve", "planar2", "--goal=tip=0.5,0.5,0", "--out", "p.glb"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn a_failed_write_leaves_every_output_as_it_was() {
    use std::os::unix::process::CommandExt;
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    std::fs::write(dir.join("o.glb"), b"old rig").expect("w");
    std::fs::write(dir.join("p.json"), b"old pose").expect("w");
    // a file-size limit below the posed rig's size: its write fails as on a full disk
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ik-playground"));
    cmd.args([
        "solve",
        "arm.gltf",
        "--goal=tip=1,1,0",
        "--out",
        "o.glb",
        "--pose-json",
        "p.json",
    ])
    .current_dir(&dir)
    .stdin(Stdio::null());
    // SAFETY: only async-signal-safe calls between fork and exec.
    let out = unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: 64,
                rlim_max: 64,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            Ok(())
        })
    }
    .output()
    .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(dir.join("o.glb")).expect("r"), b"old rig");
    assert_eq!(std::fs::read(dir.join("p.json")).expect("r"), b"old pose");
    no_temporaries(&dir);
}

/// `screenshot` by the same rules (it needs a graphics adapter; a software one is fine).
#[cfg(feature = "gui")]
#[test]
fn screenshots_follow_the_same_rules() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    let d = dir.as_path();
    mkfifo(&d.join("fifo.png"));
    mkfifo(&d.join("fifo.bin"));
    std::fs::write(
        d.join("fifo-buffer.gltf"),
        arm("fifo.bin", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    let before = snapshot(d);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["screenshot", "arm.gltf", "--out", "arm.gltf"],
            &["the file the rig came from"],
        ),
        (
            &["screenshot", "arm.gltf", "--out", "tex.png"],
            &["image 0", "never written over"],
        ),
        (&["screenshot", "arm.gltf", "--out", "fifo.png"], &["FIFO"]),
        (&["screenshot", "/dev/zero", "--out", "x.png"], &["device"]),
        (
            &["screenshot", "fifo-buffer.gltf", "--out", "x.png"],
            &["fifo.bin"],
        ),
        (
            &["screenshot", "arm.gltf", "--window", "--out", "arm.gltf"],
            &["the file the rig came from"],
        ),
    ];
    for (args, needles) in cases {
        let r = run_in(d, args, WINDOW_LIMIT);
        refused(&r, 1, needles, &format!("{args:?}"));
        assert_eq!(snapshot(d), before, "{args:?} changed a file");
        no_temporaries(d);
    }
}

#[cfg(feature = "gui")]
#[test]
fn jpeg_outputs_are_jpeg_and_the_window_never_overflows_its_plots() {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = dir.path();
    let r = run_in(
        d,
        &["screenshot", "planar2", "--out", "x.jpg", "--size", "64x48"],
        WINDOW_LIMIT,
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let bytes = std::fs::read(d.join("x.jpg")).expect("written");
    assert_eq!(&bytes[..2], &[0xFF, 0xD8], "JPEG bytes");
    let r = run_in(d, &["screenshot", "planar2", "--out", "x.bmp"], LIMIT);
    refused(&r, 1, &["x.bmp", ".png"], "an unknown image format");
    for lab in ["residual", "race"] {
        let r = run_in(
            d,
            &[
                "screenshot",
                "planar2",
                "--window",
                "--size",
                "800x600",
                "--goal",
                "tip=1e155,0,0",
                "--lab",
                lab,
                "--out",
                "w.png",
            ],
            WINDOW_LIMIT,
        );
        assert_eq!(r.code, 0, "{lab}: {}", r.stderr);
    }
}

/// References are taken apart one way by every reader: escapes that are not UTF-8 are refused
/// (never read as another file), `DATA:` is a data URI in any case, a non-ASCII name is a name,
/// and a URI with another scheme is never read (a buffer so referenced fails the load).
#[test]
fn every_reader_takes_references_apart_alike() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    let d = dir.as_path();
    let lossy = "tex\u{FFFD}.png";
    std::fs::write(d.join(lossy), b"LOSSY-DECODED-NEIGHBOUR").expect("w");
    std::fs::write(
        d.join("pct.gltf"),
        arm("buf.bin", "tex%FF.png", [-3.0, 3.0]),
    )
    .expect("w");
    let r = run(
        d,
        &["solve", "pct.gltf", "--goal=tip=1,1,0", "--out", "o.glb"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("image 0"), "{}", r.stderr);
    let out = std::fs::read(d.join("o.glb")).expect("written");
    assert!(
        !out.windows(9).any(|w| w == b"NEIGHBOUR"),
        "another file was embedded"
    );
    // a non-ASCII image name, and a data URI in upper case with a non-ASCII header
    std::fs::write(d.join("日本.png"), png_bytes()).expect("w");
    std::fs::write(d.join("jp.gltf"), arm("buf.bin", "日本.png", [-3.0, 3.0])).expect("w");
    let r = run(d, &["info", "jp.gltf"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = run(
        d,
        &["solve", "jp.gltf", "--goal=tip=1,1,0", "--out", "jp.glb"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::write(
        d.join("upper.gltf"),
        arm(
            "DATA:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAA==",
            "DATA:image/png;base64,AAAA",
            [-3.0, 3.0],
        ),
    )
    .expect("w");
    let r = run(d, &["info", "upper.gltf"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::write(
        d.join("odd.gltf"),
        arm("data:é123456,AAAA", "tex.png", [-3.0, 3.0]),
    )
    .expect("w");
    let r = run(d, &["info", "odd.gltf"]);
    refused(&r, 1, &["buffer 0"], "a data URI with an odd header");
    assert!(
        !r.stderr.contains("panic") && !r.stderr.contains("internal"),
        "{}",
        r.stderr
    );
    for uri in [
        "http://example.com/buf.bin",
        "C:/assets/buf.bin",
        "ftp://x/y",
    ] {
        std::fs::write(d.join("web.gltf"), arm(uri, "tex.png", [-3.0, 3.0])).expect("w");
        let r = run(
            d,
            &["solve", "web.gltf", "--goal=tip=1,1,0", "--out", "w.glb"],
        );
        refused(&r, 1, &["buffer 0"], uri);
        assert!(!d.join("w.glb").exists(), "{uri}");
    }
}

/// Caps hold across a file's references, not just per file: four buffers on one big file, five
/// images on one big image file, each within its own cap, stay within the run's memory.
#[test]
fn the_caps_hold_across_a_files_references() {
    let root = tempfile::tempdir().expect("temp dir");
    let d = root.path();
    std::fs::File::create(d.join("big.bin"))
        .expect("create")
        .set_len(300 << 20)
        .expect("sparse");
    let pin = json!({"joint": "revolute", "axis": [0, 0, 1]});
    let nodes = json!([
        {"name": "base", "children": [1], "extras": {"ik": pin}},
        {"name": "tip", "translation": [1, 0, 0]}
    ]);
    let four = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "buffers": vec![json!({"uri": "big.bin", "byteLength": 300u64 << 20}); 4],
    });
    std::fs::write(d.join("four.gltf"), four.to_string()).expect("w");
    let r = run(d, &["info", "four.gltf"]);
    refused(&r, 1, &["together"], "four big buffers");
    std::fs::File::create(d.join("big.png"))
        .expect("create")
        .set_len(250 << 20)
        .expect("sparse");
    let five = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "images": vec![json!({"uri": "big.png"}); 5],
    });
    std::fs::write(d.join("five.gltf"), five.to_string()).expect("w");
    let r = run(
        d,
        &["solve", "five.gltf", "--goal=tip=0,1,0", "--out", "o.glb"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("together"), "{}", r.stderr);
    // a node name longer than any column
    let long = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "n".repeat(70_000)}],
    });
    std::fs::write(d.join("long.gltf"), long.to_string()).expect("w");
    let r = run(d, &["info", "long.gltf"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

/// Interrupted (SIGINT, SIGTERM) at any moment, a command leaves its output whole (old or new)
/// and no temporary file behind.
#[test]
fn an_interrupted_write_leaves_no_temporary() {
    let root = tempfile::tempdir().expect("temp dir");
    let d = root.path();
    std::fs::File::create(d.join("big.bin"))
        .expect("create")
        .set_len(200 << 20)
        .expect("sparse");
    let pin = json!({"joint": "revolute", "axis": [0, 0, 1]});
    let doc = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "base", "children": [1], "extras": {"ik": pin}},
            {"name": "tip", "translation": [1, 0, 0]}
        ],
        "buffers": [{"uri": "big.bin", "byteLength": 200u64 << 20}],
    });
    std::fs::write(d.join("big.gltf"), doc.to_string()).expect("w");
    std::fs::write(d.join("o.glb"), b"old").expect("w");
    for (k, signal) in [
        (1, libc::SIGINT),
        (2, libc::SIGTERM),
        (3, libc::SIGINT),
        (4, libc::SIGTERM),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ik-playground"))
            .args(["solve", "big.gltf", "--goal=tip=0,1,0", "--out", "o.glb"])
            .current_dir(d)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("runs");
        std::thread::sleep(Duration::from_millis(150 * k));
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        let _ = child.wait();
        no_temporaries(d);
        let now = std::fs::read(d.join("o.glb")).expect("there");
        assert!(
            now == b"old" || now.starts_with(b"glTF"),
            "a partial output"
        );
    }
}

#[test]
fn names_and_paths_that_cannot_be_taken_are_said_plainly() {
    let root = tempfile::tempdir().expect("temp dir");
    let dir = rig_folder(root.path());
    let d = dir.as_path();
    // an output that names a folder is refused before any work
    let r = run(
        d,
        &["solve", "arm.gltf", "--goal=tip=1,1,0", "--out", "new.glb/"],
    );
    refused(&r, 1, &["new.glb/", "folder"], "a trailing slash");
    // a mistyped subcommand is a usage error
    let r = run(d, &["bogus"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("bogus"), "{}", r.stderr);
    // a name with control characters is escaped in messages
    planar_targets(d, &["theta1", "theta2"], &["tip"], 1);
    let mut t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("t.targets.json")).expect("r")).expect("j");
    t["effectors"] = json!(["\u{1b}[2Jtip"]);
    std::fs::write(d.join("t.targets.json"), t.to_string()).expect("w");
    let r = run(d, &["bench", "t.targets.json"]);
    refused(&r, 1, &["not in the chain"], "an escape in a name");
    assert!(!r.stderr.contains('\u{1b}'), "{:?}", r.stderr);
    // a chain given as a file: URI is followed when its folder is allowed
    let lib = root.path().join("lib");
    std::fs::create_dir(&lib).expect("mkdir");
    std::fs::write(
        lib.join("p.gltf"),
        builtin::generate_gltf("planar2").expect("gen"),
    )
    .expect("w");
    t["effectors"] = json!(["tip"]);
    t["chain"] = json!(format!("file://{}", lib.join("p.gltf").display()));
    std::fs::write(d.join("f.targets.json"), t.to_string()).expect("w");
    let r = run(d, &["bench", "f.targets.json"]);
    refused(&r, 1, &["chain", "outside"], "a file: chain, not allowed");
    let lib_s = lib.display().to_string();
    let r = run(d, &["bench", "f.targets.json", "--allow-dir", &lib_s]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[cfg(feature = "gui")]
#[test]
fn a_window_larger_than_the_gpu_takes_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let r = run_in(
        dir.path(),
        &[
            "screenshot",
            "planar2",
            "--window",
            "--size",
            "8193x600",
            "--out",
            "w.png",
        ],
        WINDOW_LIMIT,
    );
    refused(&r, 1, &["8192"], "a window wider than 8192");
}
