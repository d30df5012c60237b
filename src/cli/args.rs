//! Parsers of flag values: each refuses what is not finite or out of range, so that a bad value
//! is a usage error (exit 2) before anything runs.

use glam::DVec3;

/// Largest `--budget-ms` (one minute).
pub const MAX_BUDGET_MS: f64 = 60_000.0;

/// A `--goal EFFECTOR=x,y,z` argument (also `--pole JOINT=x,y,z`).
#[derive(Clone, Debug, PartialEq)]
pub struct GoalArg {
    /// Joint name of the effector.
    pub effector: String,
    /// Target position (world).
    pub position: DVec3,
}

/// Splits `EFFECTOR=a,b,…` into the name and `N` finite numbers (the last `=` separates the
/// name, so names may contain one); `form` names the numbers in messages (`x,y,z`).
fn effector_numbers<const N: usize>(s: &str, form: &str) -> Result<(String, [f64; N]), String> {
    let (name, list) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("expected EFFECTOR={form}, got '{s}'"))?;
    if name.is_empty() {
        return Err(format!(
            "'{s}' names no effector (expected EFFECTOR={form})"
        ));
    }
    let parts: Vec<&str> = list.split(',').collect();
    if parts.len() != N {
        let count = ["", "one", "two", "three", "four"]
            .get(N)
            .copied()
            .unwrap_or("several");
        return Err(format!(
            "'{list}' should be {count} comma-separated numbers {form}"
        ));
    }
    let mut v = [0.0; N];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("'{p}' in '{list}' is not a finite number"))?;
    }
    Ok((name.to_string(), v))
}

/// Parses `EFFECTOR=x,y,z`.
pub fn parse_goal(s: &str) -> Result<GoalArg, String> {
    let (effector, v) = effector_numbers::<3>(s, "x,y,z")?;
    Ok(GoalArg {
        effector,
        position: DVec3::from_array(v),
    })
}

/// A `--rotation EFFECTOR=QX,QY,QZ,QW` argument: the world rotation of the effector's frame
/// (a unit quaternion, x, y, z, w as glTF writes them).
#[derive(Clone, Debug, PartialEq)]
pub struct RotationArg {
    pub effector: String,
    pub rotation: glam::DQuat,
}

/// Parses `EFFECTOR=qx,qy,qz,qw` (normalised; a zero quaternion is refused).
pub fn parse_rotation(s: &str) -> Result<RotationArg, String> {
    let (effector, v) = effector_numbers::<4>(s, "qx,qy,qz,qw")?;
    let q = glam::DQuat::from_array(v);
    let len = q.length();
    if !(len.is_finite() && len > 1e-9) {
        return Err(format!(
            "'{}' is not a rotation (its length is zero)",
            s.rsplit_once('=').map_or(s, |(_, l)| l)
        ));
    }
    Ok(RotationArg {
        effector,
        rotation: q / len,
    })
}

/// A `--chain EFFECTOR=ROOT` argument: the goal on EFFECTOR moves the joints from ROOT down.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChainArg {
    pub effector: String,
    pub root: String,
}

/// Parses `EFFECTOR=ROOT`.
pub fn parse_chain(s: &str) -> Result<ChainArg, String> {
    match s.split_once('=') {
        Some((e, r)) if !e.is_empty() && !r.is_empty() => Ok(ChainArg {
            effector: e.to_string(),
            root: r.to_string(),
        }),
        _ => Err(format!("expected EFFECTOR=ROOT, got '{s}'")),
    }
}

/// A positive, finite number.
fn positive(s: &str, what: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number ({what})"))?;
    if !v.is_finite() || v <= 0.0 {
        return Err(format!("{what} must be a positive, finite number, not {s}"));
    }
    Ok(v)
}

/// `--budget-ms`: positive, at most [`MAX_BUDGET_MS`].
pub fn parse_budget_ms(s: &str) -> Result<f64, String> {
    let v = positive(s, "a time budget in milliseconds")?;
    if v > MAX_BUDGET_MS {
        return Err(format!(
            "{s} ms is more than the largest budget, {MAX_BUDGET_MS} ms"
        ));
    }
    Ok(v)
}

/// A tolerance: positive and finite.
pub fn parse_tolerance(s: &str) -> Result<f64, String> {
    positive(s, "a tolerance")
}

/// A count of at least 1 (cases).
pub fn parse_count(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    if n == 0 {
        return Err("must be at least 1".into());
    }
    Ok(n)
}

