//! Numbers as messages show them: at most six significant digits, so that a value such as
//! `1e-320` or `1e300` reads as one short token instead of hundreds of digits.

/// `x` with at most six significant digits: plain decimals for magnitudes from 1e-4 to below
/// 1e6 (trailing zeros dropped), scientific notation (`1.5e-7`) outside them; `NaN`, `inf` and
/// `-inf` as such.
#[must_use]
pub fn short(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-4..1e6).contains(&a) {
        // six significant digits as a decimal, then the trailing zeros dropped
        let decimals = (5 - a.log10().floor() as i32).clamp(0, 9) as usize;
        let s = format!("{x:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        // rounding may have reached 1e6 (999999.5 → 1000000): scientific then
        if s.parse::<f64>().is_ok_and(|v| v.abs() < 1e6) {
            return s;
        }
    }
    // the shortest form that reads back as `x` when it is short enough (`1e-320`, whose
    // nearest double is 9.99989e-321 to six digits), else six digits
    let shortest = format!("{x:e}");
    let digits = shortest
        .split_once('e')
        .map_or(0, |(m, _)| m.chars().filter(char::is_ascii_digit).count());
    if digits <= 6 {
        return shortest;
    }
    let s = format!("{x:.5e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// Several numbers, each as [`short`], separated by `sep`.
#[must_use]
pub fn short_all(xs: &[f64], sep: &str) -> String {
    xs.iter().map(|&x| short(x)).collect::<Vec<_>>().join(sep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_have_at_most_six_significant_digits() {
        let cases = [
            (0.0, "0"),
            (1.0, "1"),
            (-1.0, "-1"),
            (0.5, "0.5"),
            (1.0 / 3.0, "0.333333"),
            (123_456.7, "123457"),
            (999_999.7, "1e6"),
            (1e6, "1e6"),
            (0.0001, "0.0001"),
            (0.00001234, "1.234e-5"),
            (1e-320, "1e-320"),
            (1e300, "1e300"),
            (-2.5e-12, "-2.5e-12"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (1.234_567_89, "1.23457"),
        ];
        for (x, want) in cases {
            assert_eq!(short(x), want, "{x:e}");
        }
        for e in -330..=308 {
            let x = 1.234_567_89 * 10f64.powi(e);
            if x.is_finite() {
                assert!(short(x).len() <= 12, "{x:e} -> {}", short(x));
            }
        }
        assert_eq!(short_all(&[1.0, 0.5, 1e-320], " "), "1 0.5 1e-320");
    }
}
