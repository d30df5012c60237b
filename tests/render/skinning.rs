//! Skinning on every skinned model of ../shared/gltf (read in place): in the bind pose — each
//! skin joint at its bind transform, read back as joint values and put through our forward
//! kinematics — linear blend skinning with World·InverseBind puts every vertex at its bind
//! position (in the world: the mesh node's transform applied). Weights are normalised; u8 and u16 joint
//! indices and every JOINTS_n set are read.

use std::path::PathBuf;

use ik_playground::io::gltf::mesh::primitives;
use ik_playground::io::gltf::skinning::{bind_pose, bind_world, joint_matrices, skin_positions};
use ik_playground::io::load_gltf;
use ik_playground::kinematics::forward_kinematics;

fn models() -> Option<Vec<PathBuf>> {
    let root = crate::common::shared_or_skip("gltf")?;
    let mut out = Vec::new();
    for d in std::fs::read_dir(root).ok()?.flatten() {
        for f in std::fs::read_dir(d.path()).into_iter().flatten().flatten() {
            let p = f.path();
            if matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("gltf" | "glb" | "vrm")
            ) {
                out.push(p);
            }
        }
    }
    out.sort();
    Some(out)
}

/// How far `got` is from the primitive's bind positions (`node_world · v`), and the largest of
/// those positions' distances from the origin (the model's size).
fn off_bind_positions(
    p: &ik_playground::io::gltf::mesh::Primitive,
    got: &[glam::DVec3],
) -> (f64, f64) {
    let (mut worst, mut size) = (0.0f64, 0.0f64);
    for (v, g) in p.positions.iter().zip(got) {
        let v =
            p.node_world
                .transform_point3(glam::DVec3::new(v[0].into(), v[1].into(), v[2].into()));
        size = size.max(v.length());
        worst = worst.max((v - *g).length());
    }
    (worst, size)
}

