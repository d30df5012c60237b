//! URDF robots from the wild, made in temporary folders: package paths that try to leave their
//! package, XML nested deep enough to overflow a recursive reader, inputs whose cost could grow
//! faster than their size, mesh data that makes a mesh reader panic, and the tolerated oddities
//! of real robot collections.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ik_playground::io::urdf;
use ik_playground::io::{load_rig, load_rig_allowing};

use super::common::{scratch, secret_stl};

/// A one-link robot whose link 'a' draws the mesh `uri`.
fn robot(dir: &Path, file: &str, uri: &str) -> PathBuf {
    let p = dir.join(file);
    std::fs::write(
        &p,
        format!(
            r#"<robot name="r"><link name="a"><visual><geometry><mesh filename="{uri}"/></geometry></visual></link>
<link name="b"/><joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>"#
        ),
    )
    .expect("writes");
    p
}

/// Whether any loaded input is the secret mesh.
fn read_secret(inputs: &[ik_playground::io::files::FileRef]) -> bool {
    inputs.iter().any(|i| i.path.ends_with("secret.stl"))
}

/// `package://NAME/…` never takes an ancestor that is merely named NAME, and a resolved path
/// never leaves its package: not by `..`, an absolute path or a symbolic link. A refused mesh
/// is a warning naming the link and the URI; the robot loads without it.
#[test]
fn package_paths_stay_inside_their_package() {
    use std::os::unix::fs::symlink;
    let top = scratch("urdf-wild-packages");
    // an ancestor named like the package it asks for (`tmp`, `home`, `work`)
    for name in ["tmp", "home", "work"] {
        let anc = top.join(name);
        std::fs::create_dir_all(anc.join("robots/r")).expect("dirs");
        std::fs::write(anc.join("secret.stl"), secret_stl()).expect("writes");
        let uri = format!("package://{name}/secret.stl");
        let p = robot(&anc.join("robots/r"), "r.urdf", &uri);
        let rf = load_rig(&p).expect("the robot loads");
        assert!(!read_secret(&rf.inputs), "{uri}: {:?}", rf.inputs);
        let w = rf.warnings.join("\n");
        assert!(
            w.contains("link 'a'") && w.contains(&uri) && w.contains("not found"),
            "{uri}: {w}"
        );
        // the same folder given as a search root is the user's choice: it is the package
        let rf = load_rig_allowing(&p, std::slice::from_ref(&top)).expect("loads");
        assert!(read_secret(&rf.inputs), "{uri} with --package-path");
    }
    // a real package (its package.xml names it) and a secret beside it
    let ws = top.join("ws");
    let pkg = ws.join("src/my_robot");
    std::fs::create_dir_all(pkg.join("urdf")).expect("dirs");
    std::fs::create_dir_all(pkg.join("meshes")).expect("dirs");
    std::fs::write(
        pkg.join("package.xml"),
        "<?xml version=\"1.0\"?>\n<package format=\"3\"><name>my_robot</name></package>",
    )
    .expect("writes");
    std::fs::write(pkg.join("meshes/ok.stl"), secret_stl()).expect("writes");
    std::fs::write(ws.join("secret.stl"), secret_stl()).expect("writes");
    symlink(ws.join("secret.stl"), pkg.join("meshes/out.stl")).expect("symlink");
    symlink(pkg.join("meshes/ok.stl"), pkg.join("meshes/in.stl")).expect("symlink");
    symlink(&ws, pkg.join("meshes/up")).expect("symlink");
    let abs = ws.join("secret.stl").display().to_string();
    let urdf_dir = pkg.join("urdf");
    let ok = robot(&urdf_dir, "ok.urdf", "package://my_robot/meshes/ok.stl");
    let rf = load_rig(&ok).expect("loads");
    assert!(
        rf.inputs.iter().any(|i| i.path.ends_with("ok.stl")),
        "{:?}",
        rf.warnings
    );
    let inside = robot(&urdf_dir, "in.urdf", "package://my_robot/meshes/in.stl");
    let rf = load_rig(&inside).expect("loads");
    assert!(
        !rf.warnings.iter().any(|w| w.contains("not drawn")),
        "a link that stays inside: {:?}",
        rf.warnings
    );
    for uri in [
        "package://my_robot/../../secret.stl".to_string(),
        "package://my_robot/meshes/../../../secret.stl".to_string(),
        format!("package://my_robot/{abs}"),
        format!("package://my_robot/../../../../../../../..{abs}"),
        "package://my_robot/meshes/out.stl".to_string(),
        "package://my_robot/meshes/up/secret.stl".to_string(),
    ] {
        let p = robot(&urdf_dir, "escape.urdf", &uri);
        for allowed in [vec![], vec![ws.join("src")]] {
            let rf = load_rig_allowing(&p, &allowed).expect("the robot loads");
            assert!(!read_secret(&rf.inputs), "{uri}: read {:?}", rf.inputs);
            let w = rf.warnings.join("\n");
            assert!(
                w.contains("link 'a'")
                    && w.contains(&uri.escape_debug().to_string())
                    && (w.contains("outside the package") || w.contains("cannot read")),
                "{uri}: {w}"
            );
        }
    }
}

