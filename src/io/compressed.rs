//! Compressed input, detected by its magic bytes (never by the file name): gzip, zstd, bzip2 and
//! xz, each streamed (memory does not grow with the file) and each read through every stream
//! of a multi-stream file (`cat a.gz b.gz`, `pbzip2`, `xz` of several streams). All four
//! decoders are pure Rust: flate2 (miniz_oxide), ruzstd, bzip2 (libbz2-rs-sys) and xz4rust.
//!
//! A stream that is cut or corrupt is an error naming the compression and the byte offset in
//! the file where the decoder stopped (the compressed bytes it had taken in so far, to within
//! the 64 KiB it is handed at a time).

use std::io::{self, BufRead, BufReader, Read};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// The compressions recognised, by their magic bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    Gzip,
    Zstd,
    Bzip2,
    Xz,
}

impl Compression {
    /// The compression whose magic bytes `head` starts with, if any: gzip `1f 8b`, zstd
    /// `28 b5 2f fd`, bzip2 `BZh` and a block size digit 1–9, xz `fd 37 7a 58 5a 00`.
    pub fn of(head: &[u8]) -> Option<Compression> {
        match head {
            [0x1f, 0x8b, ..] => Some(Compression::Gzip),
            [0x28, 0xb5, 0x2f, 0xfd, ..] => Some(Compression::Zstd),
            [b'B', b'Z', b'h', b'1'..=b'9', ..] => Some(Compression::Bzip2),
            [0xfd, b'7', b'z', b'X', b'Z', 0x00, ..] => Some(Compression::Xz),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Compression::Gzip => "gzip",
            Compression::Zstd => "zstd",
            Compression::Bzip2 => "bzip2",
            Compression::Xz => "xz",
        }
    }
}

/// Compressed bytes handed to a decoder at a time: an error is located to within this much.
const FEED: usize = 1 << 16;

/// The compressed source as the decoders take it in, at most [`FEED`] bytes at a time,
/// counting what they consumed.
struct Counted<R> {
    inner: R,
    consumed: Arc<AtomicU64>,
}

impl<R: BufRead> Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let take = buf.len().min(FEED);
        let n = self.inner.read(&mut buf[..take])?;
        self.consumed.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for Counted<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        let buf = self.inner.fill_buf()?;
        Ok(&buf[..buf.len().min(FEED)])
    }
    fn consume(&mut self, n: usize) {
        self.consumed.fetch_add(n as u64, Ordering::Relaxed);
        self.inner.consume(n);
    }
}

/// Decompressed bytes, whose read errors name the compression and the byte offset of the
/// compressed input the decoder had reached.
struct Located<D> {
    decoder: D,
    kind: Compression,
    consumed: Arc<AtomicU64>,
}

impl<D: Read> Read for Located<D> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.decoder.read(buf).map_err(|e| {
            let at = self.consumed.load(Ordering::Relaxed);
            let what = if e.kind() == io::ErrorKind::UnexpectedEof {
                "is cut (the file ends inside it)".to_string()
            } else {
                format!("is corrupt ({e})")
            };
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "the {} stream {what} at byte {at} of the file",
                    self.kind.name()
                ),
            )
        })
    }
}

/// The bytes of `raw`, decompressed when it starts with a compression's magic bytes (the
/// compression is returned too), or `raw` itself. The decoder reads `raw` as it goes.
pub fn decompressed(
    mut raw: BufReader<Box<dyn Read + Send>>,
) -> io::Result<(Box<dyn BufRead + Send>, Option<Compression>)> {
    let Some(kind) = Compression::of(raw.fill_buf()?) else {
        return Ok((Box::new(raw), None));
    };
    let consumed = Arc::new(AtomicU64::new(0));
    let source = Counted {
        inner: raw,
        consumed: consumed.clone(),
    };
    let decoder: Box<dyn Read + Send> = match kind {
        Compression::Gzip => Box::new(flate2::bufread::MultiGzDecoder::new(source)),
        Compression::Zstd => Box::new(ruzstd::decoding::StreamingDecoder::new(source).map_err(
            |e| {
                io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("not a readable zstd stream: {e}"),
                )
            },
        )?),
        Compression::Bzip2 => Box::new(bzip2::bufread::MultiBzDecoder::new(source)),
        Compression::Xz => Box::new(XzStreams::new(source)),
    };
    let located = Located {
        decoder,
        kind,
        consumed,
    };
    Ok((
        Box::new(BufReader::with_capacity(1 << 20, located)),
        Some(kind),
    ))
}

