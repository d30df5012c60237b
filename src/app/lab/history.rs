//! The live residual history: the chase's residual per iteration, for the plot.

use std::collections::VecDeque;

/// Iterations the live residual plot keeps.
pub const HISTORY_LEN: usize = 600;

/// The chase's residual (largest position error, mm) per iteration, the last
/// [`HISTORY_LEN`] iterations.
#[derive(Clone, Debug, Default)]
pub struct ResidualHistory {
    points: VecDeque<[f64; 2]>,
    /// Iterations recorded since the history was cleared (the x of the next point).
    next: u64,
}

impl ResidualHistory {
    /// Records one iteration's residual.
    pub fn push(&mut self, residual_mm: f64) {
        if self.points.len() == HISTORY_LEN {
            self.points.pop_front();
        }
        self.next += 1;
        self.points.push_back([self.next as f64, residual_mm]);
    }

    /// Forgets everything (a new rig).
    pub fn clear(&mut self) {
        self.points.clear();
        self.next = 0;
    }

    /// (iteration, residual mm), oldest first.
    pub fn points(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.points.iter().copied()
    }

    /// Number of points kept.
    #[must_use]
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether nothing was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The latest residual (mm).
    #[must_use]
    pub fn last(&self) -> Option<f64> {
        self.points.back().map(|p| p[1])
    }

    /// Iterations recorded since the last clear.
    #[must_use]
    pub fn total_iterations(&self) -> u64 {
        self.next
    }
}
