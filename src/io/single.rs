//! Particle files that hold one frame and no box: packing-generation `.xyzd` and VTK particle
//! output. Their box comes from `--box` ([`super::boxspec::BoxSpec`]) or, for `.xyzd`, from the
//! `packing.nfo` beside the file.

use super::error::DumpError;
use crate::frame::{Frame, SimBox};
use std::path::Path;

fn fail(file: &str, message: String) -> DumpError {
    DumpError::in_file(file, message)
}

/// What `packing.nfo` (packing-generation, V. Baranau) says: the box edges and the two
/// porosities from which the final diameters follow.
#[derive(Clone, Debug, PartialEq)]
pub struct PackingInfo {
    pub lengths: [f64; 3],
    pub theoretical_porosity: f64,
    pub final_porosity: f64,
}

impl PackingInfo {
    /// The factor the stored diameters must be multiplied by. packing-generation stores the
    /// diameters it started from, scaled during generation by a factor that it does not store;
    /// its documentation gives it from the porosities:
    /// `s = ((1 − P_final) / (1 − P_theoretical))^(1/3)`.
    pub fn diameter_scale(&self) -> f64 {
        ((1.0 - self.final_porosity) / (1.0 - self.theoretical_porosity)).cbrt()
    }
}

/// Parses `packing.nfo`: `N: …`, then the box (`Dimensions: Lx Ly Lz`, or one edge for a
/// cube), `Theoretical Porosity: …`, `Final Porosity: …`, by their labels.
pub fn parse_packing_nfo(file: &str, text: &str) -> Result<PackingInfo, DumpError> {
    let mut lengths = None;
    let (mut theory, mut fin) = (None, None);
    for (k, line) in text.lines().enumerate() {
        let Some((label, rest)) = line.split_once(':') else {
            continue;
        };
        let label = label.trim().to_ascii_lowercase();
        let nums: Vec<f64> = rest
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter_map(|t| t.parse::<f64>().ok())
            .collect();
        let bad = |what: &str| {
            fail(
                file,
                format!("line {}: expected {what}, found '{}'", k + 1, line.trim()),
            )
        };
        if label.contains("theoretical porosity") {
            theory = Some(*nums.first().ok_or_else(|| bad("a porosity"))?);
        } else if label.contains("final porosity") {
            fin = Some(*nums.first().ok_or_else(|| bad("a porosity"))?);
        } else if label.contains("dimension") || label.contains("box") || label.contains("size") {
            lengths = Some(match nums.len() {
                1 => [nums[0]; 3],
                n if n >= 3 => [nums[0], nums[1], nums[2]],
                _ => return Err(bad("one box edge or three")),
            });
        }
    }
    let (Some(lengths), Some(theoretical_porosity), Some(final_porosity)) = (lengths, theory, fin)
    else {
        return Err(fail(
            file,
            "expected the box dimensions, 'Theoretical Porosity' and 'Final Porosity'".into(),
        ));
    };
    if !lengths.iter().all(|l| *l > 0.0 && l.is_finite())
        || !(0.0..1.0).contains(&theoretical_porosity)
        || !(0.0..1.0).contains(&final_porosity)
    {
        return Err(fail(file, format!("box {lengths:?} or porosities {theoretical_porosity}, {final_porosity} out of range")));
    }
    Ok(PackingInfo {
        lengths,
        theoretical_porosity,
        final_porosity,
    })
}

/// The largest difference between the φ the scaled diameters give and 1 − Final Porosity that
/// passes unremarked.
const POROSITY_SLACK: f64 = 1e-4;