/// Compressed bytes per call of the xz decoder.
const XZ_FEED: usize = 4096;

/// Largest xz dictionary allocated (xz -9 uses 64 MiB; the format allows 1.5 GiB).
const XZ_MAX_DICTIONARY: usize = 1 << 30;

/// Every xz stream of a file in turn, with the zero padding the format allows between them
/// (xz4rust decodes one stream and leaves the padding to its caller).
struct XzStreams<R> {
    source: R,
    decoder: Box<xz4rust::XzDecoder<'static>>,
    /// Between two streams: the next one has not started.
    between: bool,
    done: bool,
}

impl<R: BufRead> XzStreams<R> {
    fn new(source: R) -> Self {
        XzStreams {
            source,
            decoder: xz4rust::XzDecoder::in_heap_with_alloc_dict_size(1 << 16, XZ_MAX_DICTIONARY),
            between: false,
            done: false,
        }
    }

    /// After a stream: skips the zero padding; whether another stream follows.
    fn next_stream(&mut self) -> io::Result<bool> {
        loop {
            let buf = self.source.fill_buf()?;
            if buf.is_empty() {
                return Ok(false);
            }
            let zeros = buf.iter().take_while(|&&b| b == 0).count();
            if zeros == 0 {
                if Compression::of(buf) != Some(Compression::Xz) && buf.len() >= 6 {
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        "bytes after the last stream that are neither padding nor a stream",
                    ));
                }
                self.decoder.reset();
                return Ok(true);
            }
            self.source.consume(zeros);
        }
    }
}

impl<R: BufRead> Read for XzStreams<R> {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        if out.is_empty() {
            return Ok(0);
        }
        loop {
            if self.done {
                return Ok(0);
            }
            if self.between {
                self.between = false;
                if !self.next_stream()? {
                    self.done = true;
                    return Ok(0);
                }
            }
            let input = self.source.fill_buf()?;
            if input.is_empty() {
                return Err(io::ErrorKind::UnexpectedEof.into());
            }
            // A few KiB at a time, so that an error's offset is close to the bad byte.
            let input = &input[..input.len().min(XZ_FEED)];
            let result = self.decoder.decode(input, out);
            match result {
                Ok(xz4rust::XzNextBlockResult::NeedMoreData(used, made)) => {
                    self.source.consume(used);
                    if made > 0 {
                        return Ok(made);
                    }
                    if used == 0 {
                        // Input the decoder could not take: more of it, or the file is cut.
                        return Err(io::ErrorKind::UnexpectedEof.into());
                    }
                }
                Ok(xz4rust::XzNextBlockResult::EndOfStream(used, made)) => {
                    self.source.consume(used);
                    self.between = true;
                    if made > 0 {
                        return Ok(made);
                    }
                }
                Err(xz4rust::XzError::NeedsLargerInputBuffer) => {
                    return Err(io::ErrorKind::UnexpectedEof.into())
                }
                Err(e) => return Err(io::Error::new(io::ErrorKind::InvalidData, e.to_string())),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_bytes_name_the_compression_and_nothing_else() {
        assert_eq!(Compression::of(b"\x1f\x8b\x08"), Some(Compression::Gzip));
        assert_eq!(
            Compression::of(b"\x28\xb5\x2f\xfd\x00"),
            Some(Compression::Zstd)
        );
        assert_eq!(Compression::of(b"BZh91AY&SY"), Some(Compression::Bzip2));
        assert_eq!(Compression::of(b"\xfd7zXZ\x00\x00"), Some(Compression::Xz));
        for plain in [
            &b"ITEM: TIMESTEP"[..],
            b"BZh",
            b"BZh0",
            b"\xfd7zXZ",
            b"id,x,y,z",
        ] {
            assert_eq!(Compression::of(plain), None, "{plain:?}");
        }
    }
}
