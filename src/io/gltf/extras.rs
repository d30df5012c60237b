//! `extras.ik` on a node: the joint kind (the `ik-bench/1` schema and its extensions), and
//! what ik-playground writes beside it (`rest` of a file saved posed, a bone's `tip`).

use glam::{DQuat, DVec3};
use serde_json::Value;

use super::error::quoted;
use super::json::kind_name;
use crate::io::numbers::{short, short_all};
use crate::kinematics::{BallLimits, Body, Collider, Inertial, JointKind, Limits, Shape, Trs};

/// Whether a node's `extras` has an `ik` key.
pub(super) fn has_ik(extras: Option<&Value>) -> bool {
    extras
        .and_then(Value::as_object)
        .is_some_and(|m| m.contains_key("ik"))
}

/// Reads the joint kind from a node's `extras` (the `ik-bench/1` schema); `Ok(None)` when
/// there is no `"ik"` key (or `extras` is not an object).
///
/// | `extras.ik` | kind |
/// |---|---|
/// | `{"joint":"revolute","axis":[x,y,z],"limits":[lo,hi]}` | [`JointKind::Revolute`] (`limits` optional) |
/// | `{"joint":"prismatic","axis":[x,y,z],"limits":[lo,hi]}` | [`JointKind::Prismatic`] (`limits` optional) |
/// | `{"joint":"ball"}` | [`JointKind::Ball`], unlimited |
/// | `{"joint":"fixed"}` | [`JointKind::Fixed`] |
/// | `{"joint":"revolute",…,"mimic":{"joint":"<leader>","multiplier":m,"offset":o}}` | a follower, [`JointKind::Mimic`] (prismatic too; see below) |
///
/// Extensions beyond `ik-bench/1`: `"pin"` = revolute, `"prism"` = prismatic, `"free"` (6 DOF,
/// [`JointKind::Free`]), and for ball joints the optional `"swing"` (largest cone angle, rad,
/// ≥ 0), `"twist"` (`[lo, hi]`, rad) and `"twist_axis"` (`[x, y, z]`). Here a ball's twist axis
/// defaults to +Y; the loader replaces that default with the bone direction.
///
/// A revolute or prismatic joint may carry `"mimic"` (URDF's `<mimic>`): `"joint"`, the name of
/// the leader node (another revolute or prismatic rig joint, not itself a follower), and the
/// optional finite numbers `"multiplier"` (default 1) and `"offset"` (default 0; rad or rig
/// units); the joint's value is then `multiplier · value(leader) + offset` and it owns no pose
/// entry. This function returns such a joint's own revolute/prismatic kind: the leader is a
/// name, which the loader resolves after reading every node (see [`parse_ik_mimic`]).
///
/// Errors (the message starts with `node_label`): `ik` not an object, a missing or unknown
/// `joint`, keys that do not belong to the joint type, axes that are not 3 finite numbers or
/// have zero length, limits that are not 2 finite numbers or have `lo > hi`, negative or
/// non-finite swing, a `mimic` that is not an object with a string `joint` and finite numbers.
pub fn parse_ik_extras(node_label: &str, extras: &Value) -> Result<Option<JointKind>, String> {
    parse_ik(node_label, extras).map(|o| o.map(|(k, _)| k))
}

/// `extras.ik.mimic` of a revolute or prismatic joint: the leader's name and the coupling
/// `value = multiplier · value(leader) + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct MimicSpec {
    /// Name of the leader node.
    pub joint: String,
    pub multiplier: f64,
    pub offset: f64,
}

