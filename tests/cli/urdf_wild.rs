//! URDF robots from the wild through the CLI: the whole example-robot-data set judged by
//! Pinocchio (every robot opens with Pinocchio's DOF count, or is refused with one line where
//! Pinocchio refuses it too), the oddities of real robot collections that ROS reads, XML nested
//! past the bound, package paths that try to leave their package, and the memory a command
//! takes on the largest meshes below the caps (measured from outside the process).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use ik_playground::io::load_rig;
use serde_json::{json, Value};

use crate::common::{bin, run, secret_stl, text};
use crate::urdf::{judge, judge_available};

/// The robots folder of the installed example-robot-data (`pip install example-robot-data`),
/// if any.
fn example_robot_data() -> Option<PathBuf> {
    let o = Command::new("python3")
        .args(["-m", "pip", "show", "example-robot-data"])
        .stderr(Stdio::null())
        .output()
        .ok()?;
    let location = text(&o.stdout).lines().find_map(|l| {
        l.strip_prefix("Location: ")
            .map(str::trim)
            .map(PathBuf::from)
    })?;
    let robots = location.join("cmeel.prefix/share/example-robot-data/robots");
    robots.is_dir().then_some(robots)
}

/// Every `.urdf` file under `dir`, sorted.
fn urdfs_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "urdf") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Every URDF of example-robot-data 6.0.0 (the whole set, installed from PyPI) opens with
/// Pinocchio's DOF count (mimic followers coupled), or is refused in one line where Pinocchio
/// refuses it too.
#[test]
fn every_example_robot_data_urdf_opens_as_pinocchio_opens_it() {
    if !judge_available() {
        return;
    }
    let Some(robots) = example_robot_data() else {
        assert!(
            std::env::var_os("IK_REQUIRE_JUDGES").is_none(),
            "IK_REQUIRE_JUDGES is set but example-robot-data is not installed: \
             python3 -m pip install example-robot-data==6.0.0"
        );
        eprintln!("skipped: example-robot-data is not installed (pip install example-robot-data)");
        return;
    };
    let files = urdfs_under(&robots);
    assert!(
        files.len() >= 60,
        "{} URDFs under {}",
        files.len(),
        robots.display()
    );
    let answers = judge(&Value::Array(
        files
            .iter()
            .map(|f| json!({"urdf": f, "op": "open"}))
            .collect(),
    ));
    let answers = answers.as_array().expect("one answer per file");
    let mut opened = 0;
    for (f, a) in files.iter().zip(answers) {
        let rel = f.strip_prefix(&robots).unwrap_or(f).display().to_string();
        match (load_rig(f), a["nv"].as_u64()) {
            (Ok(rf), Some(nv)) => {
                assert_eq!(rf.rig.dof_count() as u64, nv, "{rel}: DOFs");
                opened += 1;
            }
            (Err(e), None) => {
                let e = e.to_string();
                assert!(!e.contains('\n'), "{rel}: {e}");
                assert!(e.starts_with(&f.display().to_string()), "{rel}: {e}");
            }
            (Ok(rf), None) => panic!(
                "{rel}: Pinocchio refuses it ({}), we open it with {} DOFs",
                a["refused"],
                rf.rig.dof_count()
            ),
            (Err(e), Some(nv)) => {
                panic!("{rel}: Pinocchio opens it with {nv} DOFs, we refuse: {e}")
            }
        }
    }
    assert!(opened >= 60, "{opened} opened");
}

/// A revolute joint `j` from link `a` to link `b` with `body` inside, and `links` beside.
fn robot(prefix: &str, links: &str, body: &str) -> String {
    format!(
        "{prefix}<robot name=\"r\">{links}<link name=\"a\"/><link name=\"b\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>{body}</joint></robot>"
    )
}

const LIMIT: &str = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;
const AXIS: &str = r#"<axis xyz="0 0 1"/>"#;

