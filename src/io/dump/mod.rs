//! Streaming reader for LAMMPS / LIGGGHTS text dumps (`dump custom`, `dump atom`), plain or gzip.
//!
//! Format (LAMMPS `dump` doc, docs/reference.md §3): repeated frames of
//! `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS <flags>`, `ITEM: ATOMS <columns>`
//! followed by one line per atom. Other `ITEM:` sections (`UNITS`, `TIME`, `LABEL`, …) are skipped.
//! Columns are found by name, numbers may be `%g`, lines may end in spaces.
//!
//! One frame is held in memory at a time; atom lines of a frame are parsed in parallel, straight
//! into the frame's columns (`rows`).

mod overlap;
mod rows;
mod table;
mod xyz;

use crate::frame::{Frame, SimBox};
use crate::io::decimal::{fields, parse_f64, parse_u64};
use rayon::prelude::*;
use rows::{parse_lines, Rows};
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

pub use super::error::DumpError;

/// How to read files whose dumps lack something.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Radius (file length units) for every atom when the dump has neither `radius` nor
    /// `diameter` (e.g. `dump atom`). Ignored when the dump has a size column.
    pub radius_override: Option<f64>,
    /// The box (`--box`) for formats that store none (VTK, `.xyzd`); formats with a box keep
    /// their own and say so.
    pub simbox: Option<SimBox>,
    /// What becomes of a particle whose centre lies outside a non-periodic face.
    pub outside: Outside,
    /// A factor every radius is multiplied by as it is read (any format): for files whose
    /// stored sizes are not the touching ones (a packing-generation file can touch at 1.0008
    /// times its stored diameters). None: the sizes as stored.
    pub diameter_scale: Option<f64>,
}

/// A particle whose centre lies beyond a wall (a non-periodic face of the box) cannot be
/// where the walls are, and its Voronoi cell and its share of the volume are undefined: the
/// frame is refused, naming the particle and its line, or the particle is left out, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Outside {
    #[default]
    Refuse,
    Drop,
}

crate::named::named_choices!(Outside, "outside policy", [Refuse => "refuse", Drop => "drop"]);

/// How far beyond a face a centre may lie before it is outside, relative to the box length:
/// the rounding of positions and bounds printed to different precisions.
const FACE_SLACK: f64 = 1e-9;

/// The first non-periodic axis across whose faces `p` lies (beyond [`FACE_SLACK`]).
fn beyond_walls(simbox: &SimBox, p: &[f64; 3]) -> Option<usize> {
    let l = simbox.lengths();
    (0..3).find(|&a| {
        let slack = FACE_SLACK * l[a];
        !simbox.periodic[a] && (p[a] < simbox.lo[a] - slack || p[a] > simbox.hi[a] + slack)
    })
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PositionKind {
    /// `x y z`: box coordinates, possibly slightly outside the box.
    Plain,
    /// `xu yu zu`: unwrapped box coordinates.
    Unwrapped,
    /// `xs ys zs`: fractions of the box edge.
    Scaled,
    /// `xsu ysu zsu`: unwrapped fractions.
    ScaledUnwrapped,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum SizeKind {
    Radius(usize),
    Diameter(usize),
    Fixed(f64),
}

/// Where the needed values sit in an atom line.
#[derive(Clone, Debug)]
struct Columns {
    /// Where the names came from, for messages: `'ITEM: ATOMS'`, the table's header, ….
    header: &'static str,
    count: usize,
    /// For each column, which of (x, y, z, size, id, type) it holds, or u8::MAX.
    roles: Vec<u8>,
    id: Option<usize>,
    kind: Option<usize>,
    pos: [usize; 3],
    pos_kind: PositionKind,
    size: SizeKind,
}

/// The text formats read line by line.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TextKind {
    /// LAMMPS/LIGGGHTS `ITEM:` dumps.
    Dump,
    /// A delimited table with a header ([`table`]).
    Table(table::Delimiter),
    /// XYZ or extended XYZ ([`xyz`]).
    Xyz,
}

/// What the reader tries, for the message about a file that is none of them.
const FORMATS_TRIED: &str = "a LAMMPS/LIGGGHTS text dump ('ITEM: TIMESTEP' first), a LAMMPS binary dump, VTK (legacy or XML), a delimited table whose header names x, y, z (CSV), (extended) XYZ (the particle count on the first line), or a packing-generation .xyzd (named .xyzd, or with a packing.nfo beside it)";

/// The first bytes of a file as text: printable ASCII kept, anything else shown as `.`.
fn printable(head: &[u8]) -> String {
    head.iter()
        .take(32)
        .map(|&c| {
            if (0x20..0x7f).contains(&c) {
                c as char
            } else {
                '.'
            }
        })
        .collect()
}

/// The kind of a text file from its first non-blank line.
fn text_kind(head: &[u8]) -> TextKind {
    let first = head
        .split(|&c| c == b'\n')
        .map(trim_line)
        .find(|l| !l.is_empty())
        .unwrap_or_default();
    if first.starts_with(b"ITEM:") {
        return TextKind::Dump;
    }
    if !first.is_empty() && first.iter().all(u8::is_ascii_digit) {
        return TextKind::Xyz;
    }
    match table::sniff(head) {
        Some(d) => TextKind::Table(d),
        None => TextKind::Dump,
    }
}

/// Reads frames one at a time from one dump file.
pub struct DumpReader {
    path: String,
    input: Box<dyn BufRead + Send>,
    options: ReadOptions,
    /// Number of the last line read (1-based).
    line_no: usize,
    frames_read: usize,
    line: Vec<u8>,
    /// A line read ahead while looking for the end of a skipped section.
    pending: Option<Vec<u8>>,
    block: Vec<u8>,
    starts: Vec<usize>,
    /// Bytes per segment of a parsed atom block ([`overlap`]).
    segment_bytes: usize,
    skipped_last: bool,
    /// A LAMMPS binary dump (detected by its magic string): frames are read by
    /// [`super::binary`], and `binary_offset` counts the bytes read.
    binary: bool,
    binary_offset: u64,
    /// Column names of the last binary frame that had them.
    binary_columns: Option<String>,
    /// The one frame of a single-frame format (VTK, `.xyzd`), read whole at open and handed
    /// out by the first `next_frame`.
    single: Option<Frame>,
    /// Whether this file is a single-frame format.
    is_single: bool,
    /// Which text format the lines are in.
    text: TextKind,
    /// Non-fatal findings (duplicated column names, old-style box header), printed by the caller.
    pub warnings: Vec<String>,
    /// The timestep of the frame read or skipped last (dumps only; single-frame formats store
    /// none).
    pub last_timestep: Option<u64>,
}

/// Frames smaller than this stay on one thread in the passes over their columns: waking the
/// pool costs more than they do.
const MIN_LEN: usize = 16384;

fn trim_line(b: &[u8]) -> &[u8] {
    let mut end = b.len();
    while end > 0 && b[end - 1].is_ascii_whitespace() {
        end -= 1;
    }
    let mut start = 0;
    while start < end && b[start].is_ascii_whitespace() {
        start += 1;
    }
    &b[start..end]
}

fn show(b: &[u8]) -> String {
    let s = String::from_utf8_lossy(trim_line(b));
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s.into_owned()
    }
}

