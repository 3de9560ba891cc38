//! XYZ and extended XYZ files, as ASE and OVITO write them: frame after frame, a line with
//! the number of particles, a comment line, and a line per particle.
//!
//! In extended XYZ the comment line holds `key=value` pairs (values with spaces in double
//! quotes): `Lattice="ax ay az bx by bz cx cy cz"` (the cell's edge vectors a, b, c),
//! `Properties=name:type:count:…` (the columns: type `S` text, `R` real, `I` integer, `L`
//! logical; the default is `species:S:1:pos:R:3`), `pbc="T T T"` (periodic axes; all of them
//! when a lattice is given without it), and the optional `Origin="x y z"` and `Timestep=N`.
//! The columns are found by name: `pos` (three), `radius` or `radii`, or `diameter`, `id`,
//! `type`. The cell must be in LAMMPS' form (a along x, b in the xy plane: its tilt factors
//! are then b_x, c_x, c_y); a plain XYZ file has no cell and takes `--box`.

use super::{show, DumpError, DumpReader};
use crate::frame::SimBox;

/// Values a property may hold per particle (a 3×3 tensor has 9; the cap keeps a damaged
/// comment line from asking for gigabytes of column names).
const MAX_VALUES_PER_PROPERTY: usize = 64;

/// What the comment line of an extended XYZ frame says.
#[derive(Debug, Default)]
struct Comment {
    lattice: Option<[f64; 9]>,
    pbc: Option<[bool; 3]>,
    origin: [f64; 3],
    /// (name, type letter, count) of each property.
    properties: Vec<(String, char, usize)>,
    timestep: Option<u64>,
}

/// The `key=value` pairs of a comment line, keys in lower case.
fn pairs(comment: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = comment.trim();
    while let Some(eq) = rest.find('=') {
        let key = rest[..eq].trim();
        let key = key
            .rsplit(char::is_whitespace)
            .next()
            .unwrap_or(key)
            .to_ascii_lowercase();
        let after = rest[eq + 1..].trim_start();
        let (value, next) = if let Some(quoted) = after.strip_prefix('"') {
            let end = quoted.find('"').unwrap_or(quoted.len());
            (&quoted[..end], quoted.get(end + 1..).unwrap_or(""))
        } else {
            let end = after.find(char::is_whitespace).unwrap_or(after.len());
            (&after[..end], &after[end..])
        };
        out.push((key, value.to_string()));
        rest = next;
    }
    out
}

fn parse_comment(comment: &str) -> Result<Comment, String> {
    let mut c = Comment {
        properties: vec![("species".into(), 'S', 1), ("pos".into(), 'R', 3)],
        ..Default::default()
    };
    let numbers = |v: &str, what: &str, n: usize| -> Result<Vec<f64>, String> {
        let x: Vec<f64> = v
            .split_whitespace()
            .filter_map(|t| t.parse().ok())
            .collect();
        if x.len() != n || !x.iter().all(|v| v.is_finite()) {
            return Err(format!("{what}=\"{v}\": expected {n} finite numbers"));
        }
        Ok(x)
    };
    for (key, value) in pairs(comment) {
        match key.as_str() {
            "lattice" => {
                let v = numbers(&value, "Lattice", 9)?;
                c.lattice = Some(std::array::from_fn(|i| v[i]));
            }
            "origin" => {
                let v = numbers(&value, "Origin", 3)?;
                c.origin = [v[0], v[1], v[2]];
            }
            "pbc" => {
                let flags: Vec<bool> = value
                    .split_whitespace()
                    .map(|t| matches!(t, "T" | "t" | "True" | "true" | "1"))
                    .collect();
                if flags.len() != 3 {
                    return Err(format!(
                        "pbc=\"{value}\": expected three flags such as \"T T F\""
                    ));
                }
                c.pbc = Some([flags[0], flags[1], flags[2]]);
            }
            "timestep" | "step" => c.timestep = value.parse().ok(),
            "properties" => {
                let parts: Vec<&str> = value.split(':').collect();
                if parts.len() % 3 != 0 {
                    return Err(format!(
                        "Properties={value}: expected name:type:count triples"
                    ));
                }
                c.properties = parts
                    .chunks(3)
                    .map(|p| {
                        let kind = p[1].chars().next().unwrap_or('?').to_ascii_uppercase();
                        let count = p[2]
                            .parse::<usize>()
                            .ok()
                            .filter(|&c| (1..=MAX_VALUES_PER_PROPERTY).contains(&c))
                            .ok_or_else(|| {
                                format!("Properties={value}: the count of '{}' is not a number from 1 to {MAX_VALUES_PER_PROPERTY}", p[0])
                            })?;
                        Ok((p[0].to_ascii_lowercase(), kind, count))
                    })
                    .collect::<Result<_, String>>()?;
            }
            _ => {}
        }
    }
    Ok(c)
}

/// The column names, one per value, in the dump's spelling: `pos` is `x y z`; a property of
/// several values is `name_1 name_2 …`.
fn column_names(properties: &[(String, char, usize)]) -> String {
    let mut names = Vec::new();
    for (name, _, count) in properties {
        match (name.as_str(), count) {
            ("pos" | "positions", 3) => names.extend(["x", "y", "z"].map(String::from)),
            ("radii" | "radius", 1) => names.push("radius".into()),
            ("id" | "ids", 1) => names.push("id".into()),
            (n, 1) => names.push(n.to_string()),
            (n, k) => names.extend((1..=*k).map(|i| format!("{n}_{i}"))),
        }
    }
    names.join(" ")
}

