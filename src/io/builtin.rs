//! The rigs the project makes itself (their joints in [`crate::kinematics::builtin`]), written to `assets/*.gltf` by
//! `IK_UPDATE_ASSETS=1 cargo test --release --test io assets` (the test otherwise checks the committed files
//! equal what this module generates), and embedded in the binary.
//!
//! | name | what | DOFs | effectors |
//! |---|---|---:|---|
//! | `planar2` | the lecture's two-segment planar arm (pins about z) | 2 | `tip` |
//! | `lecture4` | the lecture's pin–prism–pin–pin chain (θ1, d2a, θ2b, θ3) | 4 | `tip` |
//! | `arm7` | a 7-DOF robot arm (alternating pin axes, limits) | 7 | `flange` |
//! | `humanoid` | a y-up humanoid with limited ball joints, elbows and knees | 46 | `hand_l`, `hand_r`, `foot_l`, `foot_r`, `head` |
//! | `tentacle` | a tapering 120-joint tentacle, alternating pin axes | 120 | `tip` |

/// A built-in rig: its name, a one-line description, and the glTF file the binary embeds.
#[derive(Clone, Copy, Debug)]
pub struct Builtin {
    pub name: &'static str,
    pub description: &'static str,
    pub gltf: &'static str,
    /// The joints that get the default goals.
    pub effectors: &'static [&'static str],
}

/// Every built-in rig; the first is the one the window opens with.
pub const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "humanoid",
        description: "humanoid with ball joints (hands, feet and head as effectors)",
        gltf: include_str!("../../assets/humanoid.gltf"),
        effectors: &["hand_l", "hand_r", "foot_l", "foot_r", "head"],
    },
    Builtin {
        name: "planar2",
        description: "the lecture's two-segment planar arm",
        gltf: include_str!("../../assets/planar2.gltf"),
        effectors: &["tip"],
    },
    Builtin {
        name: "lecture4",
        description: "the lecture's pin-prism-pin-pin chain",
        gltf: include_str!("../../assets/lecture4.gltf"),
        effectors: &["tip"],
    },
    Builtin {
        name: "arm7",
        description: "7-DOF robot arm",
        gltf: include_str!("../../assets/arm7.gltf"),
        effectors: &["flange"],
    },
    Builtin {
        name: "tentacle",
        description: "120-joint tentacle",
        gltf: include_str!("../../assets/tentacle.gltf"),
        effectors: &["tip"],
    },
];

/// The built-in rig called `name`.
#[must_use]
pub fn builtin(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

pub use crate::kinematics::builtin::generate;

/// The glTF text of a generated rig, as written to `assets/`.
#[must_use]
pub fn generate_gltf(name: &str) -> Option<String> {
    let rig = generate(name)?;
    let doc = super::gltf::export::rig_to_gltf(
        &rig,
        "ik-playground built-in rig generator (src/io/builtin.rs)",
    );
    serde_json::to_string_pretty(&doc).ok().map(|s| s + "\n")
}