/// Reads `extras.ik.mimic` (see [`parse_ik_extras`]); `Ok(None)` without one. Errors start with
/// `node_label`.
pub fn parse_ik_mimic(node_label: &str, extras: &Value) -> Result<Option<MimicSpec>, String> {
    let Some(m) = extras
        .as_object()
        .and_then(|m| m.get("ik"))
        .and_then(Value::as_object)
        .and_then(|ik| ik.get("mimic"))
    else {
        return Ok(None);
    };
    let e = |m: String| format!("{node_label}: extras.ik.mimic: {m}");
    let o = m
        .as_object()
        .ok_or_else(|| e(format!("must be an object, not {}", kind_name(m))))?;
    if let Some(k) = o
        .keys()
        .find(|k| !["joint", "multiplier", "offset"].contains(&k.as_str()))
    {
        return Err(e(format!(
            "unexpected key {} (allowed: joint, multiplier, offset)",
            quoted(k)
        )));
    }
    let joint = match o.get("joint") {
        Some(Value::String(s)) if !s.is_empty() => s.clone(),
        Some(Value::String(_)) => return Err(e("\"joint\" is empty".into())),
        Some(v) => {
            return Err(e(format!(
                "\"joint\" (the leader's name) must be a string, not {}",
                kind_name(v)
            )))
        }
        None => return Err(e("\"joint\" (the leader's name) is missing".into())),
    };
    let num = |key: &str, default: f64| -> Result<f64, String> {
        match o.get(key) {
            None => Ok(default),
            Some(v) => v
                .as_f64()
                .filter(|f| f.is_finite())
                .ok_or_else(|| e(format!("{key} must be a finite number"))),
        }
    };
    Ok(Some(MimicSpec {
        joint,
        multiplier: num("multiplier", 1.0)?,
        offset: num("offset", 0.0)?,
    }))
}

/// `extras.ik.tip`: the far end of the joint's bone in its own frame (the node frame), where a
/// goal on the childless bone grabs it.
pub(super) fn parse_ik_tip(node_label: &str, extras: &Value) -> Result<Option<DVec3>, String> {
    let Some(tip) = extras
        .as_object()
        .and_then(|m| m.get("ik"))
        .and_then(Value::as_object)
        .and_then(|ik| ik.get("tip"))
    else {
        return Ok(None);
    };
    let bad = || format!("{node_label}: extras.ik: tip must be an array of 3 finite numbers");
    let a = tip.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] = x
            .as_f64()
            .filter(|f| f.is_finite() && f.abs() <= f64::from(f32::MAX))
            .ok_or_else(bad)?;
    }
    Ok(Some(DVec3::from_array(out)))
}

/// `extras.ik.body`: what the joint's link is made of — its collision shapes and mass, in the
/// node's frame (the schema is in `docs/gltf.md`). Mesh shapes are not listed here: they are
/// the node's primitives marked as collision geometry, added to the body once the meshes are
/// read. `Ok(None)` without one.
pub(super) fn parse_ik_body(node_label: &str, extras: &Value) -> Result<Option<Body>, String> {
    let Some(b) = extras
        .as_object()
        .and_then(|m| m.get("ik"))
        .and_then(Value::as_object)
        .and_then(|ik| ik.get("body"))
    else {
        return Ok(None);
    };
    let e = |m: String| format!("{node_label}: extras.ik.body: {m}");
    let o = b
        .as_object()
        .ok_or_else(|| e(format!("must be an object, not {}", kind_name(b))))?;
    let allowed = ["shapes", "mass", "com", "inertia"];
    if let Some(k) = o.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(e(format!(
            "unexpected key {} (allowed: {})",
            quoted(k),
            allowed.join(", ")
        )));
    }
    let mut body = Body::default();
    if let Some(shapes) = o.get("shapes") {
        let shapes = shapes
            .as_array()
            .ok_or_else(|| e("shapes must be an array".into()))?;
        for (k, s) in shapes.iter().enumerate() {
            let c = collider(s).map_err(|m| e(format!("shapes[{k}]: {m}")))?;
            body.colliders.push(c);
        }
    }
    match (o.get("mass"), o.get("com"), o.get("inertia")) {
        (None, None, None) => {}
        (Some(m), com, inertia) => {
            let mass = m
                .as_f64()
                .filter(|m| m.is_finite() && *m > 0.0)
                .ok_or_else(|| e("mass must be a positive number".into()))?;
            let com = match com {
                None => DVec3::ZERO,
                Some(c) => DVec3::from_array(numbers::<3>(c).map_err(|m| e(format!("com {m}")))?),
            };
            let inertia = match inertia {
                None => glam::DMat3::ZERO,
                Some(i) => {
                    let [xx, xy, xz, yy, yz, zz] =
                        numbers::<6>(i).map_err(|m| e(format!("inertia {m}")))?;
                    glam::DMat3::from_cols_array(&[xx, xy, xz, xy, yy, yz, xz, yz, zz])
                }
            };
            body.inertial = Some(Inertial { mass, com, inertia });
        }
        _ => return Err(e("com and inertia need a mass".into())),
    }
    match body.check(node_label) {
        Err(crate::kinematics::KinematicsError::BadBody { what, .. }) => return Err(e(what)),
        Err(other) => return Err(e(other.to_string())),
        Ok(()) => {}
    }
    Ok((!body.is_empty()).then_some(body))
}

