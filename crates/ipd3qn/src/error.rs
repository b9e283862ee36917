//! Typed errors of the library.
//!
//! Every error that comes from what a user wrote (a map, a config, a flag value) says what is
//! wrong, where (file:line:column where there is a file), and how to fix it, so the binary
//! can print it as it is and exit with code 2.

use std::fmt;
use std::path::PathBuf;

/// A problem at a place in a text file (a map, a scenario, a config).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// The file, as the user named it.
    pub path: String,
    /// 1-based line and column, where the problem has a position.
    pub position: Option<(usize, usize)>,
    /// What is wrong.
    pub message: String,
    /// How to fix it.
    pub help: String,
}

impl ParseError {
    pub fn at(
        path: impl Into<String>,
        line: usize,
        column: usize,
        message: impl Into<String>,
        help: impl Into<String>,
    ) -> Self {
        ParseError {
            path: path.into(),
            position: Some((line, column)),
            message: message.into(),
            help: help.into(),
        }
    }

    pub fn file(path: impl Into<String>, message: impl Into<String>, help: impl Into<String>) -> Self {
        ParseError {
            path: path.into(),
            position: None,
            message: message.into(),
            help: help.into(),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, column)) => write!(f, "{}:{}:{}: {}", self.path, line, column, self.message)?,
            None => write!(f, "{}: {}", self.path, self.message)?,
        }
        if !self.help.is_empty() {
            write!(f, "\n  help: {}", self.help)?;
        }
        Ok(())
    }
}

impl std::error::Error for ParseError {}

/// The library's error type.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file the user gave does not parse or does not make sense.
    #[error(transparent)]
    Parse(#[from] ParseError),

    /// A value the user gave (a flag, a config value, an action) is out of range.
    #[error("{what}{}", if help.is_empty() { String::new() } else { format!("\n  help: {help}") })]
    Invalid { what: String, help: String },

    /// A file could not be read or written. The OS error is part of the message rather than
    /// a `source`, so that a printed error chain (`{:#}`) says it once.
    #[error("{}: {action}: {cause}\n  help: {}", path.display(), io_help(cause))]
    Io {
        path: PathBuf,
        action: &'static str,
        cause: std::io::Error,
    },

    /// An experiment stopped by its cancel flag (a signal, in the CLI: exit code 130).
    #[error("interrupted: finished runs are kept; run the same command again to finish the experiment")]
    Interrupted,

    /// An error with what was being done when it happened, printed `context: error`.
    #[error("{context}: {inner}")]
    Context { context: String, inner: Box<Error> },

    /// Training diverged: a loss or Q-value became NaN or infinite.
    #[error(
        "run {run}: the TD loss became {value} at episode {episode}, step {step}; training diverged\n  help: lower agent.lr, enable agent.grad_clip, or use agent.loss = \"huber\""
    )]
    Divergence {
        run: String,
        episode: usize,
        step: u64,
        value: f64,
    },
}

impl Error {
    pub fn invalid(what: impl Into<String>, help: impl Into<String>) -> Self {
        Error::Invalid {
            what: what.into(),
            help: help.into(),
        }
    }

    pub fn io(path: impl Into<PathBuf>, action: &'static str, cause: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            action,
            cause,
        }
    }

    /// A message of the form "what\n  help: how" (or just "what"), as an input error.
    pub fn msg(text: impl Into<String>) -> Self {
        let text = text.into();
        match text.split_once("\n  help: ") {
            Some((what, help)) => Error::invalid(what, help),
            None => Error::Invalid {
                what: text,
                help: String::new(),
            },
        }
    }

    /// True when the error comes from what the user gave (exit code 2), false when a run
    /// itself failed (exit code 1) or was interrupted.
    pub fn is_input_error(&self) -> bool {
        match self {
            Error::Divergence { .. } | Error::Interrupted => false,
            Error::Context { inner, .. } => inner.is_input_error(),
            _ => true,
        }
    }

    /// True when the cancel flag stopped it, under any context.
    pub fn is_interrupted(&self) -> bool {
        match self {
            Error::Interrupted => true,
            Error::Context { inner, .. } => inner.is_interrupted(),
            _ => false,
        }
    }
}

/// Errors of the crates underneath, as messages: an I/O error without a path, a value
/// that does not serialize. (Paths and what was being done come from `Context`.)
macro_rules! from_as_message {
    ($($t:ty),* $(,)?) => {$(
        impl From<$t> for Error {
            fn from(e: $t) -> Self {
                Error::Invalid { what: e.to_string(), help: String::new() }
            }
        }
    )*};
}

from_as_message!(
    std::io::Error,
    std::fmt::Error,
    serde_json::Error,
    toml::de::Error,
    toml::ser::Error,
    csv::Error,
    rayon::ThreadPoolBuildError,
);

impl<W> From<csv::IntoInnerError<W>> for Error {
    fn from(e: csv::IntoInnerError<W>) -> Self {
        Error::Invalid {
            what: e.to_string(),
            help: String::new(),
        }
    }
}

/// What was being done, added to an error: `result.context("reading X")?`.
pub trait Context<T> {
    fn context(self, context: impl Into<String>) -> Result<T>;
    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context.into(),
            inner: Box::new(e.into()),
        })
    }
    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context().into(),
            inner: Box::new(e.into()),
        })
    }
}

/// Returns an input error from a format string ("what\n  help: how").
#[macro_export]
macro_rules! bail {
    ($($t:tt)*) => {
        return Err($crate::Error::msg(format!($($t)*)))
    };
}

/// What to do about an I/O error, by its kind.
fn io_help(cause: &std::io::Error) -> &'static str {
    if cause.kind() == std::io::ErrorKind::StorageFull {
        // Every result file is written whole or not at all (`output::atomic_write`).
        "no space left on the device: free some, or give an --out on another disk; the same command then resumes where it stopped"
    } else {
        "check the path and its permissions"
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// An input error from a format string ("what\n  help: how"), as a value.
#[macro_export]
macro_rules! error_msg {
    ($($t:tt)*) => {
        $crate::Error::msg(format!($($t)*))
    };
}
