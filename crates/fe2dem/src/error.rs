//! The error kinds that decide the exit status (README, "Exit status"):
//! 2 for bad input, 1 otherwise.

use dem::error::InputError;

/// A bad-input error (exit status 2): an impossible parameter or a malformed file.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Exit status of an error: 2 for bad input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    for cause in e.chain() {
        if cause.is::<BadInput>() {
            return 2;
        }
        if let Some(ie) = cause.downcast_ref::<InputError>() {
            return if ie.is_bad_input() { 2 } else { 1 };
        }
        if let Some(e) = cause.downcast_ref::<multiscale::MultiscaleError>()
            && e.is_bad_input()
        {
            return 2;
        }
        if cause.is::<clap::Error>() {
            return 2;
        }
    }
    1
}

/// Shorthand for a bad-input error.
pub fn bad(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(BadInput(msg.into()))
}
