//! Contact files: LAMMPS `dump local` (text, plain or gzip/zstd/bzip2/xz, detected by content),
//! one frame per dumped timestep and one entry per pair of the neighbour list.
//!
//! LAMMPS writes (`DumpLocal::write_header`):
//!
//! ```text
//! ITEM: TIMESTEP
//! 1000
//! ITEM: NUMBER OF ENTRIES
//! 7494
//! ITEM: BOX BOUNDS pp pp pp          (or "xy xz yz pp pp pp" and three values per line)
//! 0 12.17
//! 0 12.17
//! 0 12.17
//! ITEM: ENTRIES index c_pi[1] c_pi[2] c_pf[1] …
//! ```
//!
//! `ENTRIES` is the default label (`dump_modify label` changes it). LAMMPS refuses binary
//! files for `dump local`, so there is no binary layout to read. The columns are found by
//! name: each [`ContactKey`]'s own name (`id1`, `fx`, …, as granpack writes them), or the
//! column a [`ContactColumnMap`] gives it (`id1=c_pi[1],…`), since LAMMPS names a column after
//! the compute that made it. An entry whose force is zero is a neighbour pair that does not
//! touch: it is counted and dropped.

use super::compressed::decompressed;
use super::error::DumpError;
use super::liggghts_local;
use rayon::prelude::*;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// What a column of a contact file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKey {
    Id1,
    Id2,
    /// The force on id1 by id2 (normal plus tangential), file force units.
    Fx,
    Fy,
    Fz,
    /// Its normal part.
    Fnx,
    Fny,
    Fnz,
    /// Its tangential part.
    Ftx,
    Fty,
    Ftz,
    /// The centres' distance (file length units).
    Dist,
}

crate::named::named_choices!(ContactKey, "contact column key", [
    Id1 => "id1",
    Id2 => "id2",
    Fx => "fx",
    Fy => "fy",
    Fz => "fz",
    Fnx => "fnx",
    Fny => "fny",
    Fnz => "fnz",
    Ftx => "ftx",
    Fty => "fty",
    Ftz => "ftz",
    Dist => "dist",
]);

/// Which file column holds which key, where a column is not named after its key:
/// `KEY=COLUMN,…` (`id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],…`); or `liggghts=KEYWORD+KEYWORD…`,
/// the keywords of the LIGGGHTS `compute pair/gran/local` whose columns the file holds
/// ([`super::liggghts_local`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ContactColumnMap {
    pub columns: Vec<(ContactKey, String)>,
    pub liggghts: Option<Vec<String>>,
}

/// The key of [`ContactColumnMap`]'s LIGGGHTS keywords.
const LIGGGHTS_KEY: &str = "liggghts";

impl std::str::FromStr for ContactColumnMap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let mut map = ContactColumnMap::default();
        for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (key, column) = item.split_once('=').ok_or_else(|| {
                format!("'{item}' is not KEY=COLUMN (e.g. id1=c_pi[1],id2=c_pi[2],fx=c_pf[2],fy=c_pf[3],fz=c_pf[4], or liggghts=id+pos+force)")
            })?;
            if key.trim() == LIGGGHTS_KEY {
                let keywords: Vec<&str> = column.split('+').map(str::trim).collect();
                liggghts_local::known(&keywords)?;
                map.liggghts = Some(keywords.into_iter().map(String::from).collect());
                continue;
            }
            let key: ContactKey = key.parse()?;
            if map.columns.iter().any(|(k, _)| *k == key) {
                return Err(format!("{key} is given twice"));
            }
            map.columns.push((key, column.trim().to_string()));
        }
        if map.liggghts.is_some() && !map.columns.is_empty() {
            return Err(format!(
                "{LIGGGHTS_KEY}= says what every column holds: give it without other keys"
            ));
        }
        Ok(map)
    }
}