/// `N` finite numbers from a JSON array.
fn numbers<const N: usize>(v: &Value) -> Result<[f64; N], String> {
    let bad = || format!("must be an array of {N} finite numbers");
    let a = v.as_array().filter(|a| a.len() == N).ok_or_else(bad)?;
    let mut out = [0.0; N];
    for (k, x) in a.iter().enumerate() {
        out[k] = x.as_f64().filter(|f| f.is_finite()).ok_or_else(bad)?;
    }
    Ok(out)
}

/// One entry of `extras.ik.body.shapes`.
fn collider(v: &Value) -> Result<Collider, String> {
    let o = v
        .as_object()
        .ok_or_else(|| format!("must be an object, not {}", kind_name(v)))?;
    let num = |key: &str| -> Result<f64, String> {
        o.get(key)
            .ok_or_else(|| format!("needs \"{key}\""))?
            .as_f64()
            .filter(|f| f.is_finite() && *f >= 0.0)
            .ok_or_else(|| format!("{key} must be a number >= 0"))
    };
    let kind = o.get("shape").and_then(Value::as_str).unwrap_or_default();
    let (shape, keys): (Shape, &[&str]) = match kind {
        "sphere" => (
            Shape::Sphere {
                radius: num("radius")?,
            },
            &["radius"],
        ),
        "box" => {
            let size = o.get("size").ok_or("needs \"size\"")?;
            let size = numbers::<3>(size).map_err(|m| format!("size {m}"))?;
            (
                Shape::Box {
                    size: DVec3::from_array(size),
                },
                &["size"],
            )
        }
        "cylinder" => (
            Shape::Cylinder {
                radius: num("radius")?,
                length: num("length")?,
            },
            &["radius", "length"],
        ),
        "capsule" => (
            Shape::Capsule {
                radius: num("radius")?,
                length: num("length")?,
            },
            &["radius", "length"],
        ),
        _ => {
            return Err(format!(
                "shape must be sphere, box, cylinder or capsule, not {}",
                o.get("shape")
                    .map_or_else(|| "missing".to_string(), |s| s.to_string())
            ))
        }
    };
    if let Some(k) = o.keys().find(|k| {
        !keys.contains(&k.as_str()) && !["shape", "translation", "rotation"].contains(&k.as_str())
    }) {
        return Err(format!("unexpected key {} for a {kind}", quoted(k)));
    }
    let translation = match o.get("translation") {
        None => DVec3::ZERO,
        Some(t) => DVec3::from_array(numbers::<3>(t).map_err(|m| format!("translation {m}"))?),
    };
    let rotation = match o.get("rotation") {
        None => DQuat::IDENTITY,
        Some(r) => {
            let [x, y, z, w] = numbers::<4>(r).map_err(|m| format!("rotation {m}"))?;
            let q = DQuat::from_xyzw(x, y, z, w);
            let len = q.length();
            if len < 1e-12 {
                return Err("rotation has zero length".into());
            }
            q / len
        }
    };
    Ok(Collider::new(shape).at(translation, rotation))
}