impl DumpReader {
    /// Opens a dump; gzip and zstd are detected by their magic bytes, not the file name.
    pub fn open(path: impl AsRef<Path>, options: ReadOptions) -> Result<Self, DumpError> {
        let p = path.as_ref();
        let name = p.display().to_string();
        let file = File::open(p).map_err(|e| DumpError {
            file: name.clone(),
            line: 0,
            message: format!("cannot open: {e}"),
            truncated: false,
        })?;
        Self::detect(name, Box::new(file), options)
    }

    /// Reads a dump from any byte stream, plain or compressed (detected by content);
    /// `name` is used in error messages.
    pub fn detect(
        name: impl Into<String>,
        source: Box<dyn Read + Send>,
        options: ReadOptions,
    ) -> Result<Self, DumpError> {
        let name = name.into();
        let err = |m: String| DumpError {
            file: name.clone(),
            line: 0,
            message: m,
            truncated: false,
        };
        let raw = BufReader::with_capacity(1 << 20, source);
        let (mut input, _) =
            super::compressed::decompressed(raw).map_err(|e| err(format!("cannot read: {e}")))?;
        let mut warnings_for_box = None;
        let head = input
            .fill_buf()
            .map_err(|e| err(format!("cannot read: {e}")))?;
        let binary = super::binary::looks_binary(head);
        let vtk = head.starts_with(b"# vtk DataFile") || {
            let t = trim_line(&head[..head.len().min(64)]);
            t.starts_with(b"<?xml") || t.starts_with(b"<VTKFile")
        };
        // Text never holds a NUL byte; raw doubles almost always do within 4 KiB. Binary
        // content is a .xyzd file only by its name or its packing.nfo, never by elimination.
        let raw_doubles = !binary
            && !vtk
            && !trim_line(&head[..head.len().min(64)]).starts_with(b"ITEM:")
            && head[..head.len().min(4096)].contains(&0);
        if raw_doubles {
            let path = Path::new(&name);
            let named = path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("xyzd"));
            if !named && !path.with_file_name("packing.nfo").is_file() {
                return Err(err(format!(
                    "not a format granpack reads: binary content (first bytes '{}') that is none of {FORMATS_TRIED}",
                    printable(head)
                )));
            }
        }
        if vtk || raw_doubles {
            let mut bytes = Vec::new();
            input
                .read_to_end(&mut bytes)
                .map_err(|e| err(format!("read error: {e}")))?;
            let (mut frame, note) = if vtk {
                super::vtk::read_vtk(&name, &bytes, options.simbox.as_ref())?
            } else {
                super::single::read_xyzd(&name, &bytes, options.simbox.as_ref())?
            };
            if let Some(s) = options.diameter_scale {
                frame.radii.iter_mut().for_each(|r| *r *= s);
            }
            let mut reader = Self::from_reader(name, Box::new(std::io::empty()), options);
            reader.warnings.extend(note);
            let frame = reader.single_inside_walls(frame)?;
            reader.single = Some(frame);
            reader.is_single = true;
            return Ok(reader);
        }
        let text = if binary {
            TextKind::Dump
        } else {
            text_kind(head)
        };
        if options.simbox.is_some() && text == TextKind::Dump {
            warnings_for_box = Some(format!(
                "{name}: {} is ignored: the file stores its own box",
                crate::setting::Setting::Box
            ));
        }
        let mut reader = Self::from_reader(name, input, options);
        reader.binary = binary;
        reader.text = text;
        reader.warnings.extend(warnings_for_box);
        Ok(reader)
    }

    /// Reads a dump from any buffered source; `name` is used in error messages.
    pub fn from_reader(
        name: impl Into<String>,
        input: Box<dyn BufRead + Send>,
        options: ReadOptions,
    ) -> Self {
        DumpReader {
            path: name.into(),
            input,
            options,
            line_no: 0,
            frames_read: 0,
            line: Vec::new(),
            pending: None,
            block: Vec::new(),
            starts: Vec::new(),
            segment_bytes: overlap::SEGMENT_BYTES,
            skipped_last: false,
            binary: false,
            binary_offset: 0,
            binary_columns: None,
            single: None,
            is_single: false,
            text: TextKind::Dump,
            warnings: Vec::new(),
            last_timestep: None,
        }
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    fn error(&self, line: usize, message: impl Into<String>) -> DumpError {
        DumpError {
            file: self.path.clone(),
            line,
            message: message.into(),
            truncated: false,
        }
    }

    /// A frame's atom block of `lines` lines is read where `n` were announced: refused as
    /// truncated when short (`what` says how), else [`Self::counted`].
    fn block_done(
        &mut self,
        lines: usize,
        n: usize,
        parse: bool,
        what: impl FnOnce() -> String,
    ) -> Result<bool, DumpError> {
        self.line_no += lines;
        if lines < n {
            return Err(self.truncated(what()));
        }
        Ok(self.counted(parse))
    }

    /// Counts a frame read; whether it is to be parsed (false: the selection skips it, and
    /// the next read need not look back into it).
    fn counted(&mut self, parse: bool) -> bool {
        self.frames_read += 1;
        if !parse {
            self.skipped_last = true;
        }
        parse
    }

    fn truncated(&self, message: impl Into<String>) -> DumpError {
        DumpError {
            file: self.path.clone(),
            line: self.line_no,
            message: message.into(),
            truncated: true,
        }
    }

    /// Reads the next line into `self.line`; `false` at end of file.
    fn next_line(&mut self) -> Result<bool, DumpError> {
        if let Some(p) = self.pending.take() {
            self.line = p;
            return Ok(true);
        }
        self.line.clear();
        let n = self
            .input
            .read_until(b'\n', &mut self.line)
            .map_err(|e| self.error(self.line_no + 1, format!("read error: {e}")))?;
        if n == 0 {
            return Ok(false);
        }
        self.line_no += 1;
        Ok(true)
    }

    /// The next non-blank line, or `None` at end of file.
    fn next_nonblank(&mut self) -> Result<Option<Vec<u8>>, DumpError> {
        loop {
            if !self.next_line()? {
                return Ok(None);
            }
            if !trim_line(&self.line).is_empty() {
                return Ok(Some(trim_line(&self.line).to_vec()));
            }
        }
    }

    /// The value line that must follow an `ITEM:` header.
    fn value_line(&mut self, item: &str) -> Result<Vec<u8>, DumpError> {
        match self.next_nonblank()? {
            Some(l) if l.starts_with(b"ITEM:") => Err(self.error(
                self.line_no,
                format!("expected the value of 'ITEM: {item}', found '{}'", show(&l)),
            )),
            Some(l) => Ok(l),
            None => Err(self.truncated(format!(
                "file ends after 'ITEM: {item}' in frame {} (truncated frame)",
                self.frames_read
            ))),
        }
    }

    /// Frames read or skipped so far: the index in the file of the next one.
    pub fn frames_read(&self) -> usize {
        self.frames_read
    }

    /// Reads the next frame. `Ok(None)` at a clean end of file.
    pub fn next_frame(&mut self) -> Result<Option<Frame>, DumpError> {
        self.read_frame(true)
    }

    /// Reads past the next frame without parsing its atoms; `Ok(false)` at end of file.
    pub fn skip_frame(&mut self) -> Result<bool, DumpError> {
        Ok(self.read_frame(false)?.is_some() || self.skipped_last)
    }

    fn read_frame(&mut self, parse: bool) -> Result<Option<Frame>, DumpError> {
        self.skipped_last = false;
        if self.binary {
            return self.read_binary_frame(parse);
        }
        match self.text {
            TextKind::Table(d) => return self.read_table_frame(d, parse),
            TextKind::Xyz => return self.read_xyz_frame(parse),
            TextKind::Dump => {}
        }
        if self.is_single {
            let f = self.single.take();
            if f.is_some() {
                self.frames_read += 1;
                self.skipped_last = !parse;
            }
            return Ok(if parse { f } else { None });
        }
        let frame_index = self.frames_read;
        let mut timestep: Option<u64> = None;
        let mut natoms: Option<(usize, usize)> = None;
        let mut simbox: Option<SimBox> = None;
        // The last `ITEM:` header seen in this frame: a file that ends after one is truncated.
        let mut last_item: Option<String> = None;
        let first_line;
        // Header sections until ITEM: ATOMS.
        let columns_line = loop {
            let Some(l) = self.next_nonblank()? else {
                if last_item.is_none() {
                    if self.frames_read == 0 {
                        return Err(self.error(0, "empty file: expected a LAMMPS/LIGGGHTS dump starting with 'ITEM: TIMESTEP'"));
                    }
                    return Ok(None);
                }
                return Err(self.truncated(format!(
                    "file ends in the header of frame {frame_index} after '{}' (truncated frame): expected the rest of the header up to 'ITEM: ATOMS' and its atom lines",
                    format!("ITEM: {}", last_item.unwrap_or_default()).trim_end()
                )));
            };
            let lno = self.line_no;
            if !l.starts_with(b"ITEM:") {
                if self.frames_read == 0 && timestep.is_none() && l.iter().any(|&c| c == 0) {
                    return Err(self.error(lno, "binary content that is neither text nor a LAMMPS binary dump with its magic string: binary dumps written before LAMMPS named their columns (2020) cannot be read; convert them with LAMMPS' tools/binary2txt"));
                }
                if self.frames_read == 0 && timestep.is_none() {
                    return Err(self.error(
                        lno,
                        format!(
                            "not a format granpack reads: found '{}', while a file must be one of {FORMATS_TRIED}",
                            show(&l)
                        ),
                    ));
                }
                return Err(self.error(lno, format!(
                    "expected an 'ITEM:' line in the header of frame {frame_index}, found '{}'{}",
                    show(&l),
                    if timestep.is_none() { " (more atom lines than NUMBER OF ATOMS says?)" } else { "" }
                )));
            }
            let item = String::from_utf8_lossy(trim_line(&l[5..])).into_owned();
            last_item = Some(item.clone());
            if item == "TIMESTEP" {
                let v = self.value_line("TIMESTEP")?;
                let t = parse_u64(&v).ok_or_else(|| {
                    self.error(
                        self.line_no,
                        format!(
                            "expected a non-negative integer timestep, found '{}'",
                            show(&v)
                        ),
                    )
                })?;
                timestep = Some(t);
            } else if item == "NUMBER OF ATOMS" {
                let v = self.value_line("NUMBER OF ATOMS")?;
                let n = parse_u64(&v).ok_or_else(|| {
                    self.error(
                        self.line_no,
                        format!(
                            "expected a non-negative integer atom count, found '{}'",
                            show(&v)
                        ),
                    )
                })? as usize;
                natoms = Some((n, self.line_no));
            } else if item == "NUMBER OF ENTRIES" {
                return Err(self.error(lno, format!("a contact file (LAMMPS dump local: 'ITEM: NUMBER OF ENTRIES'), not an atom dump: give it with {} beside the atom dump of its timestep", crate::setting::Setting::Contacts)));
            } else if let Some(rest) = item.strip_prefix("BOX BOUNDS") {
                simbox = Some(self.read_box(rest.trim(), lno)?);
            } else if let Some(rest) = item.strip_prefix("ATOMS") {
                first_line = lno;
                break rest.trim().to_string();
            } else {
                // UNITS, TIME, LABEL, ... : skip to the next ITEM line.
                loop {
                    if !self.next_line()? {
                        break;
                    }
                    if trim_line(&self.line).starts_with(b"ITEM:") {
                        self.pending = Some(std::mem::take(&mut self.line));
                        break;
                    }
                }
            }
        };
        let Some(timestep) = timestep else {
            return Err(self.error(
                first_line,
                format!("frame {frame_index} has no 'ITEM: TIMESTEP' before 'ITEM: ATOMS'"),
            ));
        };
        self.last_timestep = Some(timestep);
        let Some((n, n_line)) = natoms else {
            return Err(self.error(
                first_line,
                format!("frame {frame_index} has no 'ITEM: NUMBER OF ATOMS' before 'ITEM: ATOMS'"),
            ));
        };
        let Some(simbox) = simbox else {
            return Err(self.error(
                first_line,
                format!("frame {frame_index} has no 'ITEM: BOX BOUNDS' before 'ITEM: ATOMS'"),
            ));
        };
        let columns = self.columns(&columns_line, first_line)?;

        let first_atom_line = self.line_no + 1;
        let preallocated = parse
            .then(|| Rows::zeroed(n, columns.kind.is_some()))
            .flatten();
        let block = match preallocated {
            Some(rows) => self.read_atoms_overlapped(rows, &columns)?,
            None => self.read_atoms_whole(n)?,
        };
        if let Some((k, line)) = block.header_line {
            return Err(self.error(first_atom_line + k, format!(
                "NUMBER OF ATOMS (line {n_line}) says {n}, but frame {frame_index} has only {k} atom lines before '{line}'"
            )));
        }
        let lines = block.lines;
        let what = || {
            format!("file ends inside frame {frame_index} (timestep {timestep}): NUMBER OF ATOMS (line {n_line}) says {n}, found {lines} atom lines (truncated frame)")
        };
        if !self.block_done(lines, n, parse, what)? {
            return Ok(None);
        }
        let frame = format!("frame {frame_index} (timestep {timestep})");
        let rows = match block.rows {
            Some(Ok(rows)) => rows,
            Some(Err((k, m))) => {
                return Err(self.bad_row(k, n, m, block.ends_with_newline, first_atom_line, &frame))
            }
            // Too many rows announced to hold before they are counted: read whole, then parsed.
            None => self.parse_block(n, &columns, first_atom_line, &frame)?,
        };
        self.assemble(
            rows,
            &columns,
            simbox,
            timestep,
            frame_index,
            Some(first_atom_line),
        )
        .map(Some)
    }

    /// Reads the next `n` lines (all up to the end of the file with `None`) in bulk into
    /// `self.block`, so that they can be parsed in parallel, noting the start of each in
    /// `self.starts` (which ends with the block's length); returns how many it read. A last
    /// line without its newline counts as a line. `self.line_no` is left to the caller.
    fn read_block(&mut self, n: Option<usize>) -> Result<usize, DumpError> {
        let (mut block, mut starts) = (
            std::mem::take(&mut self.block),
            std::mem::take(&mut self.starts),
        );
        let lines = self.read_lines_into(n, usize::MAX, &mut block, &mut starts);
        (self.block, self.starts) = (block, starts);
        lines
    }

    /// [`Self::read_block`] into `block` and `starts` (emptied first), ending early after the
    /// line that brings `block` to `max_bytes` or more.
    fn read_lines_into(
        &mut self,
        n: Option<usize>,
        max_bytes: usize,
        block: &mut Vec<u8>,
        starts: &mut Vec<usize>,
    ) -> Result<usize, DumpError> {
        let want = n.unwrap_or(usize::MAX);
        block.clear();
        starts.clear();
        starts.push(0);
        let mut newlines = 0usize;
        let mut full = false;
        while newlines < want && !full {
            let (file, line) = (&self.path, self.line_no + 1);
            let buf = self.input.fill_buf().map_err(|e| DumpError {
                file: file.clone(),
                line,
                message: format!("read error: {e}"),
                truncated: false,
            })?;
            if buf.is_empty() {
                break;
            }
            let mut take = buf.len();
            let (before, offset) = (newlines, block.len());
            for pos in memchr::memchr_iter(b'\n', buf) {
                newlines += 1;
                starts.push(offset + pos + 1);
                full = offset + pos + 1 >= max_bytes;
                if newlines == want || full {
                    take = pos + 1;
                    break;
                }
            }
            if let (true, true, Some(n)) = (block.is_empty(), newlines > before, n) {
                // Room for the whole block at the first buffer's bytes per line (+10 %), so a
                // block of hundreds of MB is not copied over and over as it grows. The count
                // is not checked yet (a corrupt header may claim anything): the room is capped
                // and only asked for, never required.
                let per_line = take as f64 / (newlines - before) as f64;
                let room = (per_line * 1.1 * n as f64)
                    .min(8e9)
                    .min(max_bytes as f64 + buf.len() as f64) as usize;
                let _ = block.try_reserve(room);
                let _ = starts.try_reserve(n.min(room / 2 + 1));
            }
            block.extend_from_slice(&buf[..take]);
            self.input.consume(take);
        }
        if starts.last() != Some(&block.len()) {
            starts.push(block.len());
        }
        Ok(starts.len() - 1)
    }

    /// The first `n` lines of the block as atoms of `columns`, parsed in parallel; the first
    /// bad line is reported at its line number (`first_line` is the block's first), a bad last
    /// line without its newline as a truncated `frame`.
    fn parse_block(
        &self,
        n: usize,
        columns: &Columns,
        first_line: usize,
        frame: &str,
    ) -> Result<Rows, DumpError> {
        let mut rows = Rows::with_len(n, columns.kind.is_some());
        match parse_lines(&self.block, &self.starts[..=n], columns, rows.columns()) {
            Ok(()) => Ok(rows),
            Err((k, m)) => {
                let ends_with_newline = self.block.last() == Some(&b'\n');
                Err(self.bad_row(k, n, m, ends_with_newline, first_line, frame))
            }
        }
    }

    /// The error of bad row `k` of `n` (`m` says what is wrong), the block's first line being
    /// `first_line`: a last line cut short by the end of the file is a truncated `frame`.
    fn bad_row(
        &self,
        k: usize,
        n: usize,
        m: String,
        ends_with_newline: bool,
        first_line: usize,
        frame: &str,
    ) -> DumpError {
        if k + 1 == n && !ends_with_newline {
            return self.truncated(format!(
                "file ends in the middle of the last atom line of {frame} (truncated frame): {m}"
            ));
        }
        self.error(first_line + k, m)
    }

    /// Reads the next frame of a binary dump (see [`super::binary`]).
    fn read_binary_frame(&mut self, parse: bool) -> Result<Option<Frame>, DumpError> {
        let frame_index = self.frames_read;
        let mut counted = super::binary::Counted {
            input: &mut *self.input,
            offset: self.binary_offset,
        };
        let header = super::binary::read_header(&mut counted);
        self.binary_offset = counted.offset;
        let at = self.binary_error(frame_index);
        let header = match header {
            Ok(Some(h)) => h,
            Ok(None) => return Ok(None),
            Err(e) => return Err(at(e.offset, e.message, e.truncated)),
        };
        if let Some(c) = &header.columns {
            self.binary_columns = Some(c.clone());
        }
        let header_at = header.values_offset;
        let Some(spec) = self.binary_columns.clone() else {
            return Err(at(header_at, "this binary dump names no columns (written by LAMMPS before 2020, or by dump atom): convert it to text with LAMMPS' tools/binary2txt".into(), false));
        };
        let flags: Vec<&str> = header.flags.iter().map(String::as_str).collect();
        let boundary = parse_flags(&flags).map_err(|m| at(header_at, m, false))?;
        let lo = header.bounds.map(|b| b[0]);
        let hi = header.bounds.map(|b| b[1]);
        let simbox = make_box(lo, hi, header.tilt, header.triclinic, boundary)
            .map_err(|(_, m)| at(header_at, m, false))?;
        let columns = self.columns(&spec, 0)?;
        if columns.count != header.size_one {
            return Err(at(
                header_at,
                format!(
                    "the column names '{spec}' name {} values, the header says {} per atom",
                    columns.count, header.size_one
                ),
                false,
            ));
        }
        let rows = self.read_binary_atoms(&header, &columns, parse)?;
        self.last_timestep = Some(header.timestep as u64);
        if !self.counted(parse) {
            return Ok(None);
        }
        let rows = rows.expect("a parsed frame has its rows");
        let timestep = header.timestep as u64;
        self.assemble(rows, &columns, simbox, timestep, frame_index, None)
            .map(Some)
    }

    /// The error at byte `offset` of frame `frame_index` of this binary dump.
    fn binary_error(&self, frame_index: usize) -> impl Fn(u64, String, bool) -> DumpError {
        let path = self.path.clone();
        move |offset, m, truncated| DumpError {
            file: path.clone(),
            line: 0,
            message: format!("byte {offset}: {m} (binary dump, frame {frame_index})"),
            truncated,
        }
    }

    /// The frame from its parsed rows: ids checked, positions in box coordinates and wrapped.
    /// `first_atom_line` locates text atoms; binary ones are located by their index.
    fn assemble(
        &mut self,
        mut rows: Rows,
        columns: &Columns,
        simbox: SimBox,
        timestep: u64,
        frame_index: usize,
        first_atom_line: Option<usize>,
    ) -> Result<Frame, DumpError> {
        // Without an `id` column particles are numbered in file order: nothing to duplicate.
        if columns.id.is_some() {
            self.check_ids(&rows.ids, first_atom_line)?;
        } else {
            for (k, id) in rows.ids.iter_mut().enumerate() {
                *id = k as u64 + 1;
            }
        }
        let l = simbox.lengths();
        let pos_kind = columns.pos_kind;
        let in_box = |p: [f64; 3]| {
            let p = match pos_kind {
                PositionKind::Plain | PositionKind::Unwrapped => p,
                PositionKind::Scaled | PositionKind::ScaledUnwrapped => {
                    if simbox.is_tilted() {
                        simbox.from_fractional(p)
                    } else {
                        [0, 1, 2].map(|k| simbox.lo[k] + p[k] * l[k])
                    }
                }
            };
            simbox.wrap(p)
        };
        // In place; a centre whose box coordinates are not finite (scaled coordinates of
        // 1e308 overflow when multiplied by the box edge) keeps the file's, for the message.
        let not_finite = rows
            .positions
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .enumerate()
            .filter_map(|(k, p)| {
                let q = in_box(*p);
                if q.iter().all(|v| v.is_finite()) {
                    *p = q;
                    None
                } else {
                    Some(k)
                }
            })
            .min();
        if let Some(k) = not_finite {
            let p = rows.positions[k];
            return Err(self.error(
                first_atom_line.map(|l| l + k).unwrap_or(0),
                format!(
                    "{}the position ({:e}, {:e}, {:e}) in box coordinates is not finite: expected coordinates within the range of a double",
                    if first_atom_line.is_none() { format!("frame {frame_index}, atom {k}: ") } else { String::new() },
                    p[0], p[1], p[2]
                ),
            ));
        }
        self.inside_walls(&mut rows, &simbox, frame_index, first_atom_line)?;
        if let Some(scale) = self.options.diameter_scale {
            rows.radii
                .par_iter_mut()
                .with_min_len(MIN_LEN)
                .for_each(|r| *r *= scale);
        }
        Ok(Frame {
            source: self.path.clone(),
            index_in_file: frame_index,
            timestep,
            simbox,
            ids: rows.ids,
            types: rows.kinds,
            positions: rows.positions.into(),
            radii: rows.radii.into(),
            first_row_line: first_atom_line,
        })
    }

    /// Leaves only the rows whose centres lie between the walls: a centre beyond a
    /// non-periodic face refuses the frame (at its line, or its index in a binary frame), or
    /// with [`Outside::Drop`] its row is left out and counted in a warning.
    fn inside_walls(
        &mut self,
        rows: &mut Rows,
        simbox: &SimBox,
        frame_index: usize,
        first_atom_line: Option<usize>,
    ) -> Result<(), DumpError> {
        let beyond = |p: &[f64; 3]| beyond_walls(simbox, p);
        let Some(k) = rows
            .positions
            .par_iter()
            .position_first(|p| beyond(p).is_some())
        else {
            return Ok(());
        };
        let all = rows.len();
        if self.options.outside == Outside::Refuse {
            let p = rows.positions[k];
            let a = beyond(&p).expect("found beyond");
            return Err(self.error(
                first_atom_line.map(|l| l + k).unwrap_or(0),
                format!(
                    "{}particle {} at ({:e}, {:e}, {:e}) lies outside the box's non-periodic {} faces [{:e}, {:e}]: expected every centre between the walls (or {} to leave such particles out, counted)",
                    if first_atom_line.is_none() { format!("frame {frame_index}, atom {k}: ") } else { String::new() },
                    rows.ids[k], p[0], p[1], p[2], ["x", "y", "z"][a], simbox.lo[a], simbox.hi[a],
                    crate::setting::Setting::Outside.with("drop")
                ),
            ));
        }
        let keep: Vec<bool> = rows.positions.iter().map(|p| beyond(p).is_none()).collect();
        rows.retain(&keep);
        self.warnings.push(format!(
            "{} frame {frame_index}: left out {} particles whose centres lie outside the non-periodic faces",
            self.path,
            all - rows.len()
        ));
        Ok(())
    }

    /// [`DumpReader::inside_walls`] for a file of one frame without lines (VTK, `.xyzd`),
    /// whose particles are named by their index in the file.
    fn single_inside_walls(&mut self, frame: Frame) -> Result<Frame, DumpError> {
        let b = frame.simbox.clone();
        let Some(k) = frame
            .positions
            .iter()
            .position(|p| beyond_walls(&b, p).is_some())
        else {
            return Ok(frame);
        };
        if self.options.outside == Outside::Refuse {
            let a = beyond_walls(&b, &frame.positions[k]).expect("found beyond");
            let p = frame.positions[k];
            return Err(DumpError::in_file(&self.path, format!(
                "particle {k} (counted from 0) at ({:e}, {:e}, {:e}) lies outside the box's non-periodic {} faces [{:e}, {:e}]: expected every centre between the walls (or {} to leave such particles out, counted)",
                p[0], p[1], p[2], ["x", "y", "z"][a], b.lo[a], b.hi[a],
                crate::setting::Setting::Outside.with("drop")
            )));
        }
        let keep: Vec<usize> = (0..frame.len())
            .filter(|&i| beyond_walls(&b, &frame.positions[i]).is_none())
            .collect();
        self.warnings.push(format!(
            "{}: left out {} particles whose centres lie outside the non-periodic faces",
            self.path,
            frame.len() - keep.len()
        ));
        let mut kept = Frame::new(
            b,
            keep.iter().map(|&i| frame.positions[i]).collect(),
            keep.iter().map(|&i| frame.radii[i]).collect(),
        );
        kept.ids = keep.iter().map(|&i| frame.ids[i]).collect();
        kept.types = frame
            .types
            .as_ref()
            .map(|t| keep.iter().map(|&i| t[i]).collect());
        kept.source = frame.source;
        Ok(kept)
    }

    fn read_box(&mut self, spec: &str, header_line: usize) -> Result<SimBox, DumpError> {
        let mut toks: Vec<&str> = spec.split_whitespace().collect();
        let triclinic = toks.len() >= 3 && toks[..3] == ["xy", "xz", "yz"];
        if triclinic {
            toks.drain(..3);
        }
        let boundary = if toks.is_empty() {
            self.warnings.push(format!(
                "{}:{header_line}: 'ITEM: BOX BOUNDS' without boundary flags (old LAMMPS); assuming pp pp pp",
                self.path
            ));
            [*b"pp"; 3]
        } else {
            if toks.len() != 3 {
                return Err(self.error(header_line, format!(
                    "expected three boundary flags after 'BOX BOUNDS' (e.g. 'pp pp ff'), found '{spec}'"
                )));
            }
            parse_flags(&toks).map_err(|m| self.error(header_line, m))?
        };
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        let mut tilt = [0.0; 3];
        for a in 0..3 {
            let v = self.value_line("BOX BOUNDS")?;
            let nums: Vec<Option<f64>> = fields(&v).map(parse_f64).collect();
            let want = if triclinic { 3 } else { 2 };
            if nums.len() != want || nums.iter().any(|x| x.is_none()) {
                return Err(self.error(
                    self.line_no,
                    format!(
                        "expected {want} finite numbers ({}) for box axis {}, found '{}'",
                        if triclinic {
                            "lo_bound hi_bound tilt"
                        } else {
                            "lo hi"
                        },
                        ["x", "y", "z"][a],
                        show(&v)
                    ),
                ));
            }
            lo[a] = nums[0].unwrap();
            hi[a] = nums[1].unwrap();
            if triclinic {
                tilt[a] = nums[2].unwrap();
            }
        }
        let first_bound_line = self.line_no - 2;
        make_box(lo, hi, tilt, triclinic, boundary).map_err(|(axis, m)| {
            self.error(axis.map(|a| first_bound_line + a).unwrap_or(header_line), m)
        })
    }

    fn columns(&mut self, spec: &str, line: usize) -> Result<Columns, DumpError> {
        self.columns_named(spec, line, "'ITEM: ATOMS'")
    }

    /// The roles of the named columns (`spec`, space separated), `header` saying where the
    /// names came from.
    fn columns_named(
        &mut self,
        spec: &str,
        line: usize,
        header: &'static str,
    ) -> Result<Columns, DumpError> {
        let names: Vec<&str> = spec.split_whitespace().collect();
        let mut find = |name: &str| -> Option<usize> {
            let hits: Vec<usize> = names
                .iter()
                .enumerate()
                .filter(|(_, n)| **n == name)
                .map(|(i, _)| i)
                .collect();
            if hits.len() > 1 {
                let w = format!(
                    "{}:{line}: column '{name}' appears {} times; using the first",
                    self.path,
                    hits.len()
                );
                if !self.warnings.contains(&w) {
                    self.warnings.push(w);
                }
            }
            hits.first().copied()
        };
        let kinds = [
            (["x", "y", "z"], PositionKind::Plain),
            (["xu", "yu", "zu"], PositionKind::Unwrapped),
            (["xs", "ys", "zs"], PositionKind::Scaled),
            (["xsu", "ysu", "zsu"], PositionKind::ScaledUnwrapped),
        ];
        let mut pos = None;
        for (cols, kind) in kinds {
            let idx = cols.map(&mut find);
            if let [Some(a), Some(b), Some(c)] = idx {
                pos = Some(([a, b, c], kind));
                break;
            }
        }
        let id = find("id");
        let kind = find("type");
        let radius = find("radius");
        let diameter = find("diameter");
        let Some((pos, pos_kind)) = pos else {
            return Err(self.error(line, format!(
                "no position columns: expected 'x y z', 'xu yu zu', 'xs ys zs' or 'xsu ysu zsu' in {header} ('{spec}')"
            )));
        };
        let size = match (radius, diameter, self.options.radius_override) {
            (Some(r), _, _) => SizeKind::Radius(r),
            (None, Some(d), _) => SizeKind::Diameter(d),
            (None, None, Some(r)) => SizeKind::Fixed(r),
            (None, None, None) => {
                return Err(self.error(line, format!(
                    "no size column: expected 'radius' or 'diameter' in {header} ('{spec}'), or give {} for files without one",
                    crate::setting::Setting::Radius
                )))
            }
        };
        let mut roles = vec![u8::MAX; names.len()];
        let size_col = match size {
            SizeKind::Radius(i) | SizeKind::Diameter(i) => Some(i),
            SizeKind::Fixed(_) => None,
        };
        for (slot, col) in [Some(pos[0]), Some(pos[1]), Some(pos[2]), size_col, id, kind]
            .into_iter()
            .enumerate()
        {
            if let Some(col) = col {
                roles[col] = slot as u8;
            }
        }
        Ok(Columns {
            header,
            roles,
            count: names.len(),
            id,
            kind,
            pos,
            pos_kind,
            size,
        })
    }

    fn check_ids(&self, ids: &[u64], first_line: Option<usize>) -> Result<(), DumpError> {
        let n = ids.len();
        let max = ids.iter().copied().max().unwrap_or(0);
        let dup = if max < 8 * n as u64 + 64 {
            let mut seen = vec![u32::MAX; max as usize + 1];
            let mut dup = None;
            for (k, &id) in ids.iter().enumerate() {
                let s = &mut seen[id as usize];
                if *s != u32::MAX {
                    dup = Some((*s as usize, k));
                    break;
                }
                *s = k as u32;
            }
            dup
        } else {
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_unstable_by_key(|&k| (ids[k], k));
            order
                .windows(2)
                .find(|w| ids[w[0]] == ids[w[1]])
                .map(|w| (w[0], w[1]))
        };
        if let Some((a, b)) = dup {
            let (first, second) = (a.min(b), a.max(b));
            return Err(match first_line {
                Some(l) => self.error(
                    l + second,
                    format!("duplicate atom id {} (also on line {})", ids[b], l + first),
                ),
                None => self.error(
                    0,
                    format!(
                        "frame {}: duplicate atom id {} (atoms {first} and {second} of the frame)",
                        self.frames_read.saturating_sub(1),
                        ids[b]
                    ),
                ),
            });
        }
        Ok(())
    }
}

