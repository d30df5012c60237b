//! The session: what one run of the window leaves for the next (the rig, its pose, locks and
//! goals, the camera, the view and the solver settings), read back field by field: a field that
//! does not fit the rig or is out of range is dropped, and the message says which, so nothing
//! invalid is shown, kept or saved back.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::{GoalEntry, SavedSettings, SolverSettings};
use crate::ik;
use crate::kinematics::{forward_kinematics, Rig};
use crate::render::Camera;

/// The key of the session in eframe's storage.
pub const SESSION_KEY: &str = "ik-playground.session";

/// What a session leaves for the next one. (The panel layout is egui's own memory, which eframe
/// persists too.)
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Session {
    pub file: Option<PathBuf>,
    pub builtin: Option<String>,
    pub q: Vec<f64>,
    pub locked: Vec<bool>,
    pub goals: Vec<GoalEntry>,
    pub camera: Option<Camera>,
    pub settings: Option<SavedSettings>,
    /// Mesh / skeleton / both / x-ray.
    pub view: Option<crate::render::ViewMode>,
}

/// The saved session, if there is one, and what is wrong with the storage if it could not be
/// read (`app_file` is eframe's storage file, to tell "no session yet" from "a garbled file").
#[must_use]
pub fn read_session(
    storage: Option<&dyn eframe::Storage>,
    app_file: Option<&Path>,
) -> (Option<Session>, Option<String>) {
    let text = storage.and_then(|s| s.get_string(SESSION_KEY));
    match text {
        Some(text) => match ron::from_str::<Session>(&text) {
            Ok(s) => (Some(s), None),
            Err(e) => (
                None,
                Some(format!(
                    "the saved session could not be read ({}); starting with the defaults",
                    one_line(&e.to_string())
                )),
            ),
        },
        None => {
            // eframe drops a storage file it cannot parse without a word: say so
            let garbled = app_file
                .and_then(|p| std::fs::metadata(p).ok())
                .is_some_and(|m| m.is_file() && m.len() > 0)
                && storage.is_none_or(|s| s.get_string(super::window_files::RECENT_KEY).is_none());
            let msg = garbled.then(|| {
                format!(
                    "the saved session in {} could not be read (the file is garbled or \
                     truncated); starting with the defaults",
                    app_file.map_or_else(String::new, |p| p.display().to_string())
                )
            });
            (None, msg)
        }
    }
}

fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// The fields of a session that fit a rig; the others are `None`, named in `dropped`.
#[derive(Debug, Default)]
pub struct Checked {
    pub q: Option<Vec<f64>>,
    pub locked: Option<Vec<bool>>,
    pub goals: Option<Vec<GoalEntry>>,
    pub camera: Option<Camera>,
    pub settings: Option<SolverSettings>,
    /// What was dropped and why, one phrase each.
    pub dropped: Vec<String>,
}

/// How far from the rig a saved goal or posed joint may be, in multiples of the rig's size.
const REACH_FACTOR: f64 = 1e3;

/// The centre and radius of the rig at rest (its joints' origins).
fn rest_extent(rig: &Rig) -> (DVec3, f64) {
    let mut world = Vec::new();
    forward_kinematics(rig, &rig.rest_pose(), &mut world);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for w in &world {
        lo = lo.min(w.translation);
        hi = hi.max(w.translation);
    }
    if world.is_empty() || !(lo.is_finite() && hi.is_finite()) {
        return (DVec3::ZERO, 1.0);
    }
    (0.5 * (lo + hi), 0.5 * (hi - lo).length())
}

