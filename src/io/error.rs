//! The error of every reader: a problem with an input file, located by file and line.

use std::fmt;

/// A problem with an input file, located by file and line (1-based; 0 when no line applies).
#[derive(Debug, Clone)]
pub struct DumpError {
    pub file: String,
    pub line: usize,
    pub message: String,
    /// The file ended inside a frame: earlier frames were complete and can be kept.
    pub truncated: bool,
}

impl fmt::Display for DumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}: {}", self.file, self.line, self.message)
        } else {
            write!(f, "{}: {}", self.file, self.message)
        }
    }
}

impl std::error::Error for DumpError {}

impl DumpError {
    /// A problem with a whole file (no line applies; binary formats put the byte offset in
    /// the message).
    pub fn in_file(file: &str, message: String) -> Self {
        DumpError {
            file: file.to_string(),
            line: 0,
            message,
            truncated: false,
        }
    }
}