/// Per-axis periodicity from LAMMPS boundary flags (`pp`, or two of `f s m`): the one parser
/// of boundary flags (dump headers, binary boundary codes, `--box`).
/// The three LAMMPS boundary flags (`pp` periodic; pairs of f, s, m a wall), as written.
pub(crate) fn parse_flags(toks: &[&str]) -> Result<[[u8; 2]; 3], String> {
    let mut flags = [*b"pp"; 3];
    for (a, t) in toks.iter().enumerate().take(3) {
        let ok = t.len() == 2 && t.chars().all(|c| "pfsm".contains(c));
        if !ok || (t.contains('p') && *t != "pp") {
            return Err(format!(
                "boundary flag '{t}' is not one of pp ff fs fm ss sm mm (and mixtures of f/s/m)"
            ));
        }
        flags[a] = [t.as_bytes()[0], t.as_bytes()[1]];
    }
    Ok(flags)
}

/// The box of a frame from its stored values (text and binary dumps store the same ones):
/// a tilted box's `lo`, `hi` are bounding-box values, converted as in LAMMPS "Howto triclinic".
/// Errors name the axis they concern (`None`: the box as a whole).
fn make_box(
    mut lo: [f64; 3],
    mut hi: [f64; 3],
    tilt: [f64; 3],
    triclinic: bool,
    flags: [[u8; 2]; 3],
) -> Result<SimBox, (Option<usize>, String)> {
    let periodic = flags.map(|f| &f == b"pp");
    let human = crate::numbers::human;
    if triclinic {
        // LAMMPS "Howto triclinic": the lines hold bounding-box values.
        let (xy, xz, yz) = (tilt[0], tilt[1], tilt[2]);
        lo[0] -= 0f64.min(xy).min(xz).min(xy + xz);
        hi[0] -= 0f64.max(xy).max(xz).max(xy + xz);
        lo[1] -= 0f64.min(yz);
        hi[1] -= 0f64.max(yz);
        if tilt.iter().any(|&t| t != 0.0) && !periodic.iter().all(|&p| p) {
            return Err((None, format!(
                "tilted box (xy={} xz={} yz={}) with non-periodic axes ({}): granpack analyses tilted boxes only when every axis is periodic (pp pp pp), as in sheared packings; a tilted box with walls is not treated as orthogonal",
                human(xy), human(xz), human(yz),
                ["x", "y", "z"].iter().zip(periodic).map(|(a, p)| format!("{a} {}", if p { "pp" } else { "walled" })).collect::<Vec<_>>().join(", ")
            )));
        }
    }
    for a in 0..3 {
        if !(hi[a] > lo[a]) {
            return Err((
                Some(a),
                format!(
                    "box length along {} is {} (lo {} hi {}): expected hi > lo",
                    ["x", "y", "z"][a],
                    human(hi[a] - lo[a]),
                    human(lo[a]),
                    human(hi[a])
                ),
            ));
        }
    }
    // Bounds of ±1e308 are finite numbers whose difference or product is not: such a box
    // has no usable length, volume or density.
    let lengths = [0, 1, 2].map(|a| hi[a] - lo[a]);
    if let Some(a) = (0..3).find(|&a| !lengths[a].is_finite()) {
        return Err((
            Some(a),
            format!(
                "box length along {} (lo {:e} hi {:e}) overflows: expected bounds whose difference is a finite number",
                ["x", "y", "z"][a],
                lo[a],
                hi[a]
            ),
        ));
    }
    let volume = lengths[0] * lengths[1] * lengths[2];
    if !(volume.is_finite() && volume >= f64::MIN_POSITIVE) {
        return Err((
            None,
            format!(
                "box volume {:e} x {:e} x {:e} = {volume:e} is not a finite positive number: expected a box whose volume fits a double",
                lengths[0], lengths[1], lengths[2]
            ),
        ));
    }
    let simbox = SimBox::new(lo, hi, periodic)
        .with_boundary(flags)
        .with_tilt(tilt);
    if simbox.is_tilted() && !(0..3).all(|a| simbox.face_spacing(a) > 0.0) {
        return Err((
            None,
            "tilted box with zero volume: expected three independent edge vectors".into(),
        ));
    }
    Ok(simbox)
}