impl std::fmt::Display for ContactColumnMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut items: Vec<String> = self
            .columns
            .iter()
            .map(|(k, c)| format!("{k}={c}"))
            .collect();
        if let Some(k) = &self.liggghts {
            items.push(format!("{LIGGGHTS_KEY}={}", k.join("+")));
        }
        f.write_str(&items.join(","))
    }
}

impl ContactColumnMap {
    /// The column name `key` is read from.
    fn name_of(&self, key: ContactKey) -> String {
        self.columns
            .iter()
            .find(|(k, _)| *k == key)
            .map_or_else(|| key.name().to_string(), |(_, c)| c.clone())
    }
}

/// One timestep's contacts: the entries with a force, in file order.
#[derive(Clone, Debug, Default)]
pub struct ContactFrame {
    pub source: String,
    pub index_in_file: usize,
    pub timestep: u64,
    pub id1: Vec<u64>,
    pub id2: Vec<u64>,
    /// The force on id1 by id2, normal plus tangential (file force units).
    pub force: Vec<[f64; 3]>,
    /// Its normal part, when the file splits it; else granpack projects `force` on the branch.
    pub normal: Option<Vec<[f64; 3]>>,
    /// The line of each kept entry, for messages about it.
    pub lines: Vec<usize>,
    /// Entries with zero force (neighbour pairs that do not touch), dropped.
    pub neighbour_pairs: usize,
}

