//! Headless subcommands, one file each: `info`, `bench` and `track`, `solve`, `screenshot`. They
//! share the library's core with the app.
//!
//! Exit codes: 0 success, 1 error (one line on stderr naming the file and the problem), 2 usage
//! error (a flag that is missing, unknown or out of range).

pub mod args;
mod bench;
mod export;
mod info;
#[cfg(feature = "gui")]
mod screenshot;
mod solve;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

pub use args::{parse_goal, GoalArg};
pub use bench::{BenchArgs, TrackArgs};
pub use export::ExportArgs;
pub use info::InfoArgs;
#[cfg(feature = "gui")]
pub use screenshot::ScreenshotArgs;
pub use solve::SolveArgs;

use crate::ik::{DefaultGoal, Goal};
use crate::io::{Opened, RigFile};

/// Command line of `ik-playground`.
#[derive(Debug, Parser)]
#[command(
    name = "ik-playground",
    version,
    about = "Inverse-kinematics playground: rigs from glTF, numeric IK, benchmarks"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// A rig to open in the window (.gltf, .glb, .vrm or a robot's .urdf), or a built-in rig's
    /// name.
    pub rig: Option<PathBuf>,
    /// Window mode: write a JSON dump of the app state (pose, goals, effectors and where the
    /// goals are on screen) to this file whenever it changes — for scripted tests.
    #[arg(long, value_name = "PATH")]
    pub dump_state: Option<PathBuf>,
    /// A folder that files' references (glTF buffers and images, a bench file's chain) may reach
    /// besides the file's own folder (repeatable). Never needed for self-contained files.
    #[arg(long = "allow-dir", value_name = "DIR", global = true)]
    pub allow_dirs: Vec<PathBuf>,
    /// A folder holding ROS packages (repeatable), searched for a URDF's `package://NAME/…`
    /// meshes (a folder named NAME, or one whose package.xml names it), before the URDF's own
    /// ancestors; its files may be read. `ROS_PACKAGE_PATH`'s entries are searched too.
    #[arg(long = "package-path", value_name = "DIR", global = true)]
    pub package_paths: Vec<PathBuf>,
}

impl Cli {
    /// The folders files' references may reach besides their own: `--package-path` folders
    /// (searched for packages first), then `--allow-dir` folders.
    #[must_use]
    pub fn allowed_folders(&self) -> Vec<PathBuf> {
        self.package_paths
            .iter()
            .chain(&self.allow_dirs)
            .cloned()
            .collect()
    }
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Describe a rig: joints, kinds, axes, limits, DOFs, skins and candidate effectors.
    Info(InfoArgs),
    /// Solve every case of an ik-bench/1 targets file from its seed.
    Bench(BenchArgs),
    /// Run the per-frame chase of an ik-bench-track/1 file.
    Track(TrackArgs),
    /// Solve towards --goal targets and write the posed rig (glTF / GLB), and the pose as JSON.
    Solve(SolveArgs),
    /// Render a rig (solved towards --goal targets, if any) to a PNG or JPEG, headless.
    #[cfg(feature = "gui")]
    Screenshot(ScreenshotArgs),
    /// Write a rig as glTF: a robot with its meshes, or (--joints-only) an ik-bench/1 chain.
    Export(ExportArgs),
}

/// A usage error found after parsing (exit 2, like clap's own).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Runs a subcommand; `allowed` are the `--allow-dir` folders.
pub fn run(command: Command, allowed: &[PathBuf]) -> Result<()> {
    match command {
        Command::Info(a) => info::run(&a, allowed),
        Command::Bench(a) => bench::run_bench(&a, allowed),
        Command::Track(a) => bench::run_track(&a, allowed),
        Command::Solve(a) => solve::run(&a, allowed),
        Command::Export(a) => export::run(&a, allowed),
        #[cfg(feature = "gui")]
        Command::Screenshot(a) => screenshot::run(&a, allowed),
    }
}

/// Opens a RIG argument through [`crate::io::open`]: a file, or (when no such file exists) a
/// built-in rig by name.
pub fn open_rig(path: &Path, allowed: &[PathBuf]) -> Result<Opened> {
    Ok(crate::io::open(
        path,
        &crate::io::Rules {
            allowed,
            ..crate::io::Rules::default()
        },
    )?)
}