/// `extras.ik.body` for `body` (see [`parse_ik_body`]): its shapes other than meshes and its
/// mass; `None` when that leaves nothing.
#[must_use]
pub fn body_json(body: &Body) -> Option<Value> {
    let mut shapes = Vec::new();
    for c in &body.colliders {
        let mut s = match &c.shape {
            Shape::Sphere { radius } => serde_json::json!({"shape": "sphere", "radius": radius}),
            Shape::Box { size } => serde_json::json!({"shape": "box", "size": size.to_array()}),
            Shape::Cylinder { radius, length } => {
                serde_json::json!({"shape": "cylinder", "radius": radius, "length": length})
            }
            Shape::Capsule { radius, length } => {
                serde_json::json!({"shape": "capsule", "radius": radius, "length": length})
            }
            Shape::Mesh(_) => continue,
        };
        if c.translation != DVec3::ZERO {
            s["translation"] = serde_json::json!(c.translation.to_array());
        }
        if c.rotation != DQuat::IDENTITY {
            s["rotation"] = serde_json::json!(c.rotation.to_array());
        }
        shapes.push(s);
    }
    let mut m = serde_json::Map::new();
    if !shapes.is_empty() {
        m.insert("shapes".into(), Value::Array(shapes));
    }
    if let Some(i) = &body.inertial {
        let t = i.inertia;
        m.insert("mass".into(), serde_json::json!(i.mass));
        m.insert("com".into(), serde_json::json!(i.com.to_array()));
        m.insert(
            "inertia".into(),
            serde_json::json!([
                t.x_axis.x, t.y_axis.x, t.z_axis.x, t.y_axis.y, t.z_axis.y, t.z_axis.z
            ]),
        );
    }
    (!m.is_empty()).then_some(Value::Object(m))
}

/// `extras.ik.rest` of a file ik-playground saved posed: the node's rest transform (its TRS then
/// holds the posed transform, which every other reader shows).
pub(super) fn parse_ik_rest(node_label: &str, extras: &Value) -> Result<Option<Trs>, String> {
    let Some(rest) = extras
        .as_object()
        .and_then(|m| m.get("ik"))
        .and_then(|ik| ik.as_object())
        .and_then(|ik| ik.get("rest"))
    else {
        return Ok(None);
    };
    let e = |m: String| format!("{node_label}: extras.ik.rest: {m}");
    let o = rest
        .as_object()
        .ok_or_else(|| e(format!("must be an object, not {}", kind_name(rest))))?;
    let nums = |key: &str, n: usize| -> Result<Vec<f64>, String> {
        let a = o
            .get(key)
            .and_then(Value::as_array)
            .filter(|a| a.len() == n)
            .ok_or_else(|| e(format!("{key} must be an array of {n} numbers")))?;
        a.iter()
            .map(|x| x.as_f64().filter(|f| f.is_finite()))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| e(format!("{key} must hold finite numbers")))
    };
    if let Some(k) = o
        .keys()
        .find(|k| !["translation", "rotation", "scale"].contains(&k.as_str()))
    {
        return Err(e(format!("unexpected key {}", quoted(k))));
    }
    let t = nums("translation", 3)?;
    let r = nums("rotation", 4)?;
    let sc = nums("scale", 3)?;
    let rotation = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
    if (rotation.length() - 1.0).abs() > 1e-3 {
        return Err(e("rotation is not a unit quaternion".into()));
    }
    // what was written was already unit: renormalising would only move the last bits
    let rotation = if (rotation.length_squared() - 1.0).abs() <= 1e-14 {
        rotation
    } else {
        rotation.normalize()
    };
    Ok(Some(Trs {
        translation: DVec3::new(t[0], t[1], t[2]),
        rotation,
        scale: DVec3::new(sc[0], sc[1], sc[2]),
    }))
}

