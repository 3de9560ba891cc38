//! VTK particle files, as LIGGGHTS `dump custom/vtk` and LAMMPS `dump vtk` write them: the
//! legacy format (`# vtk DataFile Version …`, `ASCII` or `BINARY`, `DATASET POLYDATA` or
//! `UNSTRUCTURED_GRID`) and the XML formats (`.vtp` PolyData, `.vtu` UnstructuredGrid) with
//! `ascii` or inline `binary` (base64) data arrays, optionally zlib-compressed.
//!
//! The particles are the `POINTS`; their sizes the point data array named `radius` (or
//! `diameter`), their ids and types the arrays `id` and `type` when present. VTK files store no
//! periodic box: it is given with `--box`.
//!
//! Layouts (VTK "File Formats" documentation): legacy binary data are big-endian, written right
//! after the line that announces them; an XML binary array is base64 of a header (one UInt32 or
//! UInt64, `header_type`, giving the byte count) and the little-endian values, or, compressed
//! (`compressor="vtkZLibDataCompressor"`), of a header `[blocks, block size, last block size,
//! compressed sizes…]` followed by the zlib blocks.

use super::error::DumpError;
use crate::frame::{Frame, SimBox};
use crate::setting::Setting;
use std::io::Read;

fn fail(file: &str, message: String) -> DumpError {
    DumpError::in_file(file, message)
}

/// Named point arrays, as doubles, `components` values per point.
struct Arrays {
    points: Vec<f64>,
    named: Vec<(String, usize, Vec<f64>)>,
}

impl Arrays {
    /// The arrays of `file`, refused when it had no points (`missing` names what was sought).
    fn of(
        file: &str,
        points: Option<Vec<f64>>,
        named: Vec<(String, usize, Vec<f64>)>,
        missing: &str,
    ) -> Result<Arrays, DumpError> {
        let points = points
            .ok_or_else(|| fail(file, format!("{missing}: expected the particles as points")))?;
        Ok(Arrays { points, named })
    }
}

/// Reads a VTK particle file whose bytes are `bytes` (already decompressed if the file was
/// gzip or zstd). `simbox` is the box given by the user, which VTK files need.
pub fn read_vtk(
    file: &str,
    bytes: &[u8],
    simbox: Option<&SimBox>,
) -> Result<(Frame, Option<String>), DumpError> {
    let arrays = if bytes.starts_with(b"# vtk DataFile") {
        legacy(file, bytes)?
    } else {
        xml(file, bytes)?
    };
    let Some(simbox) = simbox else {
        return Err(fail(file, format!("a VTK particle file stores no periodic box: give it with {}, or {} (LIGGGHTS writes the box to a separate *_boundingBox file)", Setting::Box.with("L"), Setting::Box.with("XLO,XHI,YLO,YHI,ZLO,ZHI[,pp,pp,ff]"))));
    };
    let n = arrays.points.len() / 3;
    let find = |names: &[&str]| {
        arrays
            .named
            .iter()
            .find(|(name, c, v)| names.contains(&name.as_str()) && *c == 1 && v.len() == n)
    };
    let radii: Vec<f64> =
        if let Some((_, _, r)) = find(&["radius", "r", "Radius"]) {
            r.clone()
        } else if let Some((_, _, d)) = find(&["diameter", "Diameter"]) {
            d.iter().map(|d| 0.5 * d).collect()
        } else {
            let have: Vec<&str> = arrays.named.iter().map(|(n, _, _)| n.as_str()).collect();
            return Err(fail(
                file,
                format!(
            "no point data array 'radius' or 'diameter' with one value per point (arrays: {})",
            if have.is_empty() { "none".to_string() } else { have.join(", ") }
        ),
            ));
        };
    let mut positions = Vec::with_capacity(n);
    for k in 0..n {
        let p = [
            arrays.points[3 * k],
            arrays.points[3 * k + 1],
            arrays.points[3 * k + 2],
        ];
        if !p.iter().all(|x| x.is_finite()) {
            return Err(fail(
                file,
                format!("point {k} is {p:?}: expected finite coordinates"),
            ));
        }
        if !(radii[k] > 0.0 && radii[k].is_finite()) {
            return Err(fail(
                file,
                format!(
                    "point {k} has radius {}: expected a positive finite size",
                    radii[k]
                ),
            ));
        }
        positions.push(simbox.wrap(p));
    }
    let mut frame = Frame::new(simbox.clone(), positions, radii);
    frame.source = file.to_string();
    if let Some((_, _, ids)) = find(&["id", "ID", "Id"]) {
        if ids
            .iter()
            .all(|&v| v >= 0.0 && v.fract() == 0.0 && v < 9e15)
        {
            frame.ids = ids.iter().map(|&v| v as u64).collect();
            let mut sorted = frame.ids.clone();
            sorted.sort_unstable();
            if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
                return Err(fail(
                    file,
                    format!("duplicate atom id {} in the 'id' array", w[0]),
                ));
            }
        }
    }
    if let Some((_, _, t)) = find(&["type", "Type"]) {
        if t.iter().all(|&v| v.fract() == 0.0 && v.abs() < 9e15) {
            frame.types = Some(t.iter().map(|&v| v as i64).collect());
        }
    }
    Ok((frame, None))
}