/// The goals of `--goal` and `--pole` arguments on a rig, as the window makes them: each
/// `--goal` on its effector's grabbed point, moving the chain of the effector's default goal
/// (or, for an effector without one, the whole body above it), unless `--chain EFFECTOR=ROOT`
/// or `--whole-body` say otherwise; each `--pole` one priority level below, turning its limb.
pub fn goals_for(
    rf: &RigFile,
    defaults: &[DefaultGoal],
    asked: &AskedGoals<'_>,
    label: &str,
) -> Result<Vec<Goal>> {
    let AskedGoals {
        goals,
        poles,
        chains,
        rotations,
        whole_body,
    } = *asked;
    let rig = &rf.rig;
    let find = |name: &str, flag: &str| {
        rig.find(name)
            .with_context(|| format!("{flag}: {label} has no joint '{}'", name.escape_debug()))
    };
    for c in chains {
        if !goals.iter().any(|g| g.effector == c.effector) {
            return Err(UsageError(format!(
                "--chain {}={}: there is no --goal on '{}'",
                c.effector, c.root, c.effector
            ))
            .into());
        }
    }
    for r in rotations {
        if !goals.iter().any(|g| g.effector == r.effector) {
            return Err(UsageError(format!(
                "--rotation {}=…: there is no --goal on '{}'",
                r.effector, r.effector
            ))
            .into());
        }
    }
    let mut out = Vec::with_capacity(goals.len() + poles.len());
    for g in goals {
        let e = find(&g.effector, "--goal")?;
        let root = match chains.iter().rev().find(|c| c.effector == g.effector) {
            Some(c) => {
                let r = find(&c.root, "--chain")?;
                anyhow::ensure!(
                    rig.is_ancestor_or_self(r, e),
                    "--chain {}={}: '{}' is not above '{}' in {label}",
                    c.effector,
                    c.root,
                    c.root.escape_debug(),
                    c.effector.escape_debug()
                );
                Some(r)
            }
            None if whole_body => None,
            None => defaults
                .iter()
                .find(|d| d.effector == e)
                .map(|d| d.chain_root),
        };
        let point = crate::ik::body::grab_point(rig, &rf.hints, e);
        let goal = match rotations.iter().rev().find(|r| r.effector == g.effector) {
            Some(r) => Goal::pose(e, g.position, r.rotation),
            None => Goal::position(e, g.position),
        };
        out.push(goal.with_point(point).with_root(root));
    }
    for p in poles {
        let j = find(&p.effector, "--pole")?;
        out.push(Goal::pole(j, p.position).with_root(crate::ik::limb_root(rig, j, &[])));
    }
    Ok(out)
}

/// The goals a command line asks for: `--goal`, `--pole`, `--chain`, `--rotation` and
/// `--whole-body`.
#[derive(Clone, Copy, Debug, Default)]
pub struct AskedGoals<'a> {
    pub goals: &'a [GoalArg],
    pub poles: &'a [GoalArg],
    pub chains: &'a [args::ChainArg],
    pub rotations: &'a [args::RotationArg],
    pub whole_body: bool,
}

/// The median, or `None` for no values.
fn median(v: &[f64]) -> Option<f64> {
    percentile(v, 50.0)
}