/// As [`parse_ik_extras`], plus whether a ball joint still needs its twist axis (none given).
pub(super) fn parse_ik(
    node_label: &str,
    extras: &Value,
) -> Result<Option<(JointKind, bool)>, String> {
    let Some(ik) = extras.as_object().and_then(|m| m.get("ik")) else {
        return Ok(None);
    };
    let e = |m: String| format!("{node_label}: extras.ik: {m}");
    let ik = ik
        .as_object()
        .ok_or_else(|| e(format!("must be an object, not {}", kind_name(ik))))?;
    let joint = match ik.get("joint") {
        Some(Value::String(s)) => s.as_str(),
        Some(v) => {
            return Err(e(format!(
                "\"joint\" must be a string, not {}",
                kind_name(v)
            )))
        }
        None => return Err(e("\"joint\" is missing".into())),
    };
    let allowed: &[&str] = match joint {
        "revolute" | "pin" | "prismatic" | "prism" => {
            &["joint", "axis", "limits", "mimic", "rest", "tip", "body"]
        }
        "ball" => &[
            "joint",
            "swing",
            "twist",
            "twist_axis",
            "rest",
            "tip",
            "body",
        ],
        "fixed" | "free" => &["joint", "rest", "tip", "body"],
        other => {
            return Err(e(format!(
            "unknown joint type {} (expected revolute, prismatic, ball, fixed, free, pin or prism)",
            quoted(other)
        )))
        }
    };
    if let Some(k) = ik.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(e(format!(
            "unexpected key {} for a {joint} joint (allowed: {})",
            quoted(k),
            allowed.join(", ")
        )));
    }
    let vec3 = |key: &str| unit_vec3(ik, key, &e);
    let range = |key: &str| limits_of(ik, key, &e);
    let kind = match joint {
        "revolute" | "pin" | "prismatic" | "prism" => {
            // checked here so that parse_ik_extras refuses a bad mimic too
            parse_ik_mimic(node_label, extras)?;
            let axis = vec3("axis")?.ok_or_else(|| e(format!("a {joint} joint needs an axis")))?;
            let limits = range("limits")?;
            if matches!(joint, "revolute" | "pin") {
                JointKind::Revolute { axis, limits }
            } else {
                JointKind::Prismatic { axis, limits }
            }
        }
        "ball" => {
            let swing = match ik.get("swing") {
                None => None,
                Some(v) => Some(
                    v.as_f64()
                        .filter(|f| f.is_finite() && *f >= 0.0)
                        .ok_or_else(|| e("swing must be a finite angle >= 0".into()))?,
                ),
            };
            let twist = range("twist")?;
            let axis = vec3("twist_axis")?;
            let limits = BallLimits {
                swing,
                twist,
                twist_axis: axis.unwrap_or(DVec3::Y),
            };
            return Ok(Some((JointKind::Ball { limits }, axis.is_none())));
        }
        "free" => JointKind::Free,
        _ => JointKind::Fixed,
    };
    Ok(Some((kind, false)))
}

/// `extras.ik[key]` as a unit vector (three finite numbers, normalised), if present; `e`
/// prefixes an error with the node.
fn unit_vec3(
    ik: &serde_json::Map<String, Value>,
    key: &str,
    e: &dyn Fn(String) -> String,
) -> Result<Option<DVec3>, String> {
    let Some(v) = ik.get(key) else {
        return Ok(None);
    };
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| e(format!("{key} must be an array of 3 numbers")))?;
    let mut out = [0.0; 3];
    for (k, x) in a.iter().enumerate() {
        out[k] = x
            .as_f64()
            .filter(|f| f.is_finite())
            .ok_or_else(|| e(format!("{key}[{k}] is not a finite number")))?;
    }
    let v = DVec3::from_array(out);
    let len = v.length();
    if !len.is_finite() || len <= 1e-12 {
        return Err(e(format!(
            "{key} [{}] has zero (or non-finite) length",
            short_all(&out, ", ")
        )));
    }
    Ok(Some(v.normalize()))
}

/// `extras.ik[key]` as limits `[lo, hi]` (finite, lo ≤ hi), if present.
fn limits_of(
    ik: &serde_json::Map<String, Value>,
    key: &str,
    e: &dyn Fn(String) -> String,
) -> Result<Option<Limits>, String> {
    let Some(v) = ik.get(key) else {
        return Ok(None);
    };
    let a = v
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or_else(|| e(format!("{key} must be an array [lo, hi]")))?;
    let lo = a[0].as_f64().filter(|f| f.is_finite());
    let hi = a[1].as_f64().filter(|f| f.is_finite());
    let (Some(lo), Some(hi)) = (lo, hi) else {
        return Err(e(format!("{key} must hold 2 finite numbers")));
    };
    Limits::new(lo, hi)
        .map(Some)
        .map_err(|_| e(format!("{key} [{}, {}] has lo > hi", short(lo), short(hi))))
}

#[cfg(test)]
mod tests {
    use super::super::test_util::err;
    use super::*;
    use serde_json::json;

    fn ik(v: Value) -> Result<Option<JointKind>, String> {
        parse_ik_extras("node 1 ('elbow')", &json!({ "ik": v }))
    }

