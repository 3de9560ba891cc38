//! The layout of LAMMPS binary dumps (`dump custom … file.bin`, `dump atom … .bin`).
//!
//! As LAMMPS writes it (`DumpCustom::header_binary`, read back by `tools/binary2txt.cpp`), in
//! the machine's byte order (little-endian on every machine granpack runs on), with the default
//! integer sizes (`LAMMPS_SMALLBIG`: 64-bit `bigint`, 32-bit `int`), frame after frame:
//!
//! | field | type |
//! |---|---|
//! | (since 2020) `-len(magic)`, then the magic string (`DUMPCUSTOM`, `DUMPATOM`), endian flag `1`, revision | i64, bytes, i32, i32 |
//! | timestep | i64 |
//! | number of atoms | i64 |
//! | triclinic flag | i32 |
//! | boundary codes, low and high side of x, y, z (0 p, 1 f, 2 s, 3 m) | 6 × i32 |
//! | xlo xhi ylo yhi zlo zhi (bounding-box values for a tilted box, as in text) | 6 × f64 |
//! | xy xz yz, when triclinic | 3 × f64 |
//! | values per atom (`size_one`) | i32 |
//! | revision ≥ 2: unit style (length, bytes), time flag (u8) and time (f64), column names (length, bytes) | i32, bytes, u8, [f64], i32, bytes |
//! | number of per-processor chunks | i32 |
//! | each chunk: number of values, then the values (atoms × size_one) | i32, f64 × n |
//!
//! Every value, ids and types included, is a double. This module only reads the layout; the
//! column names are resolved by the text reader's rules ([`super::dump`]).

use std::io::Read;

/// Prefix of every binary dump written since LAMMPS added the magic string.
pub fn looks_binary(head: &[u8]) -> bool {
    head.len() >= 12 && {
        let len = i64::from_le_bytes(head[..8].try_into().unwrap());
        (-64..0).contains(&len) && &head[8..12] == b"DUMP"
    }
}

/// One frame's header, as stored; its values follow it in the stream.
pub struct RawHeader {
    pub timestep: i64,
    pub natoms: u64,
    pub triclinic: bool,
    /// Boundary letters per axis, e.g. `["pp", "pp", "ff"]`.
    pub flags: [String; 3],
    /// `[lo, hi]` per axis (bounding-box values when triclinic).
    pub bounds: [[f64; 2]; 3],
    pub tilt: [f64; 3],
    pub size_one: usize,
    pub units: Option<String>,
    /// Column names as LAMMPS wrote them (`id type x y z radius`), when the frame has them.
    pub columns: Option<String>,
    /// Byte offset of the first atom value in the (decompressed) stream.
    pub values_offset: u64,
    /// Per-processor chunks of values that follow.
    pub chunks: i32,
}

/// Value `k` of one atom's row of little-endian doubles.
#[inline]
pub fn row_value(row: &[u8], k: usize) -> f64 {
    f64::from_le_bytes(row[8 * k..8 * k + 8].try_into().unwrap())
}

/// A layout problem at a byte offset of the (decompressed) stream.
pub struct LayoutError {
    pub offset: u64,
    pub message: String,
    /// The stream ended inside the frame.
    pub truncated: bool,
}

/// Counts bytes as they are read, so every problem has its offset.
pub struct Counted<'a, R: Read + ?Sized> {
    pub input: &'a mut R,
    pub offset: u64,
}

