//! The errors of reading and writing a cloud file.

use std::path::{Path, PathBuf};

use super::lzf::LzfError;

/// Why a cloud file could not be read. Every variant names the file (`<bytes>` for the
/// `read_*_bytes` functions) so that the message says which file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum CloudReadError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The extension is none of `.pcd`, `.ply`, `.xyz`.
    #[error("{}: unknown point-cloud extension `{extension}` (reads .pcd, .ply and .xyz)", .path.display())]
    UnknownExtension {
        /// The file.
        path: PathBuf,
        /// The extension as written, empty when there is none.
        extension: String,
    },
    /// The header is malformed (a missing or repeated line, a bad number, ends before its end).
    #[error("{}: header line {line}: {what}", .path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// Line, from 1.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// The header names a body encoding this reader does not know.
    #[error("{}: header line {line}: unknown data encoding `{kind}` (PCD: ascii, binary, binary_compressed; PLY: ascii, binary_little_endian, binary_big_endian)", .path.display())]
    UnknownDataKind {
        /// The file.
        path: PathBuf,
        /// Line, from 1.
        line: usize,
        /// The encoding as written.
        kind: String,
    },
    /// A coordinate field is stored in a way that is not one number per point.
    #[error("{}: field `{field}`: {what}", .path.display())]
    UnsupportedField {
        /// The file.
        path: PathBuf,
        /// The field.
        field: String,
        /// What is wrong.
        what: String,
    },
    /// A field's numeric type is not one this reader knows.
    #[error("{}: field `{field}` has type `{ty}`, which is not a supported numeric type", .path.display())]
    UnsupportedType {
        /// The file.
        path: PathBuf,
        /// The field.
        field: String,
        /// The type as written (PCD: letter and size).
        ty: String,
    },
    /// A coordinate field is missing.
    #[error("{}: no `{field}` field: a cloud needs x, y and z", .path.display())]
    MissingField {
        /// The file.
        path: PathBuf,
        /// `"x"`, `"y"` or `"z"`.
        field: &'static str,
    },
    /// A required element (PLY `vertex`) is missing.
    #[error("{}: no `{element}` element", .path.display())]
    MissingElement {
        /// The file.
        path: PathBuf,
        /// The element.
        element: &'static str,
    },
    /// A binary body is shorter than the header declares.
    #[error("{}: truncated: {what} needs {expected_bytes} bytes, the file has {got}", .path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What was being read.
        what: &'static str,
        /// Bytes needed.
        expected_bytes: u64,
        /// Bytes there.
        got: u64,
    },
    /// A compressed body is corrupt.
    #[error("{}: corrupt LZF data: {what}", .path.display())]
    Decompress {
        /// The file.
        path: PathBuf,
        /// What is wrong with the stream.
        #[source]
        what: LzfError,
    },
    /// Two counts that must agree do not.
    #[error("{}: {what}: the header says {declared}, found {found}", .path.display())]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// Which counts.
        what: &'static str,
        /// The header's count.
        declared: u64,
        /// The other count.
        found: u64,
    },
    /// A text body has a line that is not numbers as expected.
    #[error("{}: line {line}: {what}", .path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line, from 1.
        line: usize,
        /// What is wrong.
        what: String,
    },
}

impl CloudReadError {
    /// The same error naming `file`.
    pub(crate) fn in_file(mut self, file: &Path) -> Self {
        match &mut self {
            Self::Io { path, .. }
            | Self::UnknownExtension { path, .. }
            | Self::Header { path, .. }
            | Self::UnknownDataKind { path, .. }
            | Self::UnsupportedField { path, .. }
            | Self::UnsupportedType { path, .. }
            | Self::MissingField { path, .. }
            | Self::MissingElement { path, .. }
            | Self::Truncated { path, .. }
            | Self::Decompress { path, .. }
            | Self::CountMismatch { path, .. }
            | Self::Parse { path, .. } => *path = file.to_path_buf(),
        }
        self
    }

    /// The file the error names.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::UnknownExtension { path, .. }
            | Self::Header { path, .. }
            | Self::UnknownDataKind { path, .. }
            | Self::UnsupportedField { path, .. }
            | Self::UnsupportedType { path, .. }
            | Self::MissingField { path, .. }
            | Self::MissingElement { path, .. }
            | Self::Truncated { path, .. }
            | Self::Decompress { path, .. }
            | Self::CountMismatch { path, .. }
            | Self::Parse { path, .. } => path,
        }
    }

    /// A header error (the file is named later, by [`CloudReadError::in_file`]).
    pub(crate) fn header(line: usize, what: impl Into<String>) -> Self {
        Self::Header { path: PathBuf::new(), line, what: what.into() }
    }

    /// A parse error in a text body.
    pub(crate) fn parse(line: usize, what: impl Into<String>) -> Self {
        Self::Parse { path: PathBuf::new(), line, what: what.into() }
    }

    /// A body shorter than declared.
    pub(crate) fn truncated(what: &'static str, expected_bytes: u64, got: usize) -> Self {
        Self::Truncated { path: PathBuf::new(), what, expected_bytes, got: got as u64 }
    }

    /// Two counts that disagree.
    pub(crate) fn count(what: &'static str, declared: u64, found: u64) -> Self {
        Self::CountMismatch { path: PathBuf::new(), what, declared, found }
    }

    /// A missing coordinate field.
    pub(crate) fn missing_field(field: &'static str) -> Self {
        Self::MissingField { path: PathBuf::new(), field }
    }

    /// An unsupported numeric type.
    pub(crate) fn unsupported_type(field: &str, ty: impl Into<String>) -> Self {
        Self::UnsupportedType { path: PathBuf::new(), field: field.to_string(), ty: ty.into() }
    }

    /// A coordinate field that is not one number per point.
    pub(crate) fn unsupported_field(field: &str, what: impl Into<String>) -> Self {
        Self::UnsupportedField { path: PathBuf::new(), field: field.to_string(), what: what.into() }
    }

    /// An unknown body encoding.
    pub(crate) fn unknown_kind(line: usize, kind: &str) -> Self {
        Self::UnknownDataKind { path: PathBuf::new(), line, kind: kind.to_string() }
    }
}

/// Why a cloud file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum CloudWriteError {
    /// The file could not be written.
    #[error("{}: cannot write: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The viewpoint has a non-finite value or a quaternion that is not unit.
    #[error("the viewpoint {what}")]
    Viewpoint {
        /// What is wrong.
        what: String,
    },
}