impl Columns {
    /// An atom's centre and radius, `num(column, name)` reading the value of a column (either
    /// reader's), with the size checked.
    fn centre_and_radius(
        &self,
        num: impl Fn(usize, &str) -> Result<f64, String>,
    ) -> Result<([f64; 3], f64), String> {
        let pos = [
            num(self.pos[0], "x")?,
            num(self.pos[1], "y")?,
            num(self.pos[2], "z")?,
        ];
        let radius = match self.size {
            SizeKind::Radius(i) => num(i, "radius")?,
            SizeKind::Diameter(i) => 0.5 * num(i, "diameter")?,
            SizeKind::Fixed(r) => r,
        };
        if !(radius > 0.0) {
            return Err(format!(
                "non-positive particle size: radius {radius}; expected > 0"
            ));
        }
        Ok((pos, radius))
    }
}

/// The files in the order of their first frames' timesteps (stable: files of equal first
/// timesteps, and files of formats without timesteps, keep their given order), and a note when
/// that is not the order given. A shell glob sorts names as text, so `dump.18000` comes before
/// `dump.5000`; frame selections and frame statistics count in time order. Only the first
/// frame's header of each file is read.
pub fn in_timestep_order(files: &[PathBuf]) -> Result<(Vec<PathBuf>, Option<String>), DumpError> {
    if files.len() < 2 {
        return Ok((files.to_vec(), None));
    }
    let mut first = Vec::with_capacity(files.len());
    for f in files {
        let mut r = DumpReader::open(f, ReadOptions::default())?;
        r.skip_frame()?;
        first.push(r.last_timestep);
    }
    // Formats without timesteps (VTK, .xyzd) stay where they were given.
    if first.iter().any(Option::is_none) {
        return Ok((files.to_vec(), None));
    }
    let mut order: Vec<usize> = (0..files.len()).collect();
    order.sort_by_key(|&k| first[k]);
    if order.iter().enumerate().all(|(i, &k)| i == k) {
        return Ok((files.to_vec(), None));
    }
    let sorted: Vec<PathBuf> = order.iter().map(|&k| files[k].clone()).collect();
    let shown = |list: &[PathBuf]| {
        let names: Vec<String> = list
            .iter()
            .take(4)
            .map(|p| p.display().to_string())
            .collect();
        format!(
            "{}{}",
            names.join(", "),
            if list.len() > 4 { ", …" } else { "" }
        )
    };
    Ok((
        sorted.clone(),
        Some(format!(
            "the files were given out of timestep order ({}); they are read in timestep order ({}), and frames are counted in it",
            shown(files),
            shown(&sorted)
        )),
    ))
}

/// Counts the frames of a file by its `ITEM: TIMESTEP` lines (for negative `--frames` indices).
pub fn count_frames(path: impl AsRef<Path>) -> Result<usize, DumpError> {
    let mut r = DumpReader::open(path, ReadOptions::default())?;
    let mut n = 0;
    if r.binary || r.is_single || r.text != TextKind::Dump {
        while r.skip_frame()? {
            n += 1;
        }
        return Ok(n);
    }
    while r.next_line()? {
        if trim_line(&r.line) == b"ITEM: TIMESTEP" {
            n += 1;
        }
    }
    Ok(n)
}
