//! What the integration tests share: the binary under test, and assertions on how it ended
//! (in the manner of assert_cmd, in a few lines: `srl().arg("validate").assert().code(2)
//! .stderr(predicate::str::contains("line 3"))`).

#![allow(dead_code, reason = "each test file uses its own part")]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The `srl-sweep` binary built for these tests.
pub fn srl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_srl-sweep"))
}

/// An example's binary (built by `cargo test` beside the tests' own: examples are targets
/// cargo test compiles), e.g. `example("chain_walk")`.
pub fn example(name: &str) -> PathBuf {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_srl-sweep"));
    let path = bin
        .parent()
        .expect("the binary's directory")
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.exists(),
        "{} is not built: cargo test builds the examples with the tests",
        path.display()
    );
    path
}

/// Running a command to its end and checking how it ended.
pub trait Run {
    /// Runs it, its output captured.
    fn assert(&mut self) -> Assert;
}

impl Run for Command {
    fn assert(&mut self) -> Assert {
        let output = self
            .output()
            .unwrap_or_else(|e| panic!("running {self:?}: {e}"));
        Assert {
            command: format!("{self:?}"),
            output,
        }
    }
}

/// How a command ended; each check panics with its output when it fails.
pub struct Assert {
    command: String,
    output: Output,
}

impl Assert {
    fn fail(&self, what: &str) -> ! {
        panic!(
            "{}: {what}\nexit: {:?}\nstdout:\n{}\nstderr:\n{}",
            self.command,
            self.output.status.code(),
            String::from_utf8_lossy(&self.output.stdout),
            String::from_utf8_lossy(&self.output.stderr)
        )
    }

    /// It exited with 0.
    pub fn success(self) -> Self {
        if !self.output.status.success() {
            self.fail("expected success");
        }
        self
    }

    /// It exited with anything but 0.
    pub fn failure(self) -> Self {
        if self.output.status.success() {
            self.fail("expected a failure");
        }
        self
    }

    /// It exited with `code`.
    pub fn code(self, code: i32) -> Self {
        if self.output.status.code() != Some(code) {
            self.fail(&format!("expected exit code {code}"));
        }
        self
    }

    /// Its standard output is as `text` says.
    pub fn stdout(self, text: predicate::Text) -> Self {
        if !text.holds(&String::from_utf8_lossy(&self.output.stdout)) {
            self.fail(&format!("stdout: expected {text:?}"));
        }
        self
    }

    /// Its standard error is as `text` says.
    pub fn stderr(self, text: predicate::Text) -> Self {
        if !text.holds(&String::from_utf8_lossy(&self.output.stderr)) {
            self.fail(&format!("stderr: expected {text:?}"));
        }
        self
    }

    /// What it wrote and how it exited.
    pub fn get_output(&self) -> &Output {
        &self.output
    }
}

/// What an output should say.
pub mod predicate {
    /// Checks of text.
    pub mod str {
        use super::Text;

        /// The text contains `s`.
        pub fn contains(s: impl Into<String>) -> Text {
            Text::Contains(s.into())
        }

        /// The text starts with `s`.
        pub fn starts_with(s: impl Into<String>) -> Text {
            Text::StartsWith(s.into())
        }
    }

    /// A check of text.
    #[derive(Debug, Clone)]
    pub enum Text {
        /// Holds `.0` somewhere.
        Contains(String),
        /// Begins with `.0`.
        StartsWith(String),
        /// Both hold.
        And(Box<Text>, Box<Text>),
    }

    impl Text {
        /// This and `other`.
        pub fn and(self, other: Text) -> Text {
            Text::And(Box::new(self), Box::new(other))
        }

        /// Whether `text` is as this says.
        pub fn holds(&self, text: &str) -> bool {
            match self {
                Text::Contains(s) => text.contains(s.as_str()),
                Text::StartsWith(s) => text.starts_with(s.as_str()),
                Text::And(a, b) => a.holds(text) && b.holds(text),
            }
        }
    }
}
