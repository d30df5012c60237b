//! What the window measures of itself: the status bar's figures and our own per-frame CPU time,
//! logged as a median every 60 frames (what `.ci/xvfb-smoke.sh` reports).

use std::time::Instant;

/// What the status bar shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub residual_mm: f64,
    pub iterations: usize,
    pub ik_us: f64,
    pub frame_cpu_ms: f64,
    pub fps: f64,
    pub converged: bool,
    pub stalled: bool,
    pub playing: bool,
    /// Of `frame_cpu_ms`: building the scene, uploading it and submitting the GPU work.
    pub paint_ms: f64,
    /// After `frame_cpu_ms`: the state dump (only with `--dump-state`).
    pub dump_ms: f64,
    /// Of `frame_cpu_ms`: the solver lab (its analyses, and building its windows).
    pub lab_ms: f64,
    /// While a goal is Ctrl-dragged: the grid step it snaps to.
    pub snap: Option<f64>,
}

/// Frame timing: the frame rate, and our own CPU time per frame for the periodic log line.
#[derive(Debug, Default)]
pub struct Telemetry {
    /// Frames drawn so far.
    pub frame_number: u64,
    /// When the last frame began (for the frame rate).
    last_frame: Option<Instant>,
    /// When the process started (to log the time to the first frame once).
    launched: Option<Instant>,
    /// CPU ms of our own work in recent frames.
    recent_cpu_ms: Vec<f64>,
    /// Of it, the solver lab's (its analyses and windows).
    recent_lab_ms: Vec<f64>,
}

impl Telemetry {
    /// Timing for a process launched at `launched` (if known).
    #[must_use]
    pub fn new(launched: Option<Instant>) -> Self {
        Self {
            launched,
            recent_cpu_ms: Vec::with_capacity(60),
            recent_lab_ms: Vec::with_capacity(60),
            ..Self::default()
        }
    }

    /// A frame begins at `t0`: counts it and updates the frame rate in `stats`.
    pub fn begin(&mut self, t0: Instant, stats: &mut Stats) {
        self.frame_number += 1;
        if let Some(prev) = self.last_frame.replace(t0) {
            let dt = t0.duration_since(prev).as_secs_f64();
            if dt > 0.0 {
                stats.fps = 0.9 * stats.fps + 0.1 / dt;
            }
        }
    }

    /// A frame ended with `stats`: logs the time to the first frame once, and every 60 frames
    /// the median and 95th percentile of our CPU time.
    pub fn end(&mut self, stats: &Stats) {
        if let Some(launched) = self.launched.take() {
            log::info!(
                "first frame drawn {:.0} ms after launch",
                launched.elapsed().as_secs_f64() * 1e3
            );
        }
        self.recent_cpu_ms.push(stats.frame_cpu_ms);
        self.recent_lab_ms.push(stats.lab_ms);
        log::debug!(
            "frame {}: {:.3} ms (paint {:.3}, dump {:.3}, IK {:.1} µs)",
            self.frame_number,
            stats.frame_cpu_ms,
            stats.paint_ms,
            stats.dump_ms,
            stats.ik_us
        );
        if self.recent_cpu_ms.len() == 60 {
            self.recent_cpu_ms.sort_by(f64::total_cmp);
            self.recent_lab_ms.sort_by(f64::total_cmp);
            log::info!(
                "frame CPU (our work: input, IK, FK, upload, UI build) over 60 frames: median {:.3} ms, p95 {:.3} ms; last IK {:.1} µs; of it the solver lab's views: median {:.3} ms",
                self.recent_cpu_ms[30],
                self.recent_cpu_ms[57],
                stats.ik_us,
                self.recent_lab_ms[30]
            );
            self.recent_cpu_ms.clear();
            self.recent_lab_ms.clear();
        }
    }
}