/// `n` nested elements named `tag`.
fn nested(tag: &str, n: usize) -> String {
    let mut s = String::with_capacity(n * (2 * tag.len() + 5));
    for _ in 0..n {
        s.push('<');
        s.push_str(tag);
        s.push('>');
    }
    for _ in 0..n {
        s.push_str("</");
        s.push_str(tag);
        s.push('>');
    }
    s
}

/// XML nested past the bound is refused (a URDF) or skipped with a warning (an SRDF, a
/// `package.xml`, a COLLADA mesh), at sizes that overflow a recursive reader's stack; never a
/// crash. The CLI side (exit 1, one line) is in `tests/cli/urdf.rs`.
#[test]
fn deep_xml_is_refused_or_skipped() {
    let dir = scratch("urdf-wild-deep");
    for n in [20_000, 100_000] {
        let p = dir.join(format!("deep{n}.urdf"));
        std::fs::write(
            &p,
            format!(
                "<robot name=\"r\"><link name=\"a\">{}</link></robot>",
                nested("x", n)
            ),
        )
        .expect("writes");
        let e = load_rig(&p).expect_err("too deep").to_string();
        assert!(
            e.contains("nested more than 256 deep") && !e.contains('\n'),
            "{e}"
        );
        assert!(e.starts_with(&p.display().to_string()), "{e}");

        // an SRDF beside the robot: no goals from it, the robot loads
        let d = dir.join(format!("srdf{n}"));
        std::fs::create_dir_all(&d).expect("dir");
        let p = robot(&d, "r.urdf", "m.stl");
        std::fs::write(
            d.join("r.srdf"),
            format!("<robot name=\"r\">{}</robot>", nested("group", n)),
        )
        .expect("writes");
        let rf = load_rig(&p).expect("the robot loads");
        assert!(
            rf.warnings
                .iter()
                .any(|w| w.contains("SRDF") && w.contains("nested")),
            "{:?}",
            rf.warnings
        );

        // a package.xml: no package
        let d = dir.join(format!("pkg{n}"));
        std::fs::create_dir_all(d.join("urdf")).expect("dir");
        std::fs::write(
            d.join("package.xml"),
            format!(
                "<package><name>deep</name>{}</package>",
                nested("depend", n)
            ),
        )
        .expect("writes");
        std::fs::write(d.join("m.stl"), secret_stl()).expect("writes");
        let p = robot(&d.join("urdf"), "r.urdf", "package://deep/m.stl");
        let rf = load_rig(&p).expect("the robot loads");
        assert!(
            rf.warnings
                .iter()
                .any(|w| w.contains("package 'deep' not found")),
            "{:?}",
            rf.warnings
        );

        // a COLLADA mesh: skipped with a warning naming the link and the file
        let d = dir.join(format!("dae{n}"));
        std::fs::create_dir_all(&d).expect("dir");
        std::fs::write(
            d.join("m.dae"),
            format!(
                "<?xml version=\"1.0\"?><COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">{}</COLLADA>",
                nested("node", n)
            ),
        )
        .expect("writes");
        let p = robot(&d, "r.urdf", "m.dae");
        let rf = load_rig(&p).expect("the robot loads");
        assert!(
            rf.warnings
                .iter()
                .any(|w| w.contains("link 'a'") && w.contains("m.dae") && w.contains("nested")),
            "{:?}",
            rf.warnings
        );
    }
}

/// A chain of `n` revolute joints; with `mimic`, each after the first mimics the one before it.
fn chain(n: usize, mimic: bool) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"chain\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        s.push_str(&format!("<link name=\"l{i}\"/>\n"));
        let m = if mimic && i > 1 {
            format!(
                "<mimic joint=\"j{}\" multiplier=\"1.0001\" offset=\"0.0001\"/>",
                i - 1
            )
        } else {
            String::new()
        };
        s.push_str(&format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.01\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>{m}</joint>\n",
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    s
}

