//! Numbers as a person reads them: on screen, in Markdown tables, chart labels and the report.
//! (Files meant for programs — CSV, JSON, dumps — keep every digit, written shortest
//! round-trip, so that they read back to the same bits.)
//!
//! One place decides, so that no message prints float noise such as `3.9999999999999996e-5`
//! (a length that went through a unit conversion) or `-0.000000` (a tiny negative rounded),
//! and so that a number too large for fixed notation never prints a thousand digits.

/// Significant digits that survive arithmetic on values read from files or scenes: a product
/// or quotient of a few such values is off by a few ulps (16–17 digits), never at 12.
const HUMAN_DIGITS: usize = 12;

/// Fixed notation from [`FIXED_FROM`] up to this magnitude; exponent notation outside it.
const FIXED_BELOW: f64 = 1e6;
/// Below this magnitude fixed notation would lead with three zeros or more.
const FIXED_FROM: f64 = 1e-3;

/// `v` as a setting or input reads: the shortest text of `v` rounded to 12 significant digits,
/// in fixed notation from 1e-3 to 1e6 and exponent notation outside (`0.01`, `4e-5`, `2.5`,
/// `1e9`). Non-finite values print as `inf`, `-inf`, `NaN`.
pub fn human(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let rounded: f64 = format!("{:.*e}", HUMAN_DIGITS - 1, v)
        .parse()
        .expect("a formatted float parses");
    let magnitude = rounded.abs();
    if (FIXED_FROM..FIXED_BELOW).contains(&magnitude) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

/// `v` to `digits` significant digits without trailing zeros (`0.0123`, `1.5e7`); exponent
/// notation outside 1e-3 to 1e6; a value that rounds to zero is `0`, never `-0`.
pub fn sig(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return human(v);
    }
    let digits = digits.max(1);
    let magnitude = v.abs().log10().floor() as i32;
    if !(-3..6).contains(&magnitude) {
        let t = format!("{:.*e}", digits - 1, v);
        return trim_mantissa(&t);
    }
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    let t = format!("{v:.decimals$}");
    let t = if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    };
    unsigned_zero(t)
}

/// `v` with `decimals` decimals (a table column of like numbers), `-` when not finite; a value
/// that rounds to zero prints without a sign, and one too large for fixed notation (≥ 1e6 in
/// magnitude) in exponent notation, so that neither `-0.000000` nor a thousand digits appear.
pub fn fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    if v.abs() >= FIXED_BELOW {
        return trim_mantissa(&format!("{:.*e}", decimals.min(6), v));
    }
    unsigned_zero(format!("{v:.decimals$}"))
}

/// `n noun` or `n nouns`: "1 run", "3 seeds".
pub fn count(n: usize, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

/// `-0.000` → `0.000`: a minus sign in front of digits that are all zero says nothing true.
fn unsigned_zero(t: String) -> String {
    match t.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|c| c == b'0' || c == b'.') => rest.to_string(),
        _ => t,
    }
}

/// `1.500e7` → `1.5e7`: trailing zeros of an exponent form's mantissa.
fn trim_mantissa(t: &str) -> String {
    match t.split_once('e') {
        Some((m, e)) if m.contains('.') => {
            format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => t.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_noise_and_negative_zeros_never_print() {
        assert_eq!(human(2e-6 * 20.0), "4e-5");
        assert_eq!(human(3.9999999999999996e-5), "4e-5");
        assert_eq!(human(0.1 * 0.1), "0.01");
        assert_eq!(human(0.010000000000000002), "0.01");
        assert_eq!(human(1e-7), "1e-7");
        assert_eq!(human(2.5), "2.5");
        assert_eq!(human(50.0), "50");
        assert_eq!(human(6.945862771570726e-4), "6.94586277157e-4");
        assert_eq!(human(1e-4), "1e-4");
        assert_eq!(human(0.0025), "0.0025");
        assert_eq!(human(1.8e19), "1.8e19");
        assert_eq!(human(-0.0), "0");
        assert_eq!(fixed(-1e-7, 6), "0.000000");
        assert_eq!(fixed(-0.0, 4), "0.0000");
        assert_eq!(fixed(-0.25, 2), "-0.25");
        assert_eq!(fixed(f64::NAN, 4), "-");
        // A huge value (a random binary read as numbers) stays short.
        assert_eq!(fixed(1.8e300, 4), "1.8e300");
        assert!(fixed(-3.3e250, 6).len() < 16);
        assert_eq!(sig(0.0123456, 3), "0.0123");
        assert_eq!(sig(3.14159, 4), "3.142");
        assert_eq!(sig(31.4159, 4), "31.42");
        assert_eq!(sig(0.0012345, 3), "0.00123");
        assert_eq!(sig(1000.0, 4), "1000");
        assert_eq!(sig(2.0, 4), "2");
        assert_eq!(sig(1.3e-11, 3), "1.3e-11");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(sig(1.5e7, 3), "1.5e7");
        assert_eq!(sig(8.3049, 2), "8.3");
        assert_eq!(sig(-4e-9, 2), "-4e-9");
        assert_eq!(sig(-0.00004, 1), "-4e-5");
        assert_eq!(count(1, "thread"), "1 thread");
        assert_eq!(count(3, "seed"), "3 seeds");
    }
}
