//! The IK methods by name: one enum for the CLI (`--solver`), the window's panels, the saved
//! session and the race, with each method's description and constructor.

use super::{IkError, Solver, SolverParams};

/// An IK method. Its name (`lm`, …, `two-bone`) is what `--solver` takes and what a session
/// saves.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
// saved as its name, a string in every format (a session keeps `"lm"`)
#[serde(try_from = "String", into = "&'static str")]
#[value(rename_all = "kebab-case")]
pub enum Method {
    /// Levenberg–Marquardt (the default).
    #[default]
    Lm,
    /// Damped least squares.
    Dls,
    /// Jacobian transpose.
    Jt,
    /// Pseudo-inverse by SVD.
    Pinv,
    /// Selectively damped least squares.
    Sdls,
    /// Cyclic coordinate descent.
    Ccd,
    /// Forward and backward reaching.
    Fabrik,
    /// Analytic two-bone IK.
    TwoBone,
}

impl Method {
    /// Every method, the default first (the order of the panels, the race and `--help`).
    pub const ALL: [Self; 8] = [
        Self::Lm,
        Self::Dls,
        Self::Jt,
        Self::Pinv,
        Self::Sdls,
        Self::Ccd,
        Self::Fabrik,
        Self::TwoBone,
    ];

    /// The method's name, as `--solver` takes it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Lm => "lm",
            Self::Dls => "dls",
            Self::Jt => "jt",
            Self::Pinv => "pinv",
            Self::Sdls => "sdls",
            Self::Ccd => "ccd",
            Self::Fabrik => "fabrik",
            Self::TwoBone => "two-bone",
        }
    }

    /// A one-line description (tooltips and `--help`).
    #[must_use]
    pub const fn description(self) -> &'static str {
        match self {
            Self::Lm => "Levenberg–Marquardt: damped least squares with adaptive damping (gain-ratio rule) and a line search; the default",
            Self::Dls => "damped least squares: Jᵀ(JJᵀ + λ²I)⁻¹e with λ growing only near singularities (or fixed)",
            Self::Jt => "Jacobian transpose: descent from Jᵀe, no linear solve; conjugate directions (or steepest descent with Barzilai–Borwein, Dai–Yuan or the linear model's step lengths)",
            Self::Pinv => "pseudo-inverse by SVD with a singular-value cut-off; optional null-space secondary task",
            Self::Sdls => "selectively damped least squares (Buss & Kim 2005): each singular direction clamped on its own, the clamps lifted next to a solution; a non-monotone line search",
            Self::Ccd => "cyclic coordinate descent: one joint at a time, tip to root, each rotated to its best",
            Self::Fabrik => "FABRIK: forward and backward reaching along the chain's positions (position goals only)",
            Self::TwoBone => "analytic two-bone IK (the lecture's direct IK): both elbow solutions, with a pole vector",
        }
    }

    /// The method's solver with its default settings.
    #[must_use]
    pub fn solver(self) -> Box<dyn Solver> {
        SolverParams::default().build(self)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl From<Method> for &'static str {
    fn from(m: Method) -> Self {
        m.name()
    }
}

impl From<Method> for String {
    fn from(m: Method) -> Self {
        m.name().to_string()
    }
}

impl TryFrom<String> for Method {
    type Error = IkError;

    fn try_from(s: String) -> Result<Self, IkError> {
        s.parse()
    }
}

impl std::str::FromStr for Method {
    type Err = IkError;

    fn from_str(s: &str) -> Result<Self, IkError> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| IkError::UnknownSolver(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::Method;
    use clap::ValueEnum;

    /// The names agree everywhere: `name`, `FromStr`, serde, clap, and each solver's own.
    #[test]
    fn every_name_round_trips() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
            assert_eq!(
                serde_json::to_string(&m).expect("serialises"),
                format!("\"{}\"", m.name())
            );
            let v = m.to_possible_value().expect("a clap value");
            assert_eq!(v.get_name(), m.name());
            assert_eq!(m.solver().name(), m.name());
            assert!(!m.description().is_empty());
        }
        assert_eq!(Method::value_variants(), &Method::ALL);
        assert!("magic".parse::<Method>().is_err());
    }
}
