//! Typed errors and non-fatal warnings produced while loading a scene.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input file a problem was found: the file, and the line and column when known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceLocation {
    /// The file that holds the problem.
    pub path: PathBuf,
    /// 1-based line, when the format and the parser let us find it.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
}

impl SourceLocation {
    /// A location that names only the file.
    pub fn file(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            line: None,
            column: None,
        }
    }

    /// A location that names a file and a 1-based line.
    pub fn line(path: impl Into<PathBuf>, line: usize) -> Self {
        Self {
            path: path.into(),
            line: Some(line),
            column: None,
        }
    }

    /// The location of byte `offset` in `text` (which was read from `path`).
    pub fn at_offset(path: impl Into<PathBuf>, text: &str, offset: usize) -> Self {
        let mut end = offset.min(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let before = &text[..end];
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |newline| newline + 1) + 1;
        Self {
            path: path.into(),
            line: Some(line),
            column: Some(column),
        }
    }
}

impl fmt::Display for SourceLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        Ok(())
    }
}

/// Why a scene could not be loaded. Every variant names the file and, where it can, the line
/// or the field at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file (or a file it refers to) could not be read.
    #[error("{path}: cannot read file: {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A file that the scene file refers to (a glTF buffer, a mesh included by a TOML scene,
    /// ...) could not be read. (Boxed strings keep the error, and every `Result` of it, small.)
    #[error("{at}: {what} references {reference:?} ({}): cannot read file: {source}", resolved.display())]
    MissingReference {
        /// The referring file, and line/column when known.
        at: SourceLocation,
        /// What refers to it, e.g. `buffer 0` or `object 'floor' mesh`.
        what: Box<str>,
        /// The reference as written in the file.
        reference: Box<str>,
        /// The file it resolves to (absolute where the working folder is known).
        resolved: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A file that the scene file refers to (an MTL library, an included mesh) has an error.
    #[error("{at}: {what} {reference:?}: {source}")]
    InReference {
        /// The referring file, and line/column when known.
        at: SourceLocation,
        /// What refers to it, e.g. `mtllib` or `object 'floor' mesh`.
        what: String,
        /// The reference as written in the file.
        reference: String,
        /// The referenced file's error (which names that file and its line).
        source: Box<SceneError>,
    },
    /// The path's extension or pattern names no format this crate reads.
    #[error("{path}: unknown scene format (expected .obj, .gltf, .glb, .toml or an OBJ frame pattern such as frame_%03d.obj)")]
    UnknownFormat {
        /// The path given.
        path: PathBuf,
    },
    /// The file's text or binary structure is malformed.
    #[error("{at}: parse error: {reason}")]
    Parse {
        /// File, and line/column when known.
        at: SourceLocation,
        /// What the parser objected to.
        reason: String,
    },
    /// The file parses but a value in it is unusable (out-of-range index, bad keyframes, ...).
    #[error("{at}: invalid {field}: {reason}")]
    Invalid {
        /// File, and line/column when known.
        at: SourceLocation,
        /// The field or element at fault, e.g. `mesh 2 primitive 0 indices`.
        field: String,
        /// Why the value is unusable.
        reason: String,
    },
    /// A glTF file needs an extension or feature this loader does not implement.
    #[error("{path}: unsupported glTF feature: {feature}")]
    UnsupportedGltf {
        /// The glTF file.
        path: PathBuf,
        /// The extension or feature, by its glTF name.
        feature: String,
    },
    /// The scene loaded but holds no renderable (finite) triangle.
    #[error("{path}: scene has no triangles to render")]
    EmptyScene {
        /// The scene file.
        path: PathBuf,
    },
}

/// A non-fatal problem found while loading; the scene is still usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneWarning {
    /// Triangles with a NaN or infinite vertex were kept as invalid slots (never hit).
    #[error("{path}: {count} triangle(s) with NaN/Inf vertices marked invalid (first id {first_triangle})")]
    NonFiniteTriangles {
        /// The mesh file.
        path: PathBuf,
        /// How many triangles were marked invalid.
        count: usize,
        /// The id of the first one.
        first_triangle: u32,
    },
    /// An OBJ material library could not be read; default materials are used.
    #[error("{path}: material library not loaded: {reason}")]
    MaterialLibrary {
        /// The OBJ file.
        path: PathBuf,
        /// Why it was not loaded.
        reason: String,
    },
    /// A texture image could not be read or decoded; the material keeps its base colour only.
    #[error("{path}: texture {texture} not loaded: {reason}")]
    Texture {
        /// The file that refers to the texture.
        path: PathBuf,
        /// The texture as referred to.
        texture: String,
        /// Why it was not loaded.
        reason: String,
    },
    /// A feature of the file is ignored (e.g. a directional light, a second skin weight set).
    #[error("{path}: ignored {what}")]
    Ignored {
        /// The file.
        path: PathBuf,
        /// What was ignored and why.
        what: String,
    },
}

/// `path` made absolute for messages (unchanged if the working folder is unknown).
pub(crate) fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// Checks that a referenced file can be read as a regular file (devices and FIFOs would hang
/// or never end), with the operating system's reason when not.
pub(crate) fn readable_file(path: &Path) -> Result<(), std::io::Error> {
    let metadata = std::fs::metadata(path)?;
    if metadata.is_file() {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ))
    }
}

/// A readable-file check's failure as a [`SceneError::MissingReference`].
pub(crate) fn missing_reference(
    at: SourceLocation,
    what: impl Into<Box<str>>,
    reference: impl Into<Box<str>>,
    resolved: &Path,
    source: std::io::Error,
) -> SceneError {
    SceneError::MissingReference {
        at,
        what: what.into(),
        reference: reference.into(),
        resolved: absolute(resolved),
        source,
    }
}