/// A cursor over a legacy file: keyword lines, then ASCII numbers or big-endian binary blocks.
struct Legacy<'a> {
    file: &'a str,
    b: &'a [u8],
    at: usize,
    binary: bool,
}

impl<'a> Legacy<'a> {
    fn err(&self, m: String) -> DumpError {
        fail(self.file, format!("byte {}: {m}", self.at))
    }

    /// The next non-blank line, trimmed, or `None` at the end.
    fn line(&mut self) -> Option<&'a str> {
        while self.at < self.b.len() {
            let end = self.b[self.at..]
                .iter()
                .position(|&c| c == b'\n')
                .map(|k| self.at + k)
                .unwrap_or(self.b.len());
            let l = &self.b[self.at..end];
            self.at = (end + 1).min(self.b.len());
            let t = std::str::from_utf8(l).unwrap_or("").trim();
            if !t.is_empty() {
                return Some(t);
            }
        }
        None
    }

    fn token(&mut self) -> Option<&'a str> {
        while self.at < self.b.len() && self.b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        let start = self.at;
        while self.at < self.b.len() && !self.b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        (self.at > start).then(|| std::str::from_utf8(&self.b[start..self.at]).unwrap_or("?"))
    }

    /// `count` values of VTK type `ty` (`float`, `double`, `int`, …).
    fn values(&mut self, count: usize, ty: &str) -> Result<Vec<f64>, DumpError> {
        if count > self.b.len() {
            return Err(self.err(format!(
                "{count} values announced, more than the file's {} bytes could hold",
                self.b.len()
            )));
        }
        let mut out = Vec::with_capacity(count);
        if !self.binary {
            for k in 0..count {
                let t = self.token().ok_or_else(|| {
                    self.err(format!(
                        "the file ends after {k} of {count} values (truncated)"
                    ))
                })?;
                out.push(
                    t.parse::<f64>()
                        .map_err(|_| self.err(format!("expected a number, found '{t}'")))?,
                );
            }
            return Ok(out);
        }
        let size = match ty {
            "double" => 8,
            "float" | "int" | "unsigned_int" => 4,
            "long" | "unsigned_long" | "vtktypeint64" | "vtktypeuint64" => 8,
            "short" | "unsigned_short" => 2,
            "char" | "unsigned_char" | "bit" => 1,
            _ => {
                return Err(self.err(format!(
                    "data type '{ty}' is not one of float, double, int, long, short, char"
                )))
            }
        };
        let need = count * size;
        if self.at + need > self.b.len() {
            return Err(self.err(format!(
                "the file ends inside {count} binary values of type {ty} (truncated)"
            )));
        }
        for c in self.b[self.at..self.at + need].chunks_exact(size) {
            out.push(match (ty, size) {
                ("double", _) => f64::from_be_bytes(c.try_into().unwrap()),
                ("float", _) => f32::from_be_bytes(c.try_into().unwrap()) as f64,
                ("int", _) => i32::from_be_bytes(c.try_into().unwrap()) as f64,
                ("unsigned_int", _) => u32::from_be_bytes(c.try_into().unwrap()) as f64,
                (_, 8) if ty.contains("unsigned") || ty.ends_with("uint64") => {
                    u64::from_be_bytes(c.try_into().unwrap()) as f64
                }
                (_, 8) => i64::from_be_bytes(c.try_into().unwrap()) as f64,
                (_, 2) if ty.contains("unsigned") => {
                    u16::from_be_bytes(c.try_into().unwrap()) as f64
                }
                (_, 2) => i16::from_be_bytes(c.try_into().unwrap()) as f64,
                _ => c[0] as f64,
            });
        }
        self.at += need;
        Ok(out)
    }
}

