//! Bodies: what a link is made of besides its frame — the shapes it collides with and its mass.
//! A rig's joints carry them where the file gives them (a URDF's `<collision>` and `<inertial>`,
//! a glTF node's `extras.ik.body`); kinematics only stores them and sums their masses.

use std::sync::Arc;

use glam::{DAffine3, DMat3, DQuat, DVec3};

use super::KinematicsError;

/// A collision shape in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A ball centred on the origin.
    Sphere { radius: f64 },
    /// A box of full extents `size`, centred on the origin.
    Box { size: DVec3 },
    /// A cylinder along Z, centred on the origin, `length` long.
    Cylinder { radius: f64, length: f64 },
    /// A capsule along Z: a cylinder `length` long between two half balls of `radius`.
    Capsule { radius: f64, length: f64 },
    /// A triangle mesh (collision queries use its convex hull, or convex pieces of it).
    Mesh(Arc<TriangleMesh>),
}

/// A triangle mesh, its vertices in the shape's frame (any scale applied).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// A shape placed on a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Collider {
    pub shape: Shape,
    /// The shape's origin in the joint's frame.
    pub translation: DVec3,
    pub rotation: DQuat,
}

impl Collider {
    /// `shape` at the joint's origin.
    #[must_use]
    pub fn new(shape: Shape) -> Self {
        Self {
            shape,
            translation: DVec3::ZERO,
            rotation: DQuat::IDENTITY,
        }
    }

    /// The same shape at `translation`, turned by `rotation`.
    #[must_use]
    pub fn at(self, translation: DVec3, rotation: DQuat) -> Self {
        Self {
            translation,
            rotation,
            ..self
        }
    }

    /// Maps the shape's frame to the joint's.
    #[must_use]
    pub fn joint_from_shape(&self) -> DAffine3 {
        DAffine3::from_rotation_translation(self.rotation, self.translation)
    }
}

/// A link's mass, centre of mass and rotational inertia.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// kg (or the file's unit of mass), > 0.
    pub mass: f64,
    /// The centre of mass in the joint's frame.
    pub com: DVec3,
    /// The inertia tensor about the centre of mass, in the joint's axes (symmetric).
    pub inertia: DMat3,
}

/// What a link is made of: its collision shapes and, where known, its mass.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Body {
    pub colliders: Vec<Collider>,
    pub inertial: Option<Inertial>,
}

impl Body {
    /// Whether it has neither shapes nor mass.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.colliders.is_empty() && self.inertial.is_none()
    }

    /// Checks every number: finite, sizes and masses positive, rotations unit, mesh indices in
    /// range. `joint` names the joint in the error.
    pub fn check(&self, joint: &str) -> Result<(), KinematicsError> {
        let bad = |what: String| KinematicsError::BadBody {
            joint: joint.to_string(),
            what,
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (k, c) in self.colliders.iter().enumerate() {
            if !c.translation.is_finite() || !c.rotation.is_finite() || !c.rotation.is_normalized()
            {
                return Err(bad(format!(
                    "shape {k} has a non-finite or non-unit origin"
                )));
            }
            let ok = match &c.shape {
                Shape::Sphere { radius } => positive(*radius),
                Shape::Box { size } => size.is_finite() && size.min_element() > 0.0,
                Shape::Cylinder { radius, length } => positive(*radius) && positive(*length),
                Shape::Capsule { radius, length } => {
                    positive(*radius) && length.is_finite() && *length >= 0.0
                }
                Shape::Mesh(m) => {
                    let n = m.vertices.len();
                    m.vertices.iter().all(|v| v.is_finite())
                        && m.triangles.iter().flatten().all(|&i| (i as usize) < n)
                }
            };
            if !ok {
                return Err(bad(format!(
                    "shape {k} has a size that is not positive and finite"
                )));
            }
        }
        if let Some(i) = &self.inertial {
            if !positive(i.mass) || !i.com.is_finite() || !i.inertia.is_finite() {
                return Err(bad(
                    "its mass must be positive and its centre and inertia finite".into(),
                ));
            }
        }
        Ok(())
    }
}

/// The total mass of the joints' bodies that give one, and their centre of mass in world space at
/// the world transforms `world` (from forward kinematics); `None` when no body has a mass.
#[must_use]
pub fn centre_of_mass(rig: &super::Rig, world: &[DAffine3]) -> Option<(f64, DVec3)> {
    let mut mass = 0.0;
    let mut moment = DVec3::ZERO;
    for (j, w) in world.iter().enumerate().take(rig.len()) {
        if let Some(i) = rig.body(j).and_then(|b| b.inertial) {
            mass += i.mass;
            moment += i.mass * w.transform_point3(i.com);
        }
    }
    (mass > 0.0).then(|| (mass, moment / mass))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{forward_kinematics, Joint, JointKind, Rig, Trs};

    fn inertial(mass: f64, com: DVec3) -> Inertial {
        Inertial {
            mass,
            com,
            inertia: DMat3::IDENTITY,
        }
    }

    #[test]
    fn the_centre_of_mass_is_the_mass_weighted_mean_of_the_bodies_at_the_pose() {
        let mut a = Joint::new("a", None, Trs::IDENTITY, JointKind::Fixed);
        a.body = Some(Arc::new(Body {
            colliders: Vec::new(),
            inertial: Some(inertial(1.0, DVec3::new(0.0, 0.0, 0.0))),
        }));
        let mut b = Joint::new(
            "b",
            Some(0),
            Trs {
                translation: DVec3::X,
                ..Trs::IDENTITY
            },
            JointKind::Revolute {
                axis: DVec3::Z,
                limits: None,
            },
        );
        b.body = Some(Arc::new(Body {
            colliders: vec![Collider::new(Shape::Sphere { radius: 0.1 })],
            inertial: Some(inertial(3.0, DVec3::new(1.0, 0.0, 0.0))),
        }));
        let rig = Rig::new(vec![a, b]).unwrap();
        let mut world = Vec::new();
        forward_kinematics(&rig, &[std::f64::consts::FRAC_PI_2], &mut world);
        let (m, c) = centre_of_mass(&rig, &world).unwrap();
        assert_eq!(m, 4.0);
        // b's centre is at (1, 1, 0) once b turns a quarter about Z
        assert!((c - DVec3::new(0.75, 0.75, 0.0)).length() < 1e-12, "{c}");
        let bare = Rig::new(vec![Joint::new("a", None, Trs::IDENTITY, JointKind::Fixed)]).unwrap();
        forward_kinematics(&bare, &[], &mut world);
        assert!(centre_of_mass(&bare, &world).is_none());
    }

    #[test]
    fn bodies_with_bad_numbers_are_refused_by_name() {
        let mut body = Body {
            colliders: vec![Collider::new(Shape::Box {
                size: DVec3::new(1.0, 0.0, 1.0),
            })],
            inertial: None,
        };
        let e = body.check("arm").unwrap_err().to_string();
        assert!(e.contains("'arm'") && e.contains("shape 0"), "{e}");
        body.colliders[0].shape = Shape::Capsule {
            radius: 0.1,
            length: 0.0,
        };
        body.check("arm").unwrap();
        body.inertial = Some(inertial(-1.0, DVec3::ZERO));
        assert!(body.check("arm").unwrap_err().to_string().contains("mass"));
        body.inertial = None;
        body.colliders[0].shape = Shape::Mesh(Arc::new(TriangleMesh {
            vertices: vec![DVec3::ZERO; 2],
            triangles: vec![[0, 1, 2]],
        }));
        assert!(body.check("arm").is_err());
    }
}