/// What real robot collections hold and ROS reads: each opens here with Pinocchio's DOF count,
/// what was dropped or read leniently said in a warning (and nothing said when nothing was).
#[test]
fn what_ros_reads_opens_with_a_warning() {
    let dir = tempfile::tempdir().expect("tempdir");
    let link_c = |inner: &str| {
        format!(
            "<link name=\"c\">{inner}</link><joint name=\"k\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/></joint>"
        )
    };
    let cases: Vec<(&str, String, Option<&str>)> = vec![
        ("plain", robot("", "", &format!("{AXIS}{LIMIT}")), None),
        (
            "empty-texture",
            robot(
                "",
                &format!(
                    "<material name=\"m\"><texture/></material>{}",
                    link_c("<visual><geometry><sphere radius=\"0.1\"/></geometry><material name=\"m\"/></visual>")
                ),
                &format!("{AXIS}{LIMIT}"),
            ),
            // a texture names no image: nothing is lost, nothing to say
            None,
        ),
        (
            "lower-above-upper",
            robot(
                "",
                "",
                &format!(r#"{AXIS}<limit lower="1" upper="-1" effort="1" velocity="1"/>"#),
            ),
            Some("lower"),
        ),
        (
            "blank-before-declaration",
            robot("\n\n  \n<?xml version=\"1.0\"?>\n", "", &format!("{AXIS}{LIMIT}")),
            None,
        ),
        (
            "plane",
            robot(
                "",
                &link_c("<visual><geometry><plane normal=\"0 0 1\"/></geometry></visual>"),
                &format!("{AXIS}{LIMIT}"),
            ),
            Some("plane"),
        ),
        (
            "two-axes",
            robot("", "", &format!(r#"{AXIS}<axis xyz="1 0 0"/>{LIMIT}"#)),
            Some("axis"),
        ),
        (
            "four-component-box",
            robot(
                "",
                &link_c("<visual><geometry><box size=\"1 2 3 4\"/></geometry></visual>"),
                &format!("{AXIS}{LIMIT}"),
            ),
            Some("4 numbers where 3 are expected"),
        ),
        (
            "four-component-inertial",
            robot(
                "",
                &link_c("<inertial><origin xyz=\"0 0 0 0\"/><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>"),
                &format!("{AXIS}{LIMIT}"),
            ),
            Some("inertial"),
        ),
    ];
    let mut requests = Vec::new();
    let mut paths = Vec::new();
    for (name, body, _) in &cases {
        let p = dir.path().join(format!("{name}.urdf"));
        std::fs::write(&p, body).expect("writes");
        requests.push(json!({"urdf": p, "op": "open"}));
        paths.push(p);
    }
    let judged = judge_available().then(|| judge(&Value::Array(requests)));
    for (k, ((name, _, warning), p)) in cases.iter().zip(&paths).enumerate() {
        let o = run(&["info", p.to_str().expect("utf-8"), "--json"]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", text(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
        assert_eq!(v["dof_count"], 1, "{name}: {v}");
        if let Some(j) = &judged {
            assert_eq!(j[k]["nv"], 1, "{name}: Pinocchio: {}", j[k]);
        }
        let warnings: Vec<&str> = v["warnings"]
            .as_array()
            .expect("warnings")
            .iter()
            .filter_map(Value::as_str)
            .collect();
        match warning {
            Some(w) => assert!(
                warnings.iter().any(|x| x.contains(w) && x.contains("line")),
                "{name}: {warnings:?}"
            ),
            None => assert!(warnings.is_empty(), "{name}: {warnings:?}"),
        }
    }
}

/// `n` nested `<x>` elements inside a link.
fn deep_urdf(n: usize) -> String {
    format!(
        "<robot name=\"r\"><link name=\"a\">{}{}</link></robot>",
        "<x>".repeat(n),
        "</x>".repeat(n)
    )
}

/// A URDF nested past the bound: exit 1 and one line naming the file, at sizes that overflow a
/// recursive reader's stack; every subcommand that reads it says the same.
#[test]
fn deep_urdfs_exit_1_with_one_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    for n in [20_000, 100_000] {
        let p = dir.path().join(format!("deep{n}.urdf"));
        std::fs::write(&p, deep_urdf(n)).expect("writes");
        let s = p.to_str().expect("utf-8");
        let out = dir.path().join("o.glb");
        for args in [
            vec!["info", s],
            vec!["export", s, "--out", out.to_str().expect("utf-8")],
        ] {
            let o = run(&args);
            assert_eq!(o.status.code(), Some(1), "{args:?}: {}", text(&o.stderr));
            let e = text(&o.stderr);
            assert_eq!(e.trim_end().lines().count(), 1, "{e}");
            assert!(
                e.contains(s) && e.contains("nested more than 256 deep"),
                "{e}"
            );
            assert!(!out.exists());
        }
    }
}

/// The bytes of a little-endian f32 123.5, a coordinate only the secret mesh has.
const SECRET: [u8; 4] = 123.5f32.to_le_bytes();

/// `export` of a robot whose mesh URI tries to leave its package: exit 0, a warning naming the
/// link and the URI, and none of the secret mesh's geometry in the output; the same mesh inside
/// the package is exported (so the check can fail).
#[test]
fn export_never_carries_geometry_from_outside_the_package() {
    let dir = tempfile::tempdir().expect("tempdir");
    let top = dir.path().join("tmp");
    let pkg = top.join("pkg");
    std::fs::create_dir_all(pkg.join("urdf")).expect("dirs");
    std::fs::write(
        pkg.join("package.xml"),
        "<package><name>pkg</name></package>",
    )
    .expect("w");
    std::fs::write(top.join("secret.stl"), secret_stl()).expect("writes");
    std::fs::write(pkg.join("inside.stl"), secret_stl()).expect("writes");
    let write = |uri: &str| {
        let p = pkg.join("urdf/r.urdf");
        std::fs::write(
            &p,
            format!(
                r#"<robot name="r"><link name="a"><visual><geometry><mesh filename="{uri}"/></geometry></visual></link></robot>"#
            ),
        )
        .expect("writes");
        p
    };
    let out = dir.path().join("out.glb");
    let export = |p: &Path| {
        let _ = std::fs::remove_file(&out);
        let o = bin()
            .args(["export", p.to_str().expect("utf-8"), "--out"])
            .arg(&out)
            .env_remove("ROS_PACKAGE_PATH")
            .output()
            .expect("runs");
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        (text(&o.stderr), std::fs::read(&out).expect("written"))
    };
    let (_, glb) = export(&write("package://pkg/inside.stl"));
    assert!(
        glb.windows(4).any(|w| w == SECRET),
        "the mesh inside is exported"
    );
    for uri in [
        "package://pkg/../secret.stl",
        "package://tmp/secret.stl",
        &format!("package://pkg/{}", top.join("secret.stl").display()),
    ] {
        let (said, glb) = export(&write(uri));
        assert!(
            !glb.windows(4).any(|w| w == SECRET),
            "{uri}: the secret is in the output"
        );
        assert!(
            said.lines()
                .any(|l| l.contains("link 'a'") && l.contains(uri)),
            "{uri}: {said}"
        );
    }
}

/// The peak resident memory of a run of the binary with `args`, in MiB, and its exit code.
/// A small Python process starts it and reads its rusage: a child spawned straight from this
/// test process would carry this process's own high-water mark across its exec (the sweep of
/// the example robots makes that hundreds of MiB).
fn peak_mib(args: &[&str]) -> (Option<i32>, f64) {
    let script = "import resource, subprocess, sys\n\
                  r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n\
                  print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n";
    let o = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_ik-playground"))
        .args(args)
        .output()
        .expect("python3 runs (it measures the run)");
    let said = text(&o.stdout);
    let mut words = said.split_whitespace();
    let code = words.next().and_then(|w| w.parse().ok());
    let kib: f64 = words
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no measurement: {said} {}", text(&o.stderr)));
    (code, kib / 1024.0)
}

/// Meshes at and past the triangle caps, in the shapes that cost the most memory per byte (one
/// face of a million corners, a million faces on three shared vertices): `export` takes under
/// 1 GiB on the largest robot below the caps, and far less where the mesh is refused.
#[test]
fn memory_stays_under_1_gib_below_the_caps() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let faces = |n: usize| {
        let mut s = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
        s.push_str(&"f 1 2 3\n".repeat(n));
        s
    };
    std::fs::write(d.join("m1.obj"), faces(999_000)).expect("writes");
    std::fs::write(d.join("m2.obj"), faces(999_000)).expect("writes");
    std::fs::write(d.join("over.obj"), faces(1_000_001)).expect("writes");
    let mut fan = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    fan.push_str(&" 1 2 3".repeat(1_000_000));
    fan.push('\n');
    std::fs::write(d.join("fan.obj"), fan).expect("writes");
    let robot = |name: &str, a: &str, b: &str| {
        let p = d.join(name);
        std::fs::write(
            &p,
            format!(
                r#"<robot name="r"><link name="a"><visual><geometry><mesh filename="{a}"/></geometry></visual></link>
<link name="b"><visual><geometry><mesh filename="{b}"/></geometry></visual></link>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#
            ),
        )
        .expect("writes");
        p.display().to_string()
    };
    let at_cap = robot("cap.urdf", "m1.obj", "m2.obj");
    let over = robot("over.urdf", "over.obj", "fan.obj");
    let out = d.join("o.glb").display().to_string();
    let (code, mib) = peak_mib(&["export", &at_cap, "--out", &out]);
    assert_eq!(code, Some(0));
    assert!(mib < 1024.0, "export at the caps took {mib:.0} MiB");
    assert!(std::fs::metadata(&out).expect("written").len() > 10_000_000);
    let (code, mib) = peak_mib(&["export", &over, "--out", &out]);
    assert_eq!(code, Some(0));
    assert!(mib < 256.0, "export of refused meshes took {mib:.0} MiB");
    let o = run(&["info", &over, "--json"]);
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["urdf"]["meshes_found"], 0, "{}", v["warnings"]);
}
