//! Writing frames as LAMMPS/LIGGGHTS `dump custom` text.

use crate::frame::Frame;
use std::io::{self, Write};

/// How numbers are printed in a written dump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NumberStyle {
    /// Shortest representation that reads back to the same f64 (lossless).
    Full,
    /// C `%g` with 6 significant digits and a trailing space on every line, exactly as
    /// LIGGGHTS writes by default (docs/reference.md §3).
    LiggghtsG,
}

/// Formats `x` as C's `printf("%g", x)`: 6 significant digits, trailing zeros removed,
/// exponent form when the decimal exponent is < -4 or >= 6, with at least two exponent digits.
pub fn format_g(x: f64) -> String {
    if x == 0.0 {
        return if x.is_sign_negative() {
            "-0".into()
        } else {
            "0".into()
        };
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let sci = format!("{:.5e}", x);
    let (mant, exp) = sci.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent digits");
    let trim = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if !(-4..6).contains(&exp) {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{}{:02}", trim(mant), sign, exp.abs())
    } else {
        let decimals = (5 - exp).max(0) as usize;
        trim(&format!("{:.*}", decimals, x))
    }
}

/// Writes one frame as `ITEM: ATOMS id type x y z vx vy vz radius`.
///
/// `velocities` are optional (zeros are written when absent) so that the file has the
/// LIGGGHTS column set that MDAnalysis and OVITO expect.
pub fn write_dump_frame<W: Write>(
    w: &mut W,
    frame: &Frame,
    velocities: Option<&[[f64; 3]]>,
    angular_velocities: Option<&[[f64; 3]]>,
    style: NumberStyle,
) -> io::Result<()> {
    let tail = if style == NumberStyle::LiggghtsG {
        " "
    } else {
        ""
    };
    // Numbers go straight into the writer: a String per number (9 per line) would cost more
    // than the formatting itself on large snapshots.
    let num = |w: &mut W, x: f64| -> io::Result<()> {
        match style {
            NumberStyle::Full => write!(w, "{x:?}"),
            NumberStyle::LiggghtsG => w.write_all(format_g(x).as_bytes()),
        }
    };
    write_header(
        w,
        frame.timestep,
        ("ATOMS", frame.len()),
        &frame.simbox,
        num,
    )?;
    let spin_columns = if angular_velocities.is_some() {
        " omegax omegay omegaz"
    } else {
        ""
    };
    writeln!(
        w,
        "ITEM: ATOMS id type x y z vx vy vz radius{spin_columns}{tail}"
    )?;
    for i in 0..frame.len() {
        let p = frame.positions[i];
        let v = velocities.map(|v| v[i]).unwrap_or([0.0; 3]);
        let t = frame.types.as_ref().map(|t| t[i]).unwrap_or(1);
        write!(w, "{} {}", frame.ids[i], t)?;
        for x in [p[0], p[1], p[2], v[0], v[1], v[2], frame.radii[i]] {
            w.write_all(b" ")?;
            num(w, x)?;
        }
        if let Some(omega) = angular_velocities {
            for x in omega[i] {
                w.write_all(b" ")?;
                num(w, x)?;
            }
        }
        writeln!(w, "{tail}")?;
    }
    Ok(())
}

/// `ITEM: TIMESTEP`, `ITEM: NUMBER OF <what>` with its count, and the box as LAMMPS writes it
/// for `dump custom` and `dump local` alike (a tilted box as its bounding box and the tilts,
/// "Howto triclinic"), each number by `num`.
pub(crate) fn write_header<W: Write>(
    w: &mut W,
    timestep: u64,
    (what, count): (&str, usize),
    b: &crate::frame::SimBox,
    num: impl Fn(&mut W, f64) -> io::Result<()>,
) -> io::Result<()> {
    let flags = b.flags_string();
    writeln!(
        w,
        "ITEM: TIMESTEP\n{timestep}\nITEM: NUMBER OF {what}\n{count}"
    )?;
    let (lo, hi, tilted) = if b.is_tilted() {
        let [xy, xz, yz] = b.tilt;
        let lo = [
            b.lo[0] + 0f64.min(xy).min(xz).min(xy + xz),
            b.lo[1] + 0f64.min(yz),
            b.lo[2],
        ];
        let hi = [
            b.hi[0] + 0f64.max(xy).max(xz).max(xy + xz),
            b.hi[1] + 0f64.max(yz),
            b.hi[2],
        ];
        writeln!(w, "ITEM: BOX BOUNDS xy xz yz {flags}")?;
        (lo, hi, true)
    } else {
        writeln!(w, "ITEM: BOX BOUNDS {flags}")?;
        (b.lo, b.hi, false)
    };
    for a in 0..3 {
        num(w, lo[a])?;
        w.write_all(b" ")?;
        num(w, hi[a])?;
        if tilted {
            w.write_all(b" ")?;
            num(w, b.tilt[a])?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_g_matches_c_printf() {
        // Values checked against glibc printf("%g").
        let cases = [
            (4e-5, "4e-05"),
            (0.000694586, "0.000694586"),
            (0.0006945864, "0.000694586"),
            (1.18503e-05, "1.18503e-05"),
            (0.104724, "0.104724"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (-0.5, "-0.5"),
            (100.0, "100"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (999999.5, "1e+06"),
        ];
        for (x, want) in cases {
            assert_eq!(format_g(x), want, "format_g({x})");
        }
    }
}