/// Checks each field of `s` against `rig` (see [`Checked`]).
#[must_use]
pub fn check(s: &Session, rig: &Rig) -> Checked {
    let mut out = Checked::default();
    let (centre, radius) = rest_extent(rig);
    let reach = REACH_FACTOR * (radius + 1.0);
    let near = |p: DVec3| p.is_finite() && (p - centre).length() <= reach;

    if !s.q.is_empty() {
        match check_pose(rig, &s.q, &near) {
            Ok(()) => out.q = Some(s.q.clone()),
            Err(why) => out.dropped.push(format!("the pose ({why})")),
        }
    }
    if !s.locked.is_empty() {
        if s.locked.len() == rig.len() {
            out.locked = Some(s.locked.clone());
        } else {
            out.dropped.push(format!(
                "the locks ({} for {} joints)",
                s.locked.len(),
                rig.len()
            ));
        }
    }
    let mut goals = Vec::with_capacity(s.goals.len());
    let mut bad_goals = Vec::new();
    for (k, g) in s.goals.iter().enumerate() {
        match check_goal(g, rig, &near) {
            Ok(g) => goals.push(g),
            Err(why) => bad_goals.push(format!("goal {k} ({why})")),
        }
    }
    if bad_goals.is_empty() {
        if !s.goals.is_empty() {
            out.goals = Some(goals);
        }
    } else {
        // the goals are kept or dropped together: they were set up as a whole
        out.dropped
            .push(format!("the goals: {}", bad_goals.join(", ")));
    }
    if let Some(c) = s.camera {
        match c.check() {
            Ok(()) => out.camera = Some(c),
            Err(why) => out.dropped.push(format!("the camera ({why})")),
        }
    }
    if let Some(saved) = &s.settings {
        let settings = SolverSettings::from_saved(saved).map_err(|e| e.to_string());
        match settings.and_then(|s| check_settings(&s).map(|()| s)) {
            Ok(settings) => out.settings = Some(settings),
            Err(why) => out.dropped.push(format!("the solver settings ({why})")),
        }
    }
    out
}

fn check_pose(rig: &Rig, q: &[f64], near: &dyn Fn(DVec3) -> bool) -> Result<(), String> {
    rig.check_pose(q).map_err(|e| e.to_string())?;
    let mut projected = q.to_vec();
    ik::limits::project(rig, &mut projected);
    if let Some(i) = q
        .iter()
        .zip(&projected)
        .position(|(a, b)| (a - b).abs() > 1e-9 * (1.0 + a.abs()))
    {
        return Err(format!(
            "{} = {} is outside its limits",
            rig.dof_names().get(i).map_or("?", String::as_str),
            q[i]
        ));
    }
    let mut world = Vec::new();
    forward_kinematics(rig, q, &mut world);
    if let Some(j) = world.iter().position(|w| !near(w.translation)) {
        return Err(format!(
            "it puts {} out of sight of the rig",
            rig.joint(j).name.escape_debug()
        ));
    }
    Ok(())
}

fn check_goal(g: &GoalEntry, rig: &Rig, near: &dyn Fn(DVec3) -> bool) -> Result<GoalEntry, String> {
    let n = rig.len();
    if g.effector >= n {
        return Err(format!("joint {} does not exist", g.effector));
    }
    if g.root.is_some_and(|r| r >= n) {
        return Err("its chain root does not exist".into());
    }
    if !near(g.position) {
        return Err("its position is not finite or far out of sight".into());
    }
    let norm = g.orientation.length();
    if !(norm.is_finite() && (norm - 1.0).abs() < 1e-3) {
        return Err("its orientation is not a rotation".into());
    }
    if !(g.weight.is_finite() && g.weight > 0.0) {
        return Err(format!("weight {} is not positive", g.weight));
    }
    if g.priority > ik::MAX_PRIORITY {
        return Err(format!(
            "priority {} is above {}",
            g.priority,
            ik::MAX_PRIORITY
        ));
    }
    let mut g = *g;
    g.orientation = g.orientation.normalize();
    Ok(g)
}