/// When the diameters stored in `bytes` (x y z d records), times `s`, and the box of `info`
/// give a φ more than [`POROSITY_SLACK`] from 1 − Final Porosity: the warning, with both
/// numbers and the further factor f = ((1 − P_final)/φ)^(1/3) that would reconcile them. A
/// file whose spheres touch at 1.0008 times its stored diameters misses every contact at
/// the stored ones.
fn porosity_mismatch(bytes: &[u8], s: f64, info: &PackingInfo, nfo: &str) -> Option<String> {
    let volume: f64 = info.lengths.iter().product();
    let spheres: f64 = bytes
        .chunks_exact(32)
        .map(|rec| {
            let d = f64::from_le_bytes(rec[24..32].try_into().expect("8 bytes")) * s;
            std::f64::consts::PI / 6.0 * d * d * d
        })
        .sum();
    let phi = spheres / volume;
    let expected = 1.0 - info.final_porosity;
    ((phi - expected).abs() > POROSITY_SLACK).then(|| {
        format!(
            "warning: these diameters give φ = {phi:.6} in that box, but {nfo} says 1 - Final Porosity = {expected:.6}: the diameters that fill it are {:.6} times these ({} {:.6} applies it)",
            (expected / phi).cbrt(),
            crate::setting::Setting::DiameterScale,
            (expected / phi).cbrt()
        )
    })
}

/// Reads a packing-generation `.xyzd`: raw little-endian doubles `x y z d`, one sphere after
/// another. With no `--box`, the box (periodic, from 0) and the diameter scale come from the
/// `packing.nfo` beside the file; a note of what was used is returned.
pub fn read_xyzd(
    file: &str,
    bytes: &[u8],
    simbox: Option<&SimBox>,
) -> Result<(Frame, Option<String>), DumpError> {
    if bytes.len() % 32 != 0 {
        return Err(fail(file, format!(
            "{} bytes: a .xyzd file holds 32 bytes (x y z d as little-endian doubles) per sphere, so its size is a multiple of 32",
            bytes.len()
        )));
    }
    let (simbox, scale, note) = match simbox {
        Some(b) => (b.clone(), 1.0, None),
        None => {
            let nfo = Path::new(file).with_file_name("packing.nfo");
            let text = std::fs::read_to_string(&nfo).map_err(|_| {
                fail(file, format!("binary content read as a packing-generation .xyzd file, which stores no box: give {} (or XLO,XHI,YLO,YHI,ZLO,ZHI[,flags]), or put its packing.nfo beside it ({} not found). (LAMMPS binary dumps written before 2020, without a magic string, cannot be read: convert them with tools/binary2txt)", crate::setting::Setting::Box.with("L"), nfo.display()))
            })?;
            let info = parse_packing_nfo(&nfo.display().to_string(), &text)?;
            let s = info.diameter_scale();
            let mismatch = porosity_mismatch(bytes, s, &info, &nfo.display().to_string());
            (
                SimBox::new([0.0; 3], info.lengths, [true; 3]),
                s,
                Some(format!(
                    "{file}: box {:?} (periodic) from {}; stored diameters multiplied by ((1 - {}) / (1 - {}))^(1/3) = {s}, packing-generation's final scaling factor",
                    info.lengths,
                    nfo.display(),
                    info.final_porosity,
                    info.theoretical_porosity
                ) + &mismatch.map(|m| format!("; {m}")).unwrap_or_default()),
            )
        }
    };
    let human = crate::numbers::human;
    let n = bytes.len() / 32;
    let mut positions = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    for (k, rec) in bytes.chunks_exact(32).enumerate() {
        let v: [f64; 4] =
            [0, 1, 2, 3].map(|i| f64::from_le_bytes(rec[8 * i..8 * i + 8].try_into().unwrap()));
        if !v.iter().all(|x| x.is_finite()) || !(v[3] > 0.0) {
            return Err(fail(file, format!(
                "byte {}: sphere {k} is ({}, {}, {}) with diameter {}: expected finite coordinates and a positive diameter",
                32 * k,
                human(v[0]),
                human(v[1]),
                human(v[2]),
                human(v[3])
            )));
        }
        positions.push(simbox.wrap([v[0], v[1], v[2]]));
        radii.push(0.5 * v[3] * scale);
    }
    let mut frame = Frame::new(simbox, positions, radii);
    frame.source = file.to_string();
    Ok((frame, note))
}