fn count(file: &str, t: Option<&str>, what: &str) -> Result<usize, DumpError> {
    t.and_then(|t| t.parse::<usize>().ok()).ok_or_else(|| {
        fail(
            file,
            format!("expected the number of {what}, found '{}'", t.unwrap_or("")),
        )
    })
}

fn legacy(file: &str, b: &[u8]) -> Result<Arrays, DumpError> {
    let mut c = Legacy {
        file,
        b,
        at: 0,
        binary: false,
    };
    c.line(); // # vtk DataFile Version x.y
    c.line(); // title
    match c.line() {
        Some("ASCII") => {}
        Some("BINARY") => c.binary = true,
        other => {
            return Err(c.err(format!(
                "expected ASCII or BINARY on line 3, found '{}'",
                other.unwrap_or("")
            )))
        }
    }
    let mut points: Option<Vec<f64>> = None;
    let mut named = Vec::new();
    let mut n_points = 0;
    while let Some(l) = c.line() {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w[0] {
            "DATASET" => {
                if !matches!(w.get(1), Some(&"POLYDATA") | Some(&"UNSTRUCTURED_GRID")) {
                    return Err(c.err(format!("dataset '{}': expected POLYDATA or UNSTRUCTURED_GRID (particles as points)", w.get(1).unwrap_or(&""))));
                }
            }
            "POINTS" => {
                n_points = count(file, w.get(1).copied(), "points")?;
                let ty = w.get(2).copied().unwrap_or("float");
                points = Some(c.values(3 * n_points, ty)?);
            }
            "VERTICES" | "CELLS" | "LINES" | "POLYGONS" | "TRIANGLE_STRIPS" => {
                // Connectivity: skipped (one vertex per particle adds nothing). Since legacy
                // version 5.1 the two counts are of an OFFSETS and a CONNECTIVITY array, each
                // announced by its own line with its type.
                let first = count(file, w.get(1).copied(), "cells or offsets")?;
                let second = count(file, w.get(2).copied(), "connectivity values")?;
                let back = c.at;
                match c.line() {
                    Some(l) if l.starts_with("OFFSETS") => {
                        let ty = l.split_whitespace().nth(1).unwrap_or("int").to_string();
                        c.values(first, &ty)?;
                        let l = c.line().unwrap_or("");
                        if !l.starts_with("CONNECTIVITY") {
                            return Err(c.err(format!(
                                "expected CONNECTIVITY after the OFFSETS of {}, found '{l}'",
                                w[0]
                            )));
                        }
                        let ty = l.split_whitespace().nth(1).unwrap_or("int").to_string();
                        c.values(second, &ty)?;
                    }
                    _ => {
                        c.at = back;
                        c.values(second, "int")?;
                    }
                }
            }
            "CELL_TYPES" => {
                let k = count(file, w.get(1).copied(), "cell types")?;
                c.values(k, "int")?;
            }
            "POINT_DATA" | "CELL_DATA" | "METADATA" | "INFORMATION" | "NAME" | "DATA" => {}
            "SCALARS" => {
                let name = w.get(1).copied().unwrap_or("").to_string();
                let ty = w.get(2).copied().unwrap_or("float");
                let comps = w.get(3).and_then(|t| t.parse().ok()).unwrap_or(1usize);
                if let Some(lt) = c.line() {
                    if !lt.starts_with("LOOKUP_TABLE") {
                        return Err(c.err(format!(
                            "expected LOOKUP_TABLE after SCALARS {name}, found '{lt}'"
                        )));
                    }
                }
                let v = c.values(comps * n_points, ty)?;
                named.push((name, comps, v));
            }
            "VECTORS" | "NORMALS" => {
                let name = w.get(1).copied().unwrap_or("").to_string();
                let v = c.values(3 * n_points, w.get(2).copied().unwrap_or("float"))?;
                named.push((name, 3, v));
            }
            "FIELD" => {
                let arrays = count(file, w.get(2).copied(), "field arrays")?;
                for _ in 0..arrays {
                    let h = c
                        .line()
                        .ok_or_else(|| c.err("the file ends inside a FIELD".into()))?;
                    let hw: Vec<&str> = h.split_whitespace().collect();
                    if hw.len() < 4 {
                        return Err(c.err(format!(
                            "expected 'name components tuples type', found '{h}'"
                        )));
                    }
                    let comps = count(file, Some(hw[1]), "components")?;
                    let tuples = count(file, Some(hw[2]), "tuples")?;
                    let v = c.values(comps * tuples, hw[3])?;
                    named.push((hw[0].to_string(), comps, v));
                }
            }
            "LOOKUP_TABLE" | "COLOR_SCALARS" | "TEXTURE_COORDINATES" | "TENSORS" => {
                return Err(c.err(format!(
                    "'{}' data are not supported in particle files",
                    w[0]
                )));
            }
            other => return Err(c.err(format!("unexpected keyword '{other}'"))),
        }
    }
    Arrays::of(file, points, named, "no POINTS section")
}