/// The box of a lattice in LAMMPS' form, or why it is not in that form.
fn lattice_box(l: &[f64; 9], origin: [f64; 3], pbc: [bool; 3]) -> Result<SimBox, String> {
    let [ax, ay, az, bx, by, bz, cx, cy, cz] = *l;
    let scale = l.iter().fold(0f64, |m, v| m.max(v.abs()));
    let zero = |v: f64| v.abs() <= 1e-12 * scale;
    if !(zero(ay) && zero(az) && zero(bz)) || !(ax > 0.0 && by > 0.0 && cz > 0.0) {
        return Err(format!(
            "Lattice=\"{}\" is not in LAMMPS' form (a = (lx, 0, 0), b = (xy, ly, 0), c = (xz, yz, lz), positive lengths): rotate the cell so that a lies along x and b in the xy plane (ASE: atoms.set_cell(atoms.cell.standard_form()[0], scale_atoms=True))",
            l.map(|v| v.to_string()).join(" ")
        ));
    }
    let tilt = [bx, cx, cy];
    if tilt.iter().any(|&t| t != 0.0) && !pbc.iter().all(|&p| p) {
        return Err("a tilted cell with non-periodic axes: granpack analyses tilted cells only when every axis is periodic".into());
    }
    let hi = [origin[0] + ax, origin[1] + by, origin[2] + cz];
    // The dump's checks of the box (lengths and volume that fit a double, …).
    let flags = pbc.map(|p| if p { *b"pp" } else { *b"ff" });
    super::make_box(origin, hi, tilt, false, flags).map_err(|(_, m)| m)
}

impl DumpReader {
    /// The next frame of an XYZ file; `Ok(None)` at a clean end.
    pub(super) fn read_xyz_frame(
        &mut self,
        parse: bool,
    ) -> Result<Option<crate::frame::Frame>, DumpError> {
        let frame_index = self.frames_read;
        let Some(count) = self.next_nonblank()? else {
            if frame_index == 0 {
                return Err(self.error(
                    0,
                    "empty file: expected an XYZ frame (a line with the number of particles)",
                ));
            }
            return Ok(None);
        };
        let count_line = self.line_no;
        let n: usize = std::str::from_utf8(&count)
            .ok()
            .and_then(|t| t.trim().parse().ok())
            .ok_or_else(|| {
                self.error(
                    count_line,
                    format!(
                        "expected the number of particles of XYZ frame {frame_index}, found '{}'",
                        show(&count)
                    ),
                )
            })?;
        if !self.next_line()? {
            return Err(self.truncated(format!(
                "file ends after the particle count of XYZ frame {frame_index} (truncated frame)"
            )));
        }
        let comment_line = self.line_no;
        let comment = String::from_utf8_lossy(&self.line).trim().to_string();
        let header = parse_comment(&comment).map_err(|m| self.error(comment_line, m))?;
        self.last_timestep = header.timestep;
        let simbox = match (&header.lattice, &self.options.simbox) {
            (Some(l), given) => {
                if given.is_some() && frame_index == 0 {
                    self.warnings.push(format!(
                        "{}: {} is ignored: the file's Lattice gives its box",
                        self.path,
                        crate::setting::Setting::Box
                    ));
                }
                lattice_box(l, header.origin, header.pbc.unwrap_or([true; 3]))
                    .map_err(|m| self.error(comment_line, m))?
            }
            (None, Some(b)) => b.clone(),
            (None, None) => {
                return Err(self.error(comment_line, format!("a plain XYZ file (no Lattice=\"…\" in the comment line) stores no box: give it with {} or XLO,XHI,YLO,YHI,ZLO,ZHI[,flags]", crate::setting::Setting::Box.with("L"))))
            }
        };
        let names = column_names(&header.properties);
        let columns = self.columns_named(&names, comment_line, "the XYZ Properties")?;
        let first_row_line = self.line_no + 1;
        let lines = self.read_block(Some(n))?;
        let what = || {
            format!("file ends inside XYZ frame {frame_index}: line {count_line} says {n} particles, found {lines} (truncated frame)")
        };
        if !self.block_done(lines, n, parse, what)? {
            return Ok(None);
        }
        let what = format!("XYZ frame {frame_index}");
        let atoms = self.parse_block(n, &columns, first_row_line, &what)?;
        self.assemble(
            atoms,
            &columns,
            simbox,
            header.timestep.unwrap_or(0),
            frame_index,
            Some(first_row_line),
        )
        .map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extended_xyz_comments_are_read_as_ase_and_ovito_write_them() {
        let c = parse_comment(
            r#"Lattice="10.0 0.0 0.0 2.0 12.0 0.0 -1.0 0.5 14.0" Properties=species:S:1:pos:R:3:radii:R:1:id:I:1 pbc="T T T" Timestep=500 energy=-3.2"#,
        )
        .unwrap();
        assert_eq!(c.lattice.unwrap()[3], 2.0);
        assert_eq!(c.timestep, Some(500));
        assert_eq!(column_names(&c.properties), "species x y z radius id");
        let b = lattice_box(&c.lattice.unwrap(), c.origin, c.pbc.unwrap()).unwrap();
        assert_eq!((b.hi, b.tilt), ([10.0, 12.0, 14.0], [2.0, -1.0, 0.5]));
        // The default columns of a plain XYZ line.
        assert_eq!(
            column_names(&parse_comment("just a title").unwrap().properties),
            "species x y z"
        );
        let e = lattice_box(
            &[1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            [0.0; 3],
            [true; 3],
        )
        .unwrap_err();
        assert!(e.contains("LAMMPS' form"), "{e}");
        assert!(parse_comment(r#"Lattice="1 2 3""#)
            .unwrap_err()
            .contains("9 finite numbers"));
    }
}