/// Writes `frame` as one LAMMPS `dump local` frame in `simbox`, numbers in their shortest
/// round-trip form: `ITEM: ENTRIES id1 id2 fnx fny fnz ftx fty ftz` (the normal part of the
/// force on id1 and the rest of it), or `id1 id2 fx fy fz` when the frame has no normal part.
/// The reader finds every column by its name, and so does OVITO's column mapping.
pub fn write_contact_frame<W: std::io::Write>(
    w: &mut W,
    frame: &ContactFrame,
    simbox: &crate::frame::SimBox,
) -> std::io::Result<()> {
    let num = |w: &mut W, x: f64| write!(w, "{x:?}");
    let entries = ("ENTRIES", frame.id1.len());
    super::write::write_header(w, frame.timestep, entries, simbox, num)?;
    let columns = match frame.normal {
        Some(_) => "fnx fny fnz ftx fty ftz",
        None => "fx fy fz",
    };
    writeln!(w, "ITEM: ENTRIES id1 id2 {columns}")?;
    for k in 0..frame.id1.len() {
        write!(w, "{} {}", frame.id1[k], frame.id2[k])?;
        let f = frame.force[k];
        let parts = match &frame.normal {
            Some(normal) => {
                let n = normal[k];
                [n, [0, 1, 2].map(|c| f[c] - n[c])].concat()
            }
            None => f.to_vec(),
        };
        for x in parts {
            w.write_all(b" ")?;
            num(w, x)?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// The line of a written frame's first entry (after the timestep, the count, the box and the
/// `ENTRIES` line).
pub const FIRST_ENTRY_LINE: usize = 10;

/// Where each key's values sit in an entry.
struct Layout {
    id: [usize; 2],
    force: Forces,
    width: usize,
}

enum Forces {
    Total([usize; 3]),
    /// The normal part, and the tangential part unless the file has none (frictionless).
    Split([usize; 3], Option<[usize; 3]>),
}

/// Reads a contact file frame by frame.
pub struct ContactReader {
    path: String,
    input: Box<dyn BufRead + Send>,
    map: ContactColumnMap,
    line_no: usize,
    frames_read: usize,
    line: String,
}

impl ContactReader {
    pub fn open(path: impl AsRef<Path>, map: ContactColumnMap) -> Result<Self, DumpError> {
        let name = path.as_ref().display().to_string();
        let file = std::fs::File::open(path.as_ref())
            .map_err(|e| DumpError::in_file(&name, format!("cannot open: {e}")))?;
        let raw = BufReader::with_capacity(1 << 20, Box::new(file) as Box<dyn Read + Send>);
        let (input, _) = decompressed(raw)
            .map_err(|e| DumpError::in_file(&name, format!("cannot read: {e}")))?;
        Ok(ContactReader {
            path: name,
            input,
            map,
            line_no: 0,
            frames_read: 0,
            line: String::new(),
        })
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    fn error(&self, message: impl Into<String>) -> DumpError {
        DumpError {
            file: self.path.clone(),
            line: self.line_no,
            message: message.into(),
            truncated: false,
        }
    }

    /// The next non-blank line, trimmed; `None` at the end of the file.
    fn next_line(&mut self) -> Result<Option<&str>, DumpError> {
        loop {
            self.line.clear();
            let n = self
                .input
                .read_line(&mut self.line)
                .map_err(|e| self.error(format!("cannot read: {e}")))?;
            if n == 0 {
                return Ok(None);
            }
            self.line_no += 1;
            if !self.line.trim().is_empty() {
                return Ok(Some(self.line.trim()));
            }
        }
    }

    /// The line after an `ITEM:` header, which the file must have.
    fn required(&mut self, after: &str) -> Result<String, DumpError> {
        let frame = self.frames_read;
        match self.next_line()? {
            Some(l) => Ok(l.to_string()),
            None => Err(DumpError {
                truncated: true,
                ..self.error(format!(
                    "the file ends after '{after}' in frame {frame} (truncated frame)"
                ))
            }),
        }
    }

    /// The timestep of the file's first frame (0 for an empty file), without reading the rest.
    fn first_timestep(&mut self) -> Result<u64, DumpError> {
        match self.next_line()? {
            Some("ITEM: TIMESTEP") => {
                let t = self.required("ITEM: TIMESTEP")?;
                t.parse()
                    .map_err(|_| self.error(format!("expected a timestep, found '{}'", clip(&t))))
            }
            Some(other) => {
                let other = clip(other);
                Err(self.error(format!(
                    "expected 'ITEM: TIMESTEP' (a LAMMPS dump local frame), found '{other}'"
                )))
            }
            None => Ok(0),
        }
    }

    /// The next frame, `None` at a clean end of the file.
    pub fn next_frame(&mut self) -> Result<Option<ContactFrame>, DumpError> {
        let Some(first) = self.next_line()?.map(str::to_string) else {
            return Ok(None);
        };
        if first != "ITEM: TIMESTEP" {
            return Err(self.error(format!(
                "expected 'ITEM: TIMESTEP' (a LAMMPS dump local frame), found '{}'",
                clip(&first)
            )));
        }
        let timestep = self.required("ITEM: TIMESTEP")?;
        let timestep: u64 = timestep
            .parse()
            .map_err(|_| self.error(format!("expected a timestep, found '{}'", clip(&timestep))))?;
        let label_line = self.required("the timestep")?;
        let Some(label) = label_line.strip_prefix("ITEM: NUMBER OF ") else {
            return Err(self.error(format!(
                "expected 'ITEM: NUMBER OF ENTRIES', found '{}'",
                clip(&label_line)
            )));
        };
        let label = label.trim().to_string();
        let count = self.required(&label_line)?;
        let count: usize = count.parse().map_err(|_| {
            self.error(format!(
                "expected the number of entries, found '{}'",
                clip(&count)
            ))
        })?;
        let mut header = self.required("the number of entries")?;
        if header.starts_with("ITEM: BOX BOUNDS") {
            for _ in 0..3 {
                self.required("ITEM: BOX BOUNDS")?;
            }
            header = self.required("the box bounds")?;
        }
        let prefix = format!("ITEM: {label}");
        let Some(columns) = header.strip_prefix(&prefix) else {
            return Err(self.error(format!(
                "expected '{prefix}' and the column names, found '{}'",
                clip(&header)
            )));
        };
        let names: Vec<String> = columns.split_whitespace().map(String::from).collect();
        let layout = self.layout(&names)?;
        let mut frame = ContactFrame {
            source: self.path.clone(),
            index_in_file: self.frames_read,
            timestep,
            normal: matches!(layout.force, Forces::Split(..)).then(Vec::new),
            ..Default::default()
        };
        let (block, starts) = self.entry_lines(count, timestep)?;
        let first_line = self.line_no + 1 - count;
        let path = self.path.as_str();
        // Parsed in parallel blocks of lines, kept in file order; the first bad line is named.
        let parts: Vec<Result<ContactFrame, DumpError>> = (0..count.div_ceil(PARSE_BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut part = ContactFrame {
                    normal: frame.normal.clone(),
                    ..Default::default()
                };
                let mut values = Vec::with_capacity(layout.width);
                for k in b * PARSE_BLOCK..((b + 1) * PARSE_BLOCK).min(count) {
                    // Cut in place, with the block's later bytes behind the line.
                    let fields = crate::io::decimal::fields_followed(
                        &block[starts[k]..],
                        starts[k + 1] - starts[k],
                    );
                    values.clear();
                    values.extend(fields.map(crate::io::decimal::parse_f64));
                    entry(&layout, &values, first_line + k, &mut part).map_err(|message| {
                        DumpError {
                            file: path.to_string(),
                            line: first_line + k,
                            message,
                            truncated: false,
                        }
                    })?;
                }
                Ok(part)
            })
            .collect();
        for part in parts {
            frame.append(part?);
        }
        self.frames_read += 1;
        Ok(Some(frame))
    }

    /// The next `count` lines, the entries of a frame, as one block and each line's start
    /// (and the block's end). Taken from the reader's buffer a buffer at a time, the lines
    /// found with `memchr`; a blank line is not an entry.
    fn entry_lines(
        &mut self,
        count: usize,
        timestep: u64,
    ) -> Result<(Vec<u8>, Vec<usize>), DumpError> {
        let mut block = Vec::new();
        // The count is the file's word: reserve for what a buffer holds, grow with what comes.
        let mut starts = Vec::with_capacity(count.min(1 << 20) + 1);
        let mut line_start = 0;
        let fail = |line: usize, message: String, truncated: bool| DumpError {
            file: self.path.clone(),
            line,
            message,
            truncated,
        };
        let mut line_no = self.line_no;
        while starts.len() < count {
            let buf = match self.input.fill_buf() {
                Ok(b) => b,
                Err(e) => return Err(fail(line_no + 1, format!("cannot read: {e}"), false)),
            };
            if buf.is_empty() {
                if line_start < block.len() {
                    // A last line without its newline.
                    starts.push(line_start);
                    line_no += 1;
                }
                if starts.len() == count {
                    break;
                }
                let k = starts.len();
                let message = format!("the file ends after {k} of the {count} entries of timestep {timestep} (truncated frame)");
                return Err(fail(line_no, message, true));
            }
            let (base, mut used) = (block.len(), buf.len());
            for nl in memchr::memchr_iter(b'\n', buf) {
                line_no += 1;
                // A line that began in an earlier buffer holds more than white space.
                if line_start >= base
                    && buf[line_start - base..nl]
                        .iter()
                        .all(u8::is_ascii_whitespace)
                {
                    return Err(fail(
                        line_no,
                        "expected an entry, found a blank line".into(),
                        false,
                    ));
                }
                starts.push(line_start);
                line_start = base + nl + 1;
                if starts.len() == count {
                    used = nl + 1;
                    break;
                }
            }
            block.extend_from_slice(&buf[..used]);
            self.input.consume(used);
        }
        self.line_no = line_no;
        starts.push(block.len());
        Ok((block, starts))
    }

    /// Each key's column, from the header's names.
    fn layout(&self, names: &[String]) -> Result<Layout, DumpError> {
        let find = |key: ContactKey| {
            let name = self.map.name_of(key);
            names.iter().position(|n| *n == name)
        };
        // Unnamed columns of one compute, as many as LIGGGHTS' default pair/gran/local writes
        // (22 and the history's): read as that layout.
        let default = self.map.columns.is_empty()
            && find(ContactKey::Id1).is_none()
            && liggghts_local::single_compute(names).is_some_and(|c| c.2 >= 22);
        match &self.map.liggghts {
            Some(k) => {
                let keywords: Vec<&str> = k.iter().map(String::as_str).collect();
                return self.liggghts_layout(names, &keywords);
            }
            None if default => return self.liggghts_layout(names, &liggghts_local::DEFAULT),
            None => {}
        }
        let three = |keys: [ContactKey; 3]| -> Option<[usize; 3]> {
            Some([find(keys[0])?, find(keys[1])?, find(keys[2])?])
        };
        use ContactKey::*;
        let missing = |what: &str| {
            self.error(format!(
                "{what}: the columns are {}; name them with a column map, e.g. id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],fny=c_pf[3],fnz=c_pf[4],ftx=c_pf[5],fty=c_pf[6],ftz=c_pf[7] (LAMMPS gran styles: pair/local fx fy fz are the normal part, p1 p2 p3 the tangential)",
                names.join(" ")
            ))
        };
        let (Some(i1), Some(i2)) = (find(Id1), find(Id2)) else {
            return Err(missing(&format!(
                "no '{}' and '{}' columns (the two particles' ids)",
                self.map.name_of(Id1),
                self.map.name_of(Id2)
            )));
        };
        let force = match (three([Fx, Fy, Fz]), three([Fnx, Fny, Fnz])) {
            (_, Some(n)) => Forces::Split(n, three([Ftx, Fty, Ftz])),
            (Some(t), None) => Forces::Total(t),
            (None, None) => {
                return Err(missing(
                    "no force columns (fx fy fz, or fnx fny fnz with ftx fty ftz)",
                ))
            }
        };
        Ok(Layout {
            id: [i1, i2],
            force,
            width: names.len(),
        })
    }

    /// The layout of LIGGGHTS `compute pair/gran/local` with `keywords`, in a header of that
    /// compute's columns.
    fn liggghts_layout(&self, names: &[String], keywords: &[&str]) -> Result<Layout, DumpError> {
        let Some((_, first, width)) = liggghts_local::single_compute(names) else {
            return Err(self.error(format!(
                "LIGGGHTS pair/gran/local columns are read from a header of one compute's columns c_ID[1] … c_ID[K] in order (dump … local … c_ID[*]); the columns are {}",
                names.join(" ")
            )));
        };
        let o = liggghts_local::offsets(keywords, width).map_err(|e| {
            self.error(format!(
                "LIGGGHTS pair/gran/local with keywords {}: {e}; say the compute's keywords with a column map liggghts=KEYWORD+… (e.g. liggghts=pos+id+force)",
                keywords.join(" ")
            ))
        })?;
        let three = |at: usize| [first + at, first + at + 1, first + at + 2];
        let force = match o.force {
            liggghts_local::Force::Total(f) => Forces::Total(three(f)),
            liggghts_local::Force::Split(n, t) => Forces::Split(three(n), Some(three(t))),
        };
        Ok(Layout {
            id: [first + o.ids[0], first + o.ids[1]],
            force,
            width: names.len(),
        })
    }
}

/// Lines of entries each thread parses at a time.
const PARSE_BLOCK: usize = 1 << 14;

impl ContactFrame {
    /// `part`'s entries after these.
    fn append(&mut self, mut part: ContactFrame) {
        self.id1.append(&mut part.id1);
        self.id2.append(&mut part.id2);
        self.force.append(&mut part.force);
        if let (Some(all), Some(more)) = (self.normal.as_mut(), part.normal.as_mut()) {
            all.append(more);
        }
        self.lines.append(&mut part.lines);
        self.neighbour_pairs += part.neighbour_pairs;
    }
}

/// One entry's values (on line `line`) kept, or counted as a neighbour pair when its force is
/// zero; the message of a bad value.
fn entry(
    layout: &Layout,
    values: &[Option<f64>],
    line: usize,
    frame: &mut ContactFrame,
) -> Result<(), String> {
    if values.len() != layout.width {
        return Err(format!(
            "expected {} values (one per column), found {}",
            layout.width,
            values.len()
        ));
    }
    let value =
        |k: usize| values[k].ok_or_else(|| format!("column {}: expected a finite number", k + 1));
    let vector = |c: [usize; 3]| -> Result<[f64; 3], String> {
        Ok([value(c[0])?, value(c[1])?, value(c[2])?])
    };
    let id = |k: usize| -> Result<u64, String> {
        let v = value(k)?;
        if v >= 1.0 && v.fract() == 0.0 && v < 9.0e15 {
            Ok(v as u64)
        } else {
            Err(format!(
                "column {}: expected a particle id (a whole number ≥ 1), found {v}",
                k + 1
            ))
        }
    };
    let (force, normal) = match layout.force {
        Forces::Total(c) => (vector(c)?, None),
        Forces::Split(n, t) => {
            let fn_ = vector(n)?;
            let ft = t.map(vector).transpose()?.unwrap_or([0.0; 3]);
            ([fn_[0] + ft[0], fn_[1] + ft[1], fn_[2] + ft[2]], Some(fn_))
        }
    };
    if force == [0.0; 3] {
        frame.neighbour_pairs += 1;
        return Ok(());
    }
    frame.id1.push(id(layout.id[0])?);
    frame.id2.push(id(layout.id[1])?);
    frame.force.push(force);
    if let (Some(all), Some(n)) = (frame.normal.as_mut(), normal) {
        all.push(n);
    }
    frame.lines.push(line);
    Ok(())
}

/// The frames of several contact files in order, handed out by timestep to the atom frames
/// that match them.
pub struct ContactStream {
    files: std::vec::IntoIter<std::path::PathBuf>,
    map: ContactColumnMap,
    reader: Option<ContactReader>,
    /// A frame read ahead: the next atom frame may want it.
    ahead: Option<ContactFrame>,
    /// Timesteps of contact frames no atom frame asked for.
    pub unused: Vec<u64>,
}

impl ContactStream {
    /// The files in the order of their first timesteps (a shell's glob sorts `pairs.1000`
    /// before `pairs.200`), each opened once to read it.
    pub fn open(files: &[std::path::PathBuf], map: ContactColumnMap) -> Result<Self, DumpError> {
        let mut keyed = Vec::with_capacity(files.len());
        for f in files {
            let first = ContactReader::open(f, map.clone())?.first_timestep()?;
            keyed.push((first, f.clone()));
        }
        keyed.sort_by_key(|(t, _)| *t);
        Ok(ContactStream {
            files: keyed
                .into_iter()
                .map(|(_, f)| f)
                .collect::<Vec<_>>()
                .into_iter(),
            map,
            reader: None,
            ahead: None,
            unused: Vec::new(),
        })
    }

    fn next(&mut self) -> Result<Option<ContactFrame>, DumpError> {
        if let Some(f) = self.ahead.take() {
            return Ok(Some(f));
        }
        loop {
            if let Some(r) = self.reader.as_mut() {
                if let Some(f) = r.next_frame()? {
                    return Ok(Some(f));
                }
            }
            match self.files.next() {
                Some(p) => self.reader = Some(ContactReader::open(p, self.map.clone())?),
                None => return Ok(None),
            }
        }
    }

    /// Reads the frames no atom frame has asked for yet into [`Self::unused`] (after the last
    /// atom frame, when every frame was analysed).
    pub fn drain(&mut self) -> Result<(), DumpError> {
        while let Some(f) = self.next()? {
            self.unused.push(f.timestep);
        }
        Ok(())
    }

    /// The contact frame of `timestep`, passing over earlier ones (timesteps rise through the
    /// files); an error naming the atom frame when the files have none.
    pub fn frame_at(&mut self, timestep: u64, atoms: &str) -> Result<ContactFrame, DumpError> {
        let mut last = None;
        while let Some(f) = self.next()? {
            if f.timestep == timestep {
                return Ok(f);
            }
            if f.timestep > timestep {
                let file = f.source.clone();
                self.ahead = Some(f);
                return Err(DumpError::in_file(&file, format!("has no frame at timestep {timestep} of {atoms}: the next is {} (each analysed atom frame needs the contact frame of its timestep)", self.ahead.as_ref().map_or(0, |a| a.timestep))));
            }
            self.unused.push(f.timestep);
            last = Some(f.source);
        }
        Err(DumpError::in_file(
            &last.unwrap_or_else(|| "the contact files".into()),
            format!("end before timestep {timestep} of {atoms} (each analysed atom frame needs the contact frame of its timestep)"),
        ))
    }
}

fn clip(s: &str) -> String {
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAMMPS: &str = "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ENTRIES\n3\nITEM: BOX BOUNDS pp pp pp\n0 5\n0 5\n0 5\nITEM: ENTRIES index c_pi[1] c_pi[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6] c_pf[7]\n1 3 7 0.99 1.5 -2 0.5 0.1 0 0\n2 3 9 1.2 -0 0 0 0 0 0\n3 4 7 0.98 0 0 3 0 0.2 0\n";
    const MAP: &str = "id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],fny=c_pf[3],fnz=c_pf[4],ftx=c_pf[5],fty=c_pf[6],ftz=c_pf[7]";

    fn read(text: &str, map: &str) -> Result<Vec<ContactFrame>, DumpError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pairs.dump");
        std::fs::write(&path, text).unwrap();
        let mut r = ContactReader::open(&path, map.parse().unwrap())?;
        let mut frames = Vec::new();
        while let Some(f) = r.next_frame()? {
            frames.push(f);
        }
        Ok(frames)
    }

    #[test]
    fn a_lammps_dump_local_gives_its_touching_entries_with_the_split_forces() {
        let frames = read(&(LAMMPS.to_string() + LAMMPS), MAP).unwrap();
        assert_eq!(frames.len(), 2);
        let f = &frames[1];
        assert_eq!((f.timestep, f.index_in_file, f.neighbour_pairs), (10, 1, 1));
        assert_eq!((f.id1.clone(), f.id2.clone()), (vec![3, 4], vec![7, 7]));
        assert_eq!(f.force, vec![[1.6, -2.0, 0.5], [0.0, 0.2, 3.0]]);
        assert_eq!(f.normal, Some(vec![[1.5, -2.0, 0.5], [0.0, 0.0, 3.0]]));
        assert_eq!(f.lines, vec![22, 24]);
    }

    /// One LIGGGHTS pair/gran/local entry of ids 3 and 7, force (1.5, −2, 0.5) on 3, in the
    /// columns of `keywords` (every other column 0.25, the periodicity flag 0).
    fn liggghts_file(keywords: &[&str], history: usize) -> String {
        let widths = |k: &str| match k {
            "pos" | "vel" => 6,
            "id" | "force" | "torque" => 3,
            "history" => history,
            _ => 1,
        };
        let mut values = Vec::new();
        for k in liggghts_local::DEFAULT {
            if !keywords.contains(&k) {
                continue;
            }
            match k {
                "id" => values.extend(["3", "7", "0"].map(String::from)),
                "force" => values.extend(["1.5", "-2", "0.5"].map(String::from)),
                _ => values.extend((0..widths(k)).map(|_| "0.25".to_string())),
            }
        }
        let names: Vec<String> = (1..=values.len()).map(|k| format!("c_fc[{k}]")).collect();
        format!(
            "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp pp\n0 5\n0 5\n0 5\nITEM: ENTRIES {}\n{}\n",
            names.join(" "),
            values.join(" ")
        )
    }

    #[test]
    fn liggghts_pair_gran_local_is_read_from_its_keywords_or_its_default_width() {
        let want = |f: &ContactFrame| {
            assert_eq!((f.id1[0], f.id2[0]), (3, 7));
            assert_eq!((f.force[0], f.normal.is_none()), ([1.5, -2.0, 0.5], true));
        };
        // `compute fc all pair/gran/local` (every default keyword, 3 history values): no map.
        want(&read(&liggghts_file(&liggghts_local::DEFAULT, 3), "").unwrap()[0]);
        // `compute fc all pair/gran/local id pos force`: the keywords say it.
        let text = liggghts_file(&["pos", "id", "force"], 0);
        want(&read(&text, "liggghts=id+pos+force").unwrap()[0]);
        // Twelve unnamed columns are not guessed at; wrong keywords are refused with the widths.
        let e = read(&text, "").unwrap_err().to_string();
        assert!(e.contains("no 'id1' and 'id2' columns"), "{e}");
        let e = read(&text, "liggghts=id+force").unwrap_err().to_string();
        assert!(e.contains("give 6 columns, and the compute has 12"), "{e}");
        assert!(e.contains("liggghts=KEYWORD"), "{e}");
        let e = "liggghts=id+forc".parse::<ContactColumnMap>().unwrap_err();
        assert!(e.contains("'forc' is not a keyword"), "{e}");
        assert!("liggghts=id+force,id1=x"
            .parse::<ContactColumnMap>()
            .is_err());
    }

    #[test]
    fn columns_named_after_their_keys_need_no_map() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n1\nITEM: ENTRIES id1 id2 fx fy fz\n1 2 0 0 -1\n";
        let f = &read(text, "").unwrap()[0];
        assert_eq!(
            (f.id1[0], f.id2[0], f.force[0], f.normal.is_none()),
            (1, 2, [0.0, 0.0, -1.0], true)
        );
    }

    #[test]
    fn bad_files_are_refused_with_their_line_and_what_was_expected() {
        let e = read(LAMMPS, "").unwrap_err();
        assert_eq!(e.line, 9);
        assert!(
            e.message.contains("no 'id1' and 'id2' columns") && e.message.contains("c_pi[1]"),
            "{e}"
        );
        let cut = &LAMMPS[..LAMMPS.len() - 25];
        let e = read(cut, MAP).unwrap_err();
        assert!(
            e.truncated && e.message.contains("2 of the 3 entries"),
            "{e}"
        );
        let e = read(&LAMMPS.replace("3 4 7", "3 4.5 7"), MAP).unwrap_err();
        assert_eq!(e.line, 12);
        assert!(
            e.message.contains("column 2: expected a particle id"),
            "{e}"
        );
        let e = read(&LAMMPS.replace("0.98 0 0 3", "0.98 0 nan 3"), MAP).unwrap_err();
        assert!(
            e.message.contains("column 6: expected a finite number"),
            "{e}"
        );
        // A count far beyond the file is a truncated frame, not an allocation of its size.
        let e = read(
            &LAMMPS.replace("\n3\nITEM: BOX", "\n99999999999999\nITEM: BOX"),
            MAP,
        )
        .unwrap_err();
        assert!(
            e.truncated && e.message.contains("3 of the 99999999999999 entries"),
            "{e}"
        );
        let e = read("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n", MAP).unwrap_err();
        assert!(
            e.message.contains("ITEM: NUMBER OF ATOMS") || e.truncated,
            "{e}"
        );
        assert!("id3=x"
            .parse::<ContactColumnMap>()
            .unwrap_err()
            .contains("expected id1, id2"));
        assert!("id1=a,id1=b"
            .parse::<ContactColumnMap>()
            .unwrap_err()
            .contains("twice"));
    }
}
