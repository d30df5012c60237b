//! The two sweep methods, CCD and FABRIK, as the cases they share take them (those cases are
//! in `ik::sweep`'s tests, each run for both).

use crate::ik::{Ccd, Fabrik, Solver};

/// A sweep method: its name, and its solver with and without extrapolation along the
/// iterations.
#[derive(Clone, Copy)]
pub struct SweepMethod {
    pub name: &'static str,
    /// The default solver (extrapolating).
    pub make: fn() -> Box<dyn Solver>,
    /// The solver without extrapolation.
    pub plain: fn() -> Box<dyn Solver>,
}

impl SweepMethod {
    /// A fresh default solver.
    pub fn solver(&self) -> Box<dyn Solver> {
        (self.make)()
    }
}

pub const CCD: SweepMethod = SweepMethod {
    name: "ccd",
    make: || Box::new(Ccd::default()),
    plain: || {
        let mut s = Ccd::default();
        s.extrapolate = false;
        Box::new(s)
    },
};

pub const FABRIK: SweepMethod = SweepMethod {
    name: "fabrik",
    make: || Box::new(Fabrik::default()),
    plain: || {
        let mut s = Fabrik::default();
        s.extrapolate = false;
        Box::new(s)
    },
};

/// Both sweep methods, for the cases they share.
pub const SWEEP_METHODS: [SweepMethod; 2] = [CCD, FABRIK];
