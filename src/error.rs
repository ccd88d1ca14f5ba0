//! Errors with positions, in the one shape editors can jump to: `path:line:column: message`.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where a problem is: a position in a file, or a command-line argument.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Origin {
    /// A 1-based line and column (in characters) of a file.
    File {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
    },
    /// A command-line argument, as the user wrote it (`--set agent.epsilon=2`).
    Argument(String),
}

/// One problem in an input, with where it is.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Diagnostic {
    /// Where.
    pub origin: Origin,
    /// What is wrong and, where possible, how to fix it.
    pub message: String,
}

impl Diagnostic {
    /// A problem at `line`:`column` of `path`.
    pub fn in_file(path: &Path, line: usize, column: usize, message: impl Into<String>) -> Self {
        Diagnostic {
            origin: Origin::File {
                path: path.to_path_buf(),
                line,
                column,
            },
            message: message.into(),
        }
    }

    /// A problem in the command-line argument `argument`.
    pub fn in_argument(argument: &str, message: impl Into<String>) -> Self {
        Diagnostic {
            origin: Origin::Argument(argument.to_string()),
            message: message.into(),
        }
    }

    /// The line of a file diagnostic (`None` for an argument).
    pub fn line(&self) -> Option<usize> {
        match self.origin {
            Origin::File { line, .. } => Some(line),
            Origin::Argument(_) => None,
        }
    }

    /// The column of a file diagnostic (`None` for an argument).
    pub fn column(&self) -> Option<usize> {
        match self.origin {
            Origin::File { column, .. } => Some(column),
            Origin::Argument(_) => None,
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.origin {
            Origin::File { path, line, column } => {
                write!(f, "{}:{line}:{column}: {}", path.display(), self.message)
            }
            Origin::Argument(arg) => write!(f, "{arg}: {}", self.message),
        }
    }
}

/// Every problem found in one input, sorted by position.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// One problem.
    pub fn one(d: Diagnostic) -> Self {
        Diagnostics(vec![d])
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

/// Converts byte offsets of a text into 1-based (line, column) positions.
#[derive(Debug, Clone)]
pub struct LineIndex<'a> {
    text: &'a str,
    line_starts: Vec<usize>,
}

impl<'a> LineIndex<'a> {
    /// Indexes `text`.
    pub fn new(text: &'a str) -> Self {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { text, line_starts }
    }

    /// The (line, column) of byte `offset`.
    pub fn position(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let line = self.line_starts.partition_point(|&s| s <= offset) - 1;
        let start = self.line_starts[line];
        let column = self.text[start..offset].chars().count() + 1;
        (line + 1, column)
    }

    /// A diagnostic at byte `offset` of `path`.
    pub fn diagnostic(&self, path: &Path, offset: usize, message: impl Into<String>) -> Diagnostic {
        let (line, column) = self.position(offset);
        Diagnostic::in_file(path, line, column, message)
    }
}

/// The error of any `srl-sweep` command, with the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input or usage: exit code 2.
    #[error("{0}")]
    Input(String),
    /// Problems in a spec or data file, each with its position: exit code 2.
    #[error("{0}")]
    Diagnostics(#[from] Diagnostics),
    /// A run or an I/O operation failed: exit code 1.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Anything else that failed while running: exit code 1.
    #[error("{0}")]
    Failed(String),
    /// Stopped by the user (SIGINT) after saving what was finished: exit code 130.
    #[error("{0}")]
    Interrupted(String),
}

impl Error {
    /// The process exit code: 0 ok, 1 a run failed, 2 bad input or usage, 130 interrupted.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) | Error::Diagnostics(_) => 2,
            Error::Io { .. } | Error::Failed(_) => 1,
            Error::Interrupted(_) => 130,
        }
    }

    /// An I/O error with what was being done.
    pub fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Error::Io {
            context: context.into(),
            source,
        }
    }
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_one_based_lines_and_character_columns() {
        let idx = LineIndex::new("ab\nγδe\n");
        assert_eq!(idx.position(0), (1, 1));
        assert_eq!(idx.position(3), (2, 1));
        // 'e' is after two 2-byte characters: byte 7, column 3.
        assert_eq!(idx.position(7), (2, 3));
        let d = idx.diagnostic(Path::new("s.toml"), 4 + 1, "bad");
        assert_eq!(d.to_string(), "s.toml:2:2: bad");
    }
}