impl<R: Read + ?Sized> Counted<'_, R> {
    fn fail(&self, message: String) -> LayoutError {
        LayoutError {
            offset: self.offset,
            message,
            truncated: false,
        }
    }

    /// Fills `buf`; `Ok(false)` if the stream ends before the first byte, an error if it ends
    /// part-way.
    fn exact(&mut self, buf: &mut [u8], what: &str) -> Result<bool, LayoutError> {
        let mut got = 0;
        while got < buf.len() {
            match self.input.read(&mut buf[got..]) {
                Ok(0) => {
                    if got == 0 {
                        return Ok(false);
                    }
                    break;
                }
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.fail(format!("read error in {what}: {e}"))),
            }
        }
        self.offset += got as u64;
        if got < buf.len() {
            return Err(self.cut("inside", what));
        }
        Ok(true)
    }

    fn need(&mut self, buf: &mut [u8], what: &str) -> Result<(), LayoutError> {
        if self.exact(buf, what)? {
            Ok(())
        } else {
            Err(self.cut("before", what))
        }
    }

    /// The stream ended `place` (before, inside) `what`.
    fn cut(&self, place: &str, what: &str) -> LayoutError {
        LayoutError {
            offset: self.offset,
            message: format!("the file ends {place} {what} (truncated frame)"),
            truncated: true,
        }
    }

    /// Appends the next `len` bytes to `values`. They are read into its spare room without
    /// being zeroed first: for the atoms of a 10^6-sphere frame, a pass over 72 MB saved.
    fn append(&mut self, values: &mut Vec<u8>, len: usize, what: &str) -> Result<(), LayoutError> {
        let start = values.len();
        let mut limited = (&mut *self.input).take(len as u64);
        loop {
            match limited.read_to_end(values) {
                Ok(_) => break,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.offset += (values.len() - start) as u64;
                    return Err(self.fail(format!("read error in {what}: {e}")));
                }
            }
        }
        let got = values.len() - start;
        self.offset += got as u64;
        if got < len {
            return Err(self.cut(if got == 0 { "before" } else { "inside" }, what));
        }
        Ok(())
    }

    fn i32(&mut self, what: &str) -> Result<i32, LayoutError> {
        let mut b = [0u8; 4];
        self.need(&mut b, what)?;
        Ok(i32::from_le_bytes(b))
    }

    fn i64(&mut self, what: &str) -> Result<i64, LayoutError> {
        let mut b = [0u8; 8];
        self.need(&mut b, what)?;
        Ok(i64::from_le_bytes(b))
    }

    fn f64(&mut self, what: &str) -> Result<f64, LayoutError> {
        let mut b = [0u8; 8];
        self.need(&mut b, what)?;
        Ok(f64::from_le_bytes(b))
    }

    fn string(&mut self, len: i32, limit: i32, what: &str) -> Result<String, LayoutError> {
        if !(0..=limit).contains(&len) {
            return Err(self.fail(format!("{what} has length {len}: expected 0 to {limit}")));
        }
        let mut b = vec![0u8; len as usize];
        self.need(&mut b, what)?;
        Ok(String::from_utf8_lossy(&b).into_owned())
    }
}

