//! raylit's error type: every failure names the file and, where there is one, the key.

use std::path::PathBuf;

/// What can go wrong loading a scene, rendering it or writing its outputs.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written. The reason is part of the message, not a
    /// `source()` (which would print it twice in a chain of errors).
    #[error("{}: {reason}", path.display())]
    Io {
        /// The file, as resolved.
        path: PathBuf,
        /// The operating system's reason.
        reason: std::io::Error,
    },
    /// The scene file is not valid TOML or JSON, or a key has the wrong type.
    #[error("{}: {message}", path.display())]
    Syntax {
        /// The scene file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A key has a value outside its range, or contradicts another key.
    #[error("{}: {key}: {message}", path.display())]
    Invalid {
        /// The scene file.
        path: PathBuf,
        /// The key, e.g. `light[2].cutoff`.
        key: String,
        /// What was expected and what was found.
        message: String,
    },
    /// A mesh or texture file is broken.
    #[error("{}: {message}", path.display())]
    Asset {
        /// The mesh or texture file, as resolved.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// An output cannot be produced (unknown extension, folder missing, encoder failed).
    #[error("{}: {message}", path.display())]
    Output {
        /// The output file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An environment variable raylit reads has a value it cannot use.
    #[error("{variable}: {message}")]
    Environment {
        /// The variable, e.g. `RAYLIT_MEMORY_LIMIT`.
        variable: String,
        /// What was expected and what was found.
        message: String,
    },
    /// Worker threads cannot be started as asked.
    #[error("{message}")]
    Threads {
        /// The count asked for and the range, or the operating system's reason.
        message: String,
    },
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