#[test]
fn bind_pose_skins_every_vertex_onto_its_bind_position() {
    let Some(models) = models() else {
        return;
    };
    let mut skinned_models = 0;
    let mut exact = 0;
    let mut failures = Vec::new();
    for path in &models {
        let asset = load_gltf(path).unwrap_or_else(|e| panic!("{e}"));
        let prims = primitives(&asset).unwrap_or_else(|e| panic!("{e}"));
        let rf = &asset.rig_file;
        if rf.skins.is_empty() {
            continue;
        }
        skinned_models += 1;
        let q = bind_pose(rf, &prims);
        let mut world = Vec::new();
        forward_kinematics(&rf.rig, &q, &mut world);
        // is the bind pose a pose of this rig? (a ball only rotates)
        let bind = bind_world(rf, &prims);
        let mut off = (0.0f64, String::new());
        for (j, b) in bind.iter().enumerate() {
            if let Some(b) = b {
                let d = (world[j].translation - b.translation).length()
                    + (world[j].matrix3 - b.matrix3)
                        .abs()
                        .to_cols_array()
                        .iter()
                        .fold(0.0f64, |a, &x| a.max(x));
                if d > off.0 {
                    off = (d, rf.rig.joint(j).name.clone());
                }
            }
        }
        let mut worst: f64 = 0.0;
        let mut size: f64 = 1e-9;
        let mut vertices = 0;
        for p in prims.iter().filter(|p| p.skin.is_some()) {
            let skin = &rf.skins[p.skin.unwrap_or(0)];
            let m = joint_matrices(skin, &world);
            let got = skin_positions(p, &m);
            let (w, sz) = off_bind_positions(p, &got);
            worst = worst.max(w);
            size = size.max(sz);
            for inf in &p.influences {
                if !inf.is_empty() {
                    let s: f32 = inf.iter().map(|(_, w)| w).sum();
                    assert!(
                        (s - 1.0).abs() < 1e-5,
                        "{}: weights sum to {s}",
                        path.display()
                    );
                }
            }
            vertices += p.positions.len();
        }
        let rel = worst / size;
        let expressible = off.0 <= 1e-5 * size.max(1.0);
        println!(
            "{}: {vertices} skinned vertices, worst {worst:.3e} ({rel:.1e} of the size); bind pose {}",
            path.display(),
            if expressible { "is a pose of the rig".to_string() } else { format!("not a pose of the rig: {} is {:.3e} off (it moves or scales at bind)", off.1, off.0) }
        );
        if expressible {
            exact += 1;
            if rel > 1e-5 {
                failures.push(format!(
                    "{}: worst {worst} ({rel:.1e} of the model size)",
                    path.display()
                ));
            }
        }
    }
    assert!(skinned_models >= 8, "only {skinned_models} skinned models");
    // the models whose bind pose only rotates joints (all but RobotExpressive and
    // RecursiveSkeletons, whose bind poses move joints) must skin exactly
    assert!(
        exact >= 7,
        "only {exact} models have a bind pose the rig can take"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The renderer's mesh model (one palette, up to eight `(slot, weight)` pairs per vertex, rigid
/// meshes as one slot) blends exactly like the reference skinning above, at seeded random poses
/// of every model: skinned vertices as `Σ wᵢ·World·InverseBind·v`, rigid ones as
/// `World(joint)·Offset·v`.
#[cfg(feature = "gui")]
#[test]
fn the_renderers_palette_skins_like_the_reference_at_random_poses() {
    use glam::DVec3;
    use ik_playground::render::MeshModel;
    use rand::{Rng, SeedableRng};

    let Some(models) = models() else {
        return;
    };
    let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
    let mut drawn = 0;
    for path in &models {
        let asset = load_gltf(path).unwrap_or_else(|e| panic!("{e}"));
        let prims = primitives(&asset).unwrap_or_else(|e| panic!("{e}"));
        let model = MeshModel::from_asset(&asset).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            model.warnings.is_empty(),
            "{}: {:?}",
            path.display(),
            model.warnings
        );
        let rf = &asset.rig_file;
        for _ in 0..3 {
            let mut q = rf.rig.rest_pose();
            for v in &mut q {
                *v += rng.random_range(-0.6..0.6);
            }
            let mut world = Vec::new();
            forward_kinematics(&rf.rig, &q, &mut world);
            let mut reference: Vec<DVec3> = Vec::new();
            let mut size: f64 = 1e-9;
            for p in prims
                .iter()
                .filter(|p| !p.positions.is_empty() && p.indices.len() >= 3)
            {
                let v3 = |v: &[f32; 3]| DVec3::new(v[0].into(), v[1].into(), v[2].into());
                match (p.skin, p.rigid) {
                    (Some(k), _) => {
                        let m = joint_matrices(&rf.skins[k], &world);
                        reference.extend(skin_positions(p, &m));
                    }
                    (None, Some((joint, offset))) => reference.extend(
                        p.positions
                            .iter()
                            .map(|v| (world[joint] * offset).transform_point3(v3(v))),
                    ),
                    _ => reference.extend(
                        p.positions
                            .iter()
                            .map(|v| p.node_world.transform_point3(v3(v))),
                    ),
                }
            }
            for r in &reference {
                size = size.max(r.length());
            }
            let mut palette = Vec::new();
            model.fill_palette(&world, &mut palette);
            let got = model.skin_cpu(&palette);
            assert_eq!(got.len(), reference.len(), "{}", path.display());
            let worst = got
                .iter()
                .zip(&reference)
                .map(|(g, r)| (g.as_dvec3() - *r).length())
                .fold(0.0f64, f64::max);
            assert!(
                worst <= 2e-5 * size,
                "{}: the palette is {worst:.2e} off the reference (size {size:.2})",
                path.display()
            );
        }
        drawn += usize::from(!model.is_empty());
    }
    assert_eq!(drawn, 13, "every corpus model has something to draw");
}

/// The skinning matrices of every skinned model, with each skin joint placed at its bind
/// transform directly (`MeshNode · InverseBind⁻¹`, whether or not the rig's joints can take that
/// pose): linear blend skinning puts every vertex on its bind position — RobotExpressive and
/// RecursiveSkeletons included, whose bind poses move joints.
#[test]
fn skinning_matrices_at_the_bind_transforms_reproduce_the_bind_mesh() {
    let Some(models) = models() else {
        return;
    };
    let mut checked = 0;
    for path in &models {
        let asset = load_gltf(path).unwrap_or_else(|e| panic!("{e}"));
        let prims = primitives(&asset).unwrap_or_else(|e| panic!("{e}"));
        let rf = &asset.rig_file;
        if rf.skins.is_empty() {
            continue;
        }
        let mut rest = Vec::new();
        forward_kinematics(&rf.rig, &rf.rig.rest_pose(), &mut rest);
        let bind = bind_world(rf, &prims);
        let world: Vec<_> = bind
            .iter()
            .zip(&rest)
            .map(|(b, r)| b.unwrap_or(*r))
            .collect();
        let (mut worst, mut size) = (0.0f64, 1e-9f64);
        for p in prims.iter().filter(|p| p.skin.is_some()) {
            let k = p.skin.unwrap_or(0);
            // the first mesh of a skin defines its bind transforms (see bind_world): check the
            // meshes on that node's frame
            let first = prims
                .iter()
                .find(|q| q.skin == Some(k))
                .map(|q| q.node_world);
            if first != Some(p.node_world) {
                continue;
            }
            let m = joint_matrices(&rf.skins[k], &world);
            let got = skin_positions(p, &m);
            let (w, sz) = off_bind_positions(p, &got);
            worst = worst.max(w);
            size = size.max(sz);
        }
        assert!(
            worst <= 1e-5 * size,
            "{}: {worst:.2e} off at the bind transforms (size {size:.2})",
            path.display()
        );
        checked += 1;
    }
    assert_eq!(checked, 9, "the nine skinned models of the corpus");
}