/// Reads the next frame's header, up to its first chunk of values; `Ok(None)` at a clean end
/// of the stream. [`read_values`] reads the values.
pub fn read_header<R: Read + ?Sized>(
    c: &mut Counted<'_, R>,
) -> Result<Option<RawHeader>, LayoutError> {
    let mut first = [0u8; 8];
    if !c.exact(&mut first, "the timestep")? {
        return Ok(None);
    }
    let mut timestep = i64::from_le_bytes(first);
    let mut revision = 1;
    let mut magic = None;
    if timestep < 0 {
        let len = timestep.unsigned_abs();
        if len > 64 {
            return Err(c.fail(format!(
                "a negative timestep {timestep}: expected a magic-string length (1 to 64) or a timestep"
            )));
        }
        let m = c.string(len as i32, 64, "the magic string")?;
        if !m.starts_with("DUMP") {
            return Err(c.fail(format!(
                "magic string '{m}': expected a LAMMPS binary dump ('DUMPCUSTOM', 'DUMPATOM')"
            )));
        }
        let endian = c.i32("the endian flag")?;
        if endian != 1 {
            return Err(c.fail(format!(
                "endian flag {endian:#x}: expected 1 (a dump written on a machine of the other byte order)"
            )));
        }
        revision = c.i32("the format revision")?;
        timestep = c.i64("the timestep")?;
        magic = Some(m);
    }
    if timestep < 0 {
        return Err(c.fail(format!(
            "timestep {timestep}: expected a non-negative integer"
        )));
    }
    let natoms = c.i64("the atom count")?;
    if natoms < 0 {
        return Err(c.fail(format!(
            "atom count {natoms}: expected a non-negative integer"
        )));
    }
    let triclinic = match c.i32("the triclinic flag")? {
        0 => false,
        1 => true,
        t => return Err(c.fail(format!("triclinic flag {t}: expected 0 or 1"))),
    };
    let mut codes = [0i32; 6];
    for k in &mut codes {
        *k = c.i32("the boundary codes")?;
    }
    let letter = |k: i32| match k {
        0 => Some('p'),
        1 => Some('f'),
        2 => Some('s'),
        3 => Some('m'),
        _ => None,
    };
    let mut flags: [String; 3] = Default::default();
    for a in 0..3 {
        match (letter(codes[2 * a]), letter(codes[2 * a + 1])) {
            (Some(l), Some(h)) => flags[a] = format!("{l}{h}"),
            _ => {
                return Err(c.fail(format!(
                    "boundary codes {} {} for axis {}: expected 0 (p), 1 (f), 2 (s) or 3 (m)",
                    codes[2 * a],
                    codes[2 * a + 1],
                    ["x", "y", "z"][a]
                )))
            }
        }
    }
    let mut bounds = [[0.0; 2]; 3];
    for b in &mut bounds {
        b[0] = c.f64("the box bounds")?;
        b[1] = c.f64("the box bounds")?;
    }
    let mut tilt = [0.0; 3];
    if triclinic {
        for t in &mut tilt {
            *t = c.f64("the tilt factors")?;
        }
    }
    let size_one = c.i32("the number of values per atom")?;
    if !(1..=4096).contains(&size_one) {
        return Err(c.fail(format!("{size_one} values per atom: expected 1 to 4096")));
    }
    let (mut units, mut columns) = (None, None);
    if magic.is_some() && revision > 1 {
        let len = c.i32("the unit style's length")?;
        let u = c.string(len, 4096, "the unit style")?;
        units = (!u.is_empty()).then_some(u);
        let mut flag = [0u8; 1];
        c.need(&mut flag, "the time flag")?;
        if flag[0] != 0 {
            c.f64("the time")?;
        }
        let len = c.i32("the column names' length")?;
        columns = Some(c.string(len, 1 << 16, "the column names")?);
    }
    let nchunk = c.i32("the number of chunks")?;
    if nchunk < 0 {
        return Err(c.fail(format!("{nchunk} chunks: expected a non-negative count")));
    }
    Ok(Some(RawHeader {
        timestep,
        natoms: natoms as u64,
        triclinic,
        flags,
        bounds,
        tilt,
        size_one: size_one as usize,
        units,
        columns,
        values_offset: c.offset + 4,
        chunks: nchunk,
    }))
}

/// Reads the values of the frame `h` heads, chunk by chunk, in pieces of at most
/// `piece_atoms` atoms; with `keep`, each piece goes to `piece(first_atom, bytes)`
/// (little-endian doubles, `size_one` per atom), else it is read past. A piece is allocated
/// only when its bytes are due, so a corrupt count cannot claim gigabytes before the data
/// runs out.
pub fn read_values<R: Read + ?Sized>(
    c: &mut Counted<'_, R>,
    h: &RawHeader,
    piece_atoms: usize,
    keep: bool,
    mut piece: impl FnMut(usize, Vec<u8>),
) -> Result<(), LayoutError> {
    let (size_one, nchunk) = (h.size_one, h.chunks);
    let want = h.natoms as u128 * size_one as u128;
    let (mut total, mut atom): (u128, usize) = (0, 0);
    let mut skipped = Vec::new();
    for k in 0..nchunk {
        let n = c.i32("a chunk's value count")?;
        if n < 0 || n as usize % size_one != 0 {
            return Err(c.fail(format!(
                "chunk {k} holds {n} values: expected a non-negative multiple of {size_one} (values per atom)"
            )));
        }
        total += n as u128;
        if total > want {
            return Err(c.fail(format!(
                "the chunks hold more than the {} atoms × {size_one} values the header announces",
                h.natoms
            )));
        }
        let what = format!("chunk {k} of {nchunk}");
        let mut left = n as usize / size_one;
        while left > 0 {
            let take = left.min(piece_atoms.max(1));
            let bytes = take * size_one * 8;
            if keep {
                let mut values = Vec::new();
                if values.try_reserve_exact(bytes).is_err() {
                    return Err(c.fail(format!("no memory for {bytes} bytes of {what}")));
                }
                c.append(&mut values, bytes, &what)?;
                piece(atom, values);
            } else {
                skipped.clear();
                c.append(&mut skipped, bytes, &what)?;
            }
            (atom, left) = (atom + take, left - take);
        }
    }
    if total != want {
        return Err(c.fail(format!(
            "the chunks hold {} atoms, the header announces {}",
            total / size_one as u128,
            h.natoms
        )));
    }
    Ok(())
}
