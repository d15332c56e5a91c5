//! One error type. Every message is one paragraph that names the file and, where it applies, the
//! layer (name and index), the field and what was expected.

use std::fmt;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ErrorKind {
    /// The model file is malformed or inconsistent.
    Model,
    /// A vector file (CSV) is malformed.
    Vectors,
    /// Command-line options are inconsistent.
    Usage,
    /// Hardware generation cannot meet the request (budget, widths).
    Hardware,
    /// Reading or writing files failed.
    Io,
    /// An external tool (Verilator, Yosys, ...) is missing or failed.
    Tool,
    /// Verification found a mismatch.
    Mismatch,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    pub message: String,
}

impl Error {
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Error {
        Error {
            kind,
            message: message.into(),
        }
    }
    pub fn model(message: impl Into<String>) -> Error {
        Error::new(ErrorKind::Model, message)
    }
    pub fn io(path: &std::path::Path, e: std::io::Error) -> Error {
        Error::new(ErrorKind::Io, format!("{}: {}", path.display(), e))
    }
    /// Process exit status: 2 for bad input, 1 for a verification mismatch or a failed tool.
    pub fn exit_code(&self) -> i32 {
        match self.kind {
            ErrorKind::Mismatch | ErrorKind::Tool => 1,
            _ => 2,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
