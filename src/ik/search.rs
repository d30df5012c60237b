//! How a search runs and when it stops: [`Search`] (its budget, [`SearchMode`], whether it
//! continues the last search — [`Start`] — and the observer of its iterations), and
//! [`Progress`], the patience rule of a restarted solve that every method applies alike.

use super::goal::Tolerance;
use super::residual::Residual;

/// How [`Solver::search`](super::Solver::search) decides to stop (besides converging or using
/// up its iterations).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchMode {
    /// Use the whole budget: the per-frame chase (a stalled chase keeps trying next frame).
    Budget,
    /// Stop once no step can lower the cost (a local minimum, or the closest pose to an
    /// unreachable goal).
    Converge,
    /// Also stop after this many iterations that fail to halve the cost: one attempt of a
    /// restarted solve, where a slow search is better abandoned for a fresh start.
    Patience(usize),
}

/// Whether a search continues the solver's last one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Start {
    /// A new search. A method's memory of its earlier iterations (the step rules of `jt`) is
    /// dropped; warm-start values that suit any search from the given pose, such as `lm`'s
    /// damping, are kept ([`Solver::reset`](super::Solver::reset) drops those too).
    #[default]
    Fresh,
    /// The continuation of this solver's last search: the caller passes the pose that search
    /// returned and the same goals, so that a method with a memory carries it on and a search
    /// split over several calls (the window's chase, one call a frame) takes the path of one
    /// longer search. The caller vouches for it; the method still starts afresh when its memory
    /// has nothing to go on (the last search converged, stalled or took no step, or the goal
    /// layout changed).
    Continue,
}

/// One call of [`Solver::search`](super::Solver::search): at most `max_iterations`
/// iterations under `mode`, starting as `start` says, and optionally an observer that sees
/// every iteration.
pub struct Search<'o> {
    pub max_iterations: usize,
    pub mode: SearchMode,
    pub start: Start,
    observer: Option<&'o mut dyn FnMut(&Residual)>,
}

impl std::fmt::Debug for Search<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Search")
            .field("max_iterations", &self.max_iterations)
            .field("mode", &self.mode)
            .field("start", &self.start)
            .field("observed", &self.observer.is_some())
            .finish()
    }
}

impl<'o> Search<'o> {
    /// A fresh search of at most `max_iterations` iterations under `mode`, unobserved.
    #[must_use]
    pub fn new(max_iterations: usize, mode: SearchMode) -> Self {
        Self {
            max_iterations,
            mode,
            start: Start::Fresh,
            observer: None,
        }
    }

    /// A per-frame step: a fresh [`SearchMode::Budget`] search of `iterations` iterations.
    #[must_use]
    pub fn budget(iterations: usize) -> Self {
        Self::new(iterations, SearchMode::Budget)
    }

    /// The same search, starting as `start` says.
    #[must_use]
    pub fn starting(self, start: Start) -> Self {
        Self { start, ..self }
    }

    /// The same search, showing `observer` every iteration: after each one, the residual of
    /// the pose the search would return if it stopped there (its best pose so far, for the
    /// searches that may pass worse ones). It is called exactly once per iteration the report
    /// counts ([`StepReport::iterations`](super::StepReport::iterations)), the last time with
    /// the report's residual.
    #[must_use]
    pub fn observed(self, observer: &'o mut dyn FnMut(&Residual)) -> Self {
        Self {
            observer: Some(observer),
            ..self
        }
    }

    /// Shows the observer (if any) the residual after an iteration: what every
    /// [`Solver::search`](super::Solver::search) calls once per iteration it counts.
    pub fn observe(&mut self, residual: &Residual) {
        if let Some(o) = self.observer.as_mut() {
            o(residual);
        }
    }
}

/// Within this many tolerances of every goal, a [`SearchMode::Patience`] search is not
/// abandoned for slowness: such a search is finishing, however slowly, and a fresh start would
/// have to come that far first. It matters for the linearly converging methods (`jt`, `ccd`)
/// on pose goals; the others rarely come this close without converging.
const NEAR_TOLERANCES: f64 = 10.0;

/// Stops a [`SearchMode::Patience`] search after that many iterations that fail to halve the
/// cost, unless it is within [`NEAR_TOLERANCES`] of the goals.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Progress {
    reference: f64,
    since: usize,
}

impl Progress {
    pub(crate) fn new(cost: f64) -> Self {
        Self {
            reference: cost,
            since: 0,
        }
    }

    /// Records the residual after an iteration; `true` when the search should give up.
    pub(crate) fn stalled(&mut self, res: &Residual, tol: &Tolerance, mode: SearchMode) -> bool {
        let SearchMode::Patience(patience) = mode else {
            return false;
        };
        let cost = res.cost;
        // within a few tolerances the search is finishing, however slowly: a fresh start
        // would have to come this far first (a first-order method's near misses)
        let near = res.position <= NEAR_TOLERANCES * tol.position
            && res.orientation <= NEAR_TOLERANCES * tol.orientation;
        if cost < 0.5 * self.reference || near {
            self.reference = cost;
            self.since = 0;
            false
        } else {
            self.since += 1;
            self.since >= patience
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(position: f64, orientation: f64, cost: f64) -> Residual {
        Residual {
            position,
            orientation,
            cost,
            ..Residual::default()
        }
    }

    /// A slow search is abandoned after `patience` iterations that fail to halve the cost, a
    /// halving starts the count again, and one within a few tolerances is never abandoned for
    /// slowness; the other modes never give up.
    #[test]
    fn patience_spares_a_search_that_is_nearly_there() {
        let tol = Tolerance {
            position: 1e-5,
            orientation: 1e-4,
        };
        let mode = SearchMode::Patience(3);
        let far = residual(1e-2, 1e-2, 1.0);
        let mut p = Progress::new(1.0);
        assert!(!p.stalled(&far, &tol, mode));
        assert!(!p.stalled(&far, &tol, mode));
        // a halving resets the count
        assert!(!p.stalled(&residual(1e-2, 1e-2, 0.4), &tol, mode));
        let far = residual(1e-2, 1e-2, 0.39);
        assert!(!p.stalled(&far, &tol, mode));
        assert!(!p.stalled(&far, &tol, mode));
        assert!(p.stalled(&far, &tol, mode));
        // within NEAR_TOLERANCES of the goals: never abandoned however slow
        let near = residual(
            0.9 * NEAR_TOLERANCES * tol.position,
            0.9 * NEAR_TOLERANCES * tol.orientation,
            1e-9,
        );
        let mut p = Progress::new(1e-9);
        assert!((0..100).all(|_| !p.stalled(&near, &tol, mode)));
        // near in position only is not near
        let half = residual(tol.position, 2.0 * NEAR_TOLERANCES * tol.orientation, 1e-9);
        let mut p = Progress::new(1e-9);
        assert!((0..3).any(|_| p.stalled(&half, &tol, mode)));
        for mode in [SearchMode::Budget, SearchMode::Converge] {
            let mut p = Progress::new(1.0);
            assert!((0..100).all(|_| !p.stalled(&far, &tol, mode)));
        }
    }
}