/// A count of at least 1 and at most `max` `things` (exit 2 beyond).
fn count_at_most(s: &str, max: usize, things: &str) -> Result<usize, String> {
    let n = parse_count(s)?;
    if n > max {
        return Err(format!("{n} is more than {max}, the most {things} taken"));
    }
    Ok(n)
}

/// The most searches `--searches` may count (the first included).
pub const MAX_SEARCHES: usize = 10_000;

/// `--searches`: at least 1, at most [`MAX_SEARCHES`].
pub fn parse_searches(s: &str) -> Result<usize, String> {
    count_at_most(s, MAX_SEARCHES, "searches")
}

/// The most iterations one search (`--max-iterations`) or one frame (`--iterations`) may take.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// An iteration count: at least 1, at most [`MAX_ITERATIONS`].
pub fn parse_iterations(s: &str) -> Result<usize, String> {
    count_at_most(s, MAX_ITERATIONS, "iterations")
}

/// Image size `WIDTHxHEIGHT`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageSize {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
}

/// Largest side `--size` accepts.
pub const MAX_SIDE: u32 = 16384;

/// Parses `WIDTHxHEIGHT` (e.g. `1280x720`), each side `1..=16384`.
pub fn parse_size(s: &str) -> Result<ImageSize, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, e.g. 1280x720, got '{s}'"))?;
    let side = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("{what} '{v}' is not a whole number (expected WIDTHxHEIGHT)"))?;
        if n == 0 || n > MAX_SIDE {
            return Err(format!("{what} {n} is out of range 1..={MAX_SIDE}"));
        }
        Ok(n)
    };
    Ok(ImageSize {
        width: side(w, "width")?,
        height: side(h, "height")?,
    })
}

/// An image output's format, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Jpeg,
}

/// The format an image output's name asks for: `.png`, `.jpg` or `.jpeg`.
pub fn image_format(path: &std::path::Path) -> Option<ImageFormat> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "png" => Some(ImageFormat::Png),
        "jpg" | "jpeg" => Some(ImageFormat::Jpeg),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(
            parse_size("1280x720"),
            Ok(ImageSize {
                width: 1280,
                height: 720
            })
        );
        assert_eq!(parse_size("64X48").map(|s| s.width), Ok(64));
        for bad in [
            "", "1280", "x720", "0x10", "10x0", "1.5x2", "-3x4", "99999x10", "axb",
        ] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn goals() {
        let g = parse_goal("hand_l=0.5,1.0,-0.25").expect("parses");
        assert_eq!(g.effector, "hand_l");
        assert_eq!(g.position, DVec3::new(0.5, 1.0, -0.25));
        assert_eq!(
            parse_goal("a=b=1,2,3").map(|g| g.effector),
            Ok("a=b".into())
        );
        for bad in [
            "hand",
            "=1,2,3",
            "h=1,2",
            "h=1,2,3,4",
            "h=1,x,3",
            "h=1,inf,3",
            "h=nan,0,0",
        ] {
            assert!(parse_goal(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn numbers_are_finite_and_in_range() {
        assert_eq!(parse_searches("1"), Ok(1));
        assert_eq!(parse_searches("10000"), Ok(MAX_SEARCHES));
        for bad in ["0", "10001", "-1", "x", "2.5"] {
            assert!(parse_searches(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_budget_ms("50"), Ok(50.0));
        assert_eq!(parse_budget_ms("60000"), Ok(60_000.0));
        for bad in ["0", "-5", "nan", "inf", "1e308", "60001", "x", ""] {
            assert!(parse_budget_ms(bad).is_err(), "{bad}");
        }
        assert!(parse_tolerance("1e-6").is_ok());
        for bad in ["0", "-1e-6", "nan", "inf"] {
            assert!(parse_tolerance(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_count("4"), Ok(4));
        assert_eq!(parse_iterations("1000000"), Ok(1_000_000));
        assert!(parse_iterations("1000001").is_err());
        assert!(parse_iterations("18446744073709551615").is_err());
        for bad in ["0", "-1", "1.5", "x"] {
            assert!(parse_count(bad).is_err(), "{bad}");
        }
        let fmt = |s: &str| image_format(std::path::Path::new(s));
        assert_eq!(fmt("a.png"), Some(ImageFormat::Png));
        assert_eq!(fmt("a.JPG"), Some(ImageFormat::Jpeg));
        assert_eq!(fmt("a.bmp"), None);
        assert_eq!(fmt("a"), None);
        assert_eq!(
            parse_chain("hand=shoulder"),
            Ok(ChainArg {
                effector: "hand".into(),
                root: "shoulder".into()
            })
        );
        assert!(parse_chain("hand").is_err());
    }
}