/// Asserts that `run` (called with 0 for the small input, 1 for the one four times as large)
/// grows close to linearly: the fastest of three runs of each, in up to three rounds (a busy
/// machine slows one round, not every one), costs under `bound` times as much for the large
/// input; a quadratic reader's 16 fails every round.
fn grows_linearly(what: &str, bound: f64, mut run: impl FnMut(usize)) {
    let mut seen = Vec::new();
    for _ in 0..3 {
        let small = fastest(3, || run(0));
        let large = fastest(3, || run(1));
        let ratio = large / small;
        if ratio < bound {
            return;
        }
        seen.push(format!("{ratio:.1}× ({small:.4} s, {large:.4} s)"));
    }
    panic!("{what}: 4× the input cost {}", seen.join(", then "));
}

/// The fastest of `k` runs of `f`, in seconds.
fn fastest(k: usize, mut f: impl FnMut()) -> f64 {
    (0..k)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Opening a URDF costs close to linear time in its size: a chain four times as long (plain, or
/// every joint mimicking the one before) costs well under the sixteen times a quadratic reader
/// would take; every follower is driven by the chain's first joint.
#[test]
fn long_chains_open_in_linear_time() {
    let dir = scratch("urdf-wild-chains");
    for mimic in [false, true] {
        let mut files = Vec::new();
        for n in [1500, 6000] {
            let p = dir.join(format!("chain{n}-{mimic}.urdf"));
            std::fs::write(&p, chain(n, mimic)).expect("writes");
            let dofs = if mimic { 1 } else { n };
            let rf = load_rig(&p).expect("opens");
            assert_eq!(rf.rig.dof_count(), dofs);
            assert_eq!(rf.rig.len(), 2 * n + 1, "a node per link and per joint");
            files.push(p);
        }
        grows_linearly(&format!("a chain (mimic {mimic})"), 7.0, |k| {
            load_rig(&files[k]).expect("opens");
        });
    }
}

/// A mesh of the family that once went past 1 GiB is refused by its triangle count, read from
/// its bytes before anything is allocated: one OBJ face of millions of corners, millions of
/// small faces. The robot loads without it, the warning naming the link and the file. (Memory
/// is measured from a separate process in `tests/cli/urdf.rs`.)
#[test]
fn meshes_over_the_triangle_cap_are_skipped_before_reading() {
    let dir = scratch("urdf-wild-obj");
    let mut huge_face = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for k in 0..1_000_003 {
        huge_face.push_str([" 1", " 2", " 3"][k % 3]);
    }
    huge_face.push('\n');
    std::fs::write(dir.join("face.obj"), huge_face).expect("writes");
    let mut many = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for _ in 0..1_000_001 {
        many.push_str("f 1 2 3\n");
    }
    std::fs::write(dir.join("many.obj"), many).expect("writes");
    for mesh in ["face.obj", "many.obj"] {
        let p = robot(&dir, "r.urdf", mesh);
        let rf = load_rig(&p).expect("the robot loads");
        assert!(
            rf.warnings.iter().any(|w| w.contains("link 'a'")
                && w.contains(mesh)
                && w.contains("at most 1000000")),
            "{mesh}: {:?}",
            rf.warnings
        );
    }
}

/// Reading OBJ meshes costs close to linear time in their size.
#[test]
fn obj_meshes_load_in_linear_time() {
    let dir = scratch("urdf-wild-obj-linear");
    let mut files = Vec::new();
    for faces in [25_000usize, 100_000] {
        let mut s = String::new();
        for i in 0..faces {
            let x = i as f64 * 1e-4;
            s.push_str(&format!("v {x} 0 0\nv {x} 1 0\nv {x} 0 1\n"));
            s.push_str(&format!("f {} {} {}\n", 3 * i + 1, 3 * i + 2, 3 * i + 3));
        }
        let d = dir.join(faces.to_string());
        std::fs::create_dir_all(&d).expect("dir");
        std::fs::write(d.join("m.obj"), s).expect("writes");
        let p = robot(&d, "r.urdf", "m.obj");
        let c = urdf::to_glb(&p, &[]).expect("converts");
        assert_eq!(c.meshes_found, 1, "{:?}", c.warnings);
        files.push(p);
    }
    grows_linearly("OBJ", 10.0, |k| {
        urdf::to_glb(&files[k], &[]).expect("converts");
    });
}

/// A COLLADA triangle list whose indices point past its vertices: one warning naming the link
/// and the file, the robot loads without the mesh (the reader's own panic never reaches it).
#[test]
fn collada_indices_out_of_range_are_one_warning() {
    let dir = scratch("urdf-wild-dae");
    for (name, p_list) in [("far.dae", "0 1 99"), ("huge.dae", "0 1 4294967295")] {
        std::fs::write(dir.join(name), collada(p_list)).expect("writes");
        let p = robot(&dir, "r.urdf", name);
        let rf = load_rig(&p).expect("the robot loads");
        let about: Vec<&String> = rf.warnings.iter().filter(|w| w.contains(name)).collect();
        assert_eq!(about.len(), 1, "{:?}", rf.warnings);
        assert!(about[0].contains("link 'a'"), "{about:?}");
        assert!(!about[0].contains("panicked"), "{about:?}");
    }
    // the same mesh with its indices in range draws
    std::fs::write(dir.join("ok.dae"), collada("0 1 2")).expect("writes");
    let p = robot(&dir, "r.urdf", "ok.dae");
    let rf = load_rig(&p).expect("loads");
    assert!(
        !rf.warnings.iter().any(|w| w.contains("ok.dae")),
        "{:?}",
        rf.warnings
    );
}

/// A COLLADA document of three vertices and one triangle whose `<p>` is `p_list`.
pub(crate) fn collada(p_list: &str) -> String {
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="g" name="g"><mesh>
      <source id="pos"><float_array id="pos-a" count="9">0 0 0 1 0 0 0 1 0</float_array>
        <technique_common><accessor source="#pos-a" count="3" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
      <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>{p_list}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"##
    )
}

/// Reading ASCII STL and COLLADA meshes costs close to linear time in their size:
/// four times the triangles cost well under the sixteen times a quadratic reader would take.
#[test]
fn stl_and_collada_meshes_load_in_linear_time() {
    let dir = scratch("urdf-wild-mesh-linear");
    let ascii_stl = |n: usize| {
        let mut s = String::from("solid m\n");
        for i in 0..n {
            let x = i as f64 * 1e-4;
            s.push_str(&format!(
                "facet normal 0 0 1\nouter loop\nvertex {x} 0 0\nvertex {x} 1 0\nvertex {x} 0 1\nendloop\nendfacet\n"
            ));
        }
        s.push_str("endsolid m\n");
        s.into_bytes()
    };
    let dae = |n: usize| {
        let mut floats = String::new();
        let mut p = String::new();
        for i in 0..n {
            let x = i as f64 * 1e-4;
            floats.push_str(&format!("{x} 0 0 {x} 1 0 {x} 0 1 "));
            p.push_str(&format!("{} {} {} ", 3 * i, 3 * i + 1, 3 * i + 2));
        }
        collada(&p)
            .replace(
                r#"<float_array id="pos-a" count="9">0 0 0 1 0 0 0 1 0</float_array>"#,
                &format!(
                    r#"<float_array id="pos-a" count="{}">{floats}</float_array>"#,
                    9 * n
                ),
            )
            .replace(
                r##"accessor source="#pos-a" count="3""##,
                &format!(r##"accessor source="#pos-a" count="{}""##, 3 * n),
            )
            .replace(
                r#"<triangles count="1">"#,
                &format!(r#"<triangles count="{n}">"#),
            )
            .into_bytes()
    };
    type Make<'a> = &'a dyn Fn(usize) -> Vec<u8>;
    // binary STL is not timed in-process: there the large size pays the kernel's page faults on
    // every run while the small one reuses freed memory, which says nothing of the reader
    let kinds: [(&str, Make<'_>); 2] = [("ascii.stl", &ascii_stl), ("dae", &dae)];
    for (ext, make) in kinds {
        let mut files = Vec::new();
        for n in [20_000usize, 80_000] {
            let d = dir.join(format!("{ext}-{n}"));
            std::fs::create_dir_all(&d).expect("dir");
            let name = format!("m.{}", ext.rsplit('.').next().expect("ext"));
            std::fs::write(d.join(&name), make(n)).expect("writes");
            let p = robot(&d, "r.urdf", &name);
            let c = urdf::to_glb(&p, &[]).expect("converts");
            assert_eq!(c.meshes_found, 1, "{ext}: {:?}", c.warnings);
            files.push(p);
        }
        grows_linearly(ext, 10.0, |k| {
            urdf::to_glb(&files[k], &[]).expect("converts");
        });
    }
}