fn check_settings(s: &SolverSettings) -> Result<(), String> {
    if !(1..=super::panels::solver::MAX_ITERATIONS_PER_FRAME).contains(&s.iterations_per_frame) {
        return Err(format!("{} iterations per frame", s.iterations_per_frame));
    }
    if !(s.tolerance_mm.is_finite() && s.tolerance_mm > 0.0 && s.tolerance_mm <= 1e3) {
        return Err(format!("tolerance {} mm", s.tolerance_mm));
    }
    s.params.check()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::builtin;

    fn rig(name: &str) -> Rig {
        let b = builtin::builtin(name).expect("built-in");
        crate::io::load_rig_from_slice(b.gltf.as_bytes(), None, name)
            .expect("loads")
            .rig
    }

    #[test]
    fn out_of_range_fields_are_dropped_and_named() {
        let rig = rig("planar2");
        let good = Session {
            q: vec![0.1, 0.2],
            camera: Some(Camera::default()),
            settings: Some(SolverSettings::default().saved()),
            ..Session::default()
        };
        let c = check(&good, &rig);
        assert!(c.dropped.is_empty(), "{:?}", c.dropped);
        assert!(c.q.is_some() && c.camera.is_some() && c.settings.is_some());

        let far = Camera {
            distance: 1e30,
            ..Camera::default()
        };
        let nan_pitch = Camera {
            pitch: f32::NAN,
            ..Camera::default()
        };
        let no_fov = Camera {
            fov_y: 0.0,
            ..Camera::default()
        };
        for (cam, what) in [(far, "distance"), (nan_pitch, "pitch"), (no_fov, "field")] {
            let s = Session {
                camera: Some(cam),
                ..Session::default()
            };
            let c = check(&s, &rig);
            assert!(c.camera.is_none(), "{what}");
            assert!(c.dropped[0].contains(what), "{what}: {:?}", c.dropped);
        }
        for q in [vec![1e308, 0.0], vec![f64::NAN, 0.0], vec![0.0]] {
            let s = Session {
                q,
                ..Session::default()
            };
            let c = check(&s, &rig);
            assert!(
                c.q.is_none() && c.dropped[0].starts_with("the pose"),
                "{:?}",
                c.dropped
            );
        }
        let settings = SolverSettings {
            tolerance_mm: f64::NAN,
            ..SolverSettings::default()
        };
        let s = Session {
            settings: Some(settings.saved()),
            ..Session::default()
        };
        assert!(check(&s, &rig).settings.is_none());
        // a method this version does not know: the settings are dropped and said, the rest of
        // the session is read
        let mut text = ron::to_string(&Session {
            q: vec![0.1, 0.2],
            settings: Some(SolverSettings::default().saved()),
            ..Session::default()
        })
        .expect("serialises");
        assert!(text.contains("\"lm\""), "{text}");
        let back: Session = ron::from_str(&text).expect("reads back");
        assert_eq!(
            back.settings,
            Some(SolverSettings::default().saved()),
            "{text}"
        );
        text = text.replace("\"lm\"", "\"magic\"");
        let s: Session = ron::from_str(&text).expect("the session still reads");
        let c = check(&s, &rig);
        assert!(c.settings.is_none() && c.q.is_some());
        assert!(
            c.dropped
                .iter()
                .any(|d| d.contains("solver settings") && d.contains("magic")),
            "{:?}",
            c.dropped
        );
    }

    #[test]
    fn garbled_sessions_are_reported() {
        struct Mem(Option<String>);
        impl eframe::Storage for Mem {
            fn get_string(&self, key: &str) -> Option<String> {
                (key == SESSION_KEY).then(|| self.0.clone()).flatten()
            }
            fn set_string(&mut self, _: &str, _: String) {}
            fn remove_string(&mut self, _: &str) {}
            fn flush(&mut self) {}
        }
        let (s, msg) = read_session(Some(&Mem(Some("(file: Some(\"x".into()))), None);
        assert!(s.is_none());
        assert!(msg.expect("a message").contains("could not be read"));
        let (s, msg) = read_session(Some(&Mem(None)), None);
        assert!(
            s.is_none() && msg.is_none(),
            "no session yet is not an error"
        );
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("app.ron");
        std::fs::write(&file, "{\"ik-playground.session\": \"(fi").expect("write");
        let (_, msg) = read_session(Some(&Mem(None)), Some(&file));
        assert!(msg.expect("a message").contains("garbled"));
    }
}