/// The value of attribute `name` in the tag text `tag`.
fn attr<'t>(tag: &'t str, name: &str) -> Option<&'t str> {
    let pat = format!("{name}=\"");
    let at = tag.find(&pat)? + pat.len();
    let end = tag[at..].find('"')? + at;
    Some(&tag[at..end])
}

fn base64(file: &str, text: &str) -> Result<Vec<u8>, DumpError> {
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => {
                // VTK writes the header and the data as separately padded base64 runs.
                acc = 0;
                bits = 0;
                continue;
            }
            c if c.is_ascii_whitespace() => continue,
            _ => {
                return Err(fail(
                    file,
                    format!("'{}' in a base64 data array", c as char),
                ))
            }
        } as u32;
        acc = acc << 6 | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

fn xml(file: &str, b: &[u8]) -> Result<Arrays, DumpError> {
    let text = std::str::from_utf8(b)
        .map_err(|e| fail(file, format!("an XML VTK file must be UTF-8 text: {e}")))?;
    let root = text
        .find("<VTKFile")
        .ok_or_else(|| fail(file, "no <VTKFile> element".into()))?;
    let root_tag = &text[root..root
        + text[root..]
            .find('>')
            .ok_or_else(|| fail(file, "unterminated <VTKFile> tag".into()))?];
    let kind = attr(root_tag, "type").unwrap_or("");
    if kind != "PolyData" && kind != "UnstructuredGrid" {
        return Err(fail(file, format!("VTKFile type '{kind}': expected PolyData (.vtp) or UnstructuredGrid (.vtu) with the particles as points")));
    }
    if text.contains("<AppendedData") {
        return Err(fail(file, "appended data (raw or base64 after <AppendedData>) is not supported: write the arrays inline (ascii or binary)".into()));
    }
    let header64 = attr(root_tag, "header_type") == Some("UInt64");
    let zlib = attr(root_tag, "compressor").is_some_and(|c| c.contains("ZLib"));
    let piece = text
        .find("<Piece")
        .ok_or_else(|| fail(file, "no <Piece> element".into()))?;
    let piece_tag = &text[piece..piece + text[piece..].find('>').unwrap_or(0)];
    let n: usize = attr(piece_tag, "NumberOfPoints")
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| fail(file, "the <Piece> has no NumberOfPoints".into()))?;
    let points_at = text[piece..].find("<Points").map(|k| piece + k);
    let mut points = None;
    let mut named = Vec::new();
    let mut at = piece;
    while let Some(k) = text[at..].find("<DataArray") {
        let start = at + k;
        let tag_end = start
            + text[start..]
                .find('>')
                .ok_or_else(|| fail(file, "unterminated <DataArray> tag".into()))?;
        let tag = &text[start..tag_end];
        let (body, next) = if tag.ends_with('/') {
            ("", tag_end + 1)
        } else {
            let close = text[tag_end..].find("</DataArray>").ok_or_else(|| {
                fail(
                    file,
                    format!("byte {start}: <DataArray> without </DataArray>"),
                )
            })? + tag_end;
            (&text[tag_end + 1..close], close + "</DataArray>".len())
        };
        at = next;
        let ty = attr(tag, "type").unwrap_or("Float32");
        let comps: usize = attr(tag, "NumberOfComponents")
            .and_then(|v| v.parse().ok())
            .unwrap_or(1);
        let format = attr(tag, "format").unwrap_or("ascii");
        let values: Vec<f64> = match format {
            "ascii" => body
                .split_whitespace()
                .map(|t| {
                    t.parse::<f64>().map_err(|_| {
                        fail(
                            file,
                            format!("byte {start}: '{t}' in an ascii DataArray is not a number"),
                        )
                    })
                })
                .collect::<Result<_, _>>()?,
            "binary" => {
                let raw = decode_binary(file, body.trim(), header64, zlib)?;
                little_endian_values(file, &raw, ty)?
            }
            f => {
                return Err(fail(
                    file,
                    format!("DataArray format '{f}': expected ascii or binary"),
                ))
            }
        };
        let in_points = points_at.is_some_and(|p| start > p)
            && text[points_at.unwrap()..start].find("</Points>").is_none();
        if in_points && points.is_none() {
            if values.len() != 3 * n {
                return Err(fail(
                    file,
                    format!(
                        "byte {start}: the Points array holds {} values, expected 3 × {n}",
                        values.len()
                    ),
                ));
            }
            points = Some(values);
        } else if let Some(name) = attr(tag, "Name") {
            named.push((name.to_string(), comps, values));
        }
    }
    Arrays::of(file, points, named, "no <Points> DataArray")
}