/// The `p`-th percentile (linear between ranks), or `None` for no values.
fn percentile(v: &[f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = p / 100.0 * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(s[lo] + (s[hi] - s[lo]) * (pos - lo as f64))
}

/// A figure for a summary line, `-` when there is none.
fn figure(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

/// Whether a window's RIG argument names something to open: a file (or anything there, which
/// the window then says it cannot read) or a built-in rig; else it is a usage error (a mistyped
/// subcommand, most likely).
pub fn check_window_rig(rig: Option<&Path>) -> Result<()> {
    let Some(p) = rig else { return Ok(()) };
    let builtin = p.to_str().and_then(crate::io::builtin::builtin).is_some();
    if builtin || std::fs::symlink_metadata(p).is_ok() {
        return Ok(());
    }
    let names: Vec<&str> = crate::io::builtin::BUILTINS
        .iter()
        .map(|b| b.name)
        .collect();
    Err(UsageError(format!(
        "'{}' is no file, no built-in rig ({}) and no subcommand (info, bench, track, solve, \
         screenshot); see --help",
        p.display(),
        names.join(", ")
    ))
    .into())
}

/// Opens the interactive window on `rig` (or the default built-in rig).
#[cfg(feature = "gui")]
pub fn open_window(
    rig: Option<&Path>,
    dump_state: Option<&Path>,
    allowed: &[PathBuf],
    launched: Instant,
) -> Result<()> {
    crate::app::run_window(crate::app::AppOptions {
        rig: rig.map(Path::to_path_buf),
        dump_state: dump_state.map(Path::to_path_buf),
        allowed_dirs: allowed.to_vec(),
        launched: Some(launched),
        in_window_dialogs: std::env::var_os("IK_PLAYGROUND_IN_WINDOW_DIALOGS")
            .is_some_and(|v| v == "1"),
    })
}

/// Without the `gui` feature there is no window.
#[cfg(not(feature = "gui"))]
pub fn open_window(
    _rig: Option<&Path>,
    _dump_state: Option<&Path>,
    _allowed: &[PathBuf],
    _launched: Instant,
) -> Result<()> {
    anyhow::bail!(
        "this build has no window (built without the `gui` feature); run a subcommand (see --help)"
    )
}

/// Says each of a loaded file's warnings on stderr, one line each (`info` shows them in its
/// own output instead).
pub(super) fn tell_warnings(warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {}", escaped(w));
    }
}

/// `c`, or its escape when it is a control character.
fn escaped_char(c: char) -> Vec<char> {
    if c.is_control() {
        c.escape_debug().collect()
    } else {
        vec![c]
    }
}

/// `text` with its control characters escaped, whole (for paths).
pub(super) fn escaped(text: &str) -> String {
    text.chars().flat_map(escaped_char).collect()
}

/// The most characters a name takes in text output (the name column of `info`'s tables
/// included): a longer one is cut to its first `MAX_NAME_CHARS - 1` characters and an ellipsis
/// (JSON outputs keep every name whole).
pub(super) const MAX_NAME_CHARS: usize = 64;

/// A name as text outputs and tables show it: its control characters escaped (a name cannot
/// move the terminal's cursor), and at most [`MAX_NAME_CHARS`] characters, a longer one ending in `…`.
pub(super) fn printable(name: &str) -> String {
    let whole: usize = name.chars().map(|c| escaped_char(c).len()).sum();
    let room = if whole <= MAX_NAME_CHARS {
        whole
    } else {
        MAX_NAME_CHARS - 1
    };
    let mut out = String::new();
    let mut count = 0;
    for p in name.chars().map(escaped_char) {
        // an escape is never cut in two
        if count + p.len() > room {
            break;
        }
        count += p.len();
        out.extend(p);
    }
    if whole > room {
        out.push('…');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_of_no_values_say_so() {
        assert_eq!(median(&[]), None);
        assert_eq!(figure(median(&[]), 1), "-");
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[1.0, 2.0]), Some(1.5));
        assert_eq!(percentile(&[1.0, 2.0, 3.0], 100.0), Some(3.0));
    }

    #[test]
    fn names_of_any_length_are_shown_escaped_and_at_most_so_long() {
        assert_eq!(printable("elbow_l"), "elbow_l");
        assert_eq!(printable("a\u{1b}[2J"), "a\\u{1b}[2J");
        let exact = "n".repeat(MAX_NAME_CHARS);
        assert_eq!(printable(&exact), exact);
        let long = "é".repeat(70_000);
        let shown = printable(&long);
        assert_eq!(shown.chars().count(), MAX_NAME_CHARS);
        assert!(shown.ends_with('…') && shown.starts_with("éé"), "{shown}");
        // an escape is never cut in two
        let escapes = "\u{7}".repeat(100);
        let shown = printable(&escapes);
        assert!(shown.chars().count() <= MAX_NAME_CHARS, "{shown}");
        assert!(shown.ends_with("}…"), "{shown}");
        assert_eq!(escaped(&escapes).chars().count(), 500);
    }
}