    #[test]
    fn ik_kinds() {
        assert_eq!(parse_ik_extras("n", &json!({})), Ok(None));
        assert_eq!(parse_ik_extras("n", &json!("text")), Ok(None));
        assert_eq!(
            ik(json!({"joint":"revolute","axis":[0,0,2],"limits":[-1,1]})),
            Ok(Some(JointKind::Revolute {
                axis: DVec3::Z,
                limits: Some(Limits { lo: -1.0, hi: 1.0 })
            }))
        );
        assert_eq!(
            ik(json!({"joint":"pin","axis":[1,0,0]})),
            Ok(Some(JointKind::Revolute {
                axis: DVec3::X,
                limits: None
            }))
        );
        assert_eq!(
            ik(json!({"joint":"prismatic","axis":[0,-1,0],"limits":[0,0.3]})),
            Ok(Some(JointKind::Prismatic {
                axis: -DVec3::Y,
                limits: Some(Limits { lo: 0.0, hi: 0.3 })
            }))
        );
        assert!(matches!(
            ik(json!({"joint":"prism","axis":[0,0,1]})),
            Ok(Some(JointKind::Prismatic { .. }))
        ));
        assert_eq!(
            ik(json!({"joint":"ball"})),
            Ok(Some(JointKind::Ball {
                limits: BallLimits::FREE
            }))
        );
        assert_eq!(
            ik(json!({"joint":"ball","swing":0.5,"twist":[-0.2,0.3],"twist_axis":[2,0,0]})),
            Ok(Some(JointKind::Ball {
                limits: BallLimits {
                    swing: Some(0.5),
                    twist: Some(Limits { lo: -0.2, hi: 0.3 }),
                    twist_axis: DVec3::X
                }
            }))
        );
        assert_eq!(ik(json!({"joint":"fixed"})), Ok(Some(JointKind::Fixed)));
        assert_eq!(ik(json!({"joint":"free"})), Ok(Some(JointKind::Free)));
    }

    #[test]
    fn ik_errors_name_the_node() {
        let cases = [
            (json!({"joint":"hinge"}), "unknown joint type 'hinge'"),
            (json!({"axis":[0,0,1]}), "\"joint\" is missing"),
            (json!({"joint":3}), "\"joint\" must be a string"),
            (json!("revolute"), "must be an object"),
            (json!({"joint":"revolute"}), "needs an axis"),
            (json!({"joint":"revolute","axis":[0,0,0]}), "has zero"),
            (
                json!({"joint":"revolute","axis":[0,0]}),
                "array of 3 numbers",
            ),
            (
                json!({"joint":"revolute","axis":["x",0,0]}),
                "axis[0] is not a finite number",
            ),
            (
                json!({"joint":"revolute","axis":[0,0,1],"limits":[1,-1]}),
                "lo > hi",
            ),
            (
                json!({"joint":"revolute","axis":[0,0,1],"limits":[1]}),
                "[lo, hi]",
            ),
            (
                json!({"joint":"prismatic","axis":[0,0,1],"limits":[0,"a"]}),
                "finite numbers",
            ),
            (json!({"joint":"ball","swing":-1}), "swing"),
            (json!({"joint":"ball","twist":[2,1]}), "lo > hi"),
            (json!({"joint":"ball","twist_axis":[0,0,0]}), "has zero"),
            (
                json!({"joint":"ball","limits":[0,1]}),
                "unexpected key 'limits'",
            ),
            (
                json!({"joint":"fixed","axis":[0,0,1]}),
                "unexpected key 'axis'",
            ),
        ];
        for (v, want) in cases {
            let e = ik(v.clone()).expect_err(&format!("{v} should fail"));
            assert!(e.starts_with("node 1 ('elbow'): extras.ik: "), "{e}");
            assert!(e.contains(want), "{v}: {e} should contain {want}");
        }
    }

    #[test]
    fn bad_extras_in_a_file_names_the_node() {
        let e = err(
            r#"{"asset":{"version":"2.0"},"nodes":[{"name":"base","children":[1]},
            {"name":"elbow","extras":{"ik":{"joint":"hinge"}}}]}"#,
        );
        assert!(
            e.starts_with("test.gltf: node 1 ('elbow'): extras.ik: unknown joint type"),
            "{e}"
        );
    }
}