fn decode_binary(file: &str, body: &str, header64: bool, zlib: bool) -> Result<Vec<u8>, DumpError> {
    let bytes = base64(file, body)?;
    let word = if header64 { 8 } else { 4 };
    let read_word = |b: &[u8], k: usize| -> Result<usize, DumpError> {
        let s = b
            .get(k * word..(k + 1) * word)
            .ok_or_else(|| fail(file, "a binary DataArray ends inside its header".into()))?;
        Ok(if header64 {
            u64::from_le_bytes(s.try_into().unwrap()) as usize
        } else {
            u32::from_le_bytes(s.try_into().unwrap()) as usize
        })
    };
    if !zlib {
        let len = read_word(&bytes, 0)?;
        return bytes
            .get(word..word + len)
            .map(|s| s.to_vec())
            .ok_or_else(|| {
                fail(
                    file,
                    format!(
                        "a binary DataArray announces {len} bytes and holds {}",
                        bytes.len().saturating_sub(word)
                    ),
                )
            });
    }
    let blocks = read_word(&bytes, 0)?;
    if blocks > bytes.len() {
        return Err(fail(
            file,
            format!("a compressed DataArray announces {blocks} blocks"),
        ));
    }
    let mut offset = word * (3 + blocks);
    let mut out = Vec::new();
    for k in 0..blocks {
        let size = read_word(&bytes, 3 + k)?;
        let block = bytes.get(offset..offset + size).ok_or_else(|| {
            fail(
                file,
                format!("compressed block {k} runs past the array's data"),
            )
        })?;
        flate2::read::ZlibDecoder::new(block)
            .read_to_end(&mut out)
            .map_err(|e| {
                fail(
                    file,
                    format!("compressed block {k} is not valid zlib data: {e}"),
                )
            })?;
        offset += size;
    }
    Ok(out)
}

fn little_endian_values(file: &str, raw: &[u8], ty: &str) -> Result<Vec<f64>, DumpError> {
    let size = match ty {
        "Float64" | "Int64" | "UInt64" => 8,
        "Float32" | "Int32" | "UInt32" => 4,
        "Int16" | "UInt16" => 2,
        "Int8" | "UInt8" => 1,
        _ => {
            return Err(fail(
                file,
                format!("DataArray type '{ty}' is not supported"),
            ))
        }
    };
    if raw.len() % size != 0 {
        return Err(fail(
            file,
            format!(
                "{} bytes of {ty} values: not a whole number of values",
                raw.len()
            ),
        ));
    }
    Ok(raw
        .chunks_exact(size)
        .map(|c| match ty {
            "Float64" => f64::from_le_bytes(c.try_into().unwrap()),
            "Float32" => f32::from_le_bytes(c.try_into().unwrap()) as f64,
            "Int64" => i64::from_le_bytes(c.try_into().unwrap()) as f64,
            "UInt64" => u64::from_le_bytes(c.try_into().unwrap()) as f64,
            "Int32" => i32::from_le_bytes(c.try_into().unwrap()) as f64,
            "UInt32" => u32::from_le_bytes(c.try_into().unwrap()) as f64,
            "Int16" => i16::from_le_bytes(c.try_into().unwrap()) as f64,
            "UInt16" => u16::from_le_bytes(c.try_into().unwrap()) as f64,
            "Int8" => c[0] as i8 as f64,
            _ => c[0] as f64,
        })
        .collect())
}
