//! The subcommands of the `ecoswarm` binary, one file each, and what they share: the error
//! every command returns (`CliError`: a message and an exit code), the Ctrl-C flag, and loading.

pub mod bench;
pub mod crossing;
pub mod depth;
pub mod endurance;
pub mod output;
pub mod progress;
pub mod reproduce;
pub mod run;
pub mod stress;
pub mod sweep;
pub mod validate;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use ecoswarm::experiments::Stop;
use ecoswarm::prelude::*;

/// Prints a line to stdout; a closed pipe (`ecoswarm … | head`) is not an error worth a panic.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}
pub(crate) use say;

/// Exit code for bad input (scenario, arguments, an output folder that is not ours).
pub const BAD_INPUT: u8 = 2;
/// Exit code of a command stopped by Ctrl-C (128 + SIGINT), what it finished kept.
pub const INTERRUPTED_EXIT: u8 = 130;

/// Why a command did not succeed: printed as `error: {message}` (unless empty), exit `code`.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub message: String,
}

impl CliError {
    /// Bad input: exit 2.
    pub fn input(message: impl std::fmt::Display) -> Self {
        CliError { code: BAD_INPUT, message: message.to_string() }
    }

    /// Anything else that failed (writing, serialising): exit 1.
    pub fn failure(message: impl std::fmt::Display) -> Self {
        CliError { code: 1, message: message.to_string() }
    }

    /// Stopped by Ctrl-C: exit 130; `message` says what was kept.
    pub fn interrupted(message: impl std::fmt::Display) -> Self {
        CliError { code: INTERRUPTED_EXIT, message: message.to_string() }
    }
}

impl From<ScenarioError> for CliError {
    fn from(e: ScenarioError) -> Self {
        CliError::input(e)
    }
}

/// What every command gets from the global options.
pub struct Context {
    pub assets: Assets,
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the Ctrl-C handler: the first SIGINT asks every long command to stop between ticks.
pub fn catch_interrupts() {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
}

/// The stop request Ctrl-C raises.
pub fn stop() -> Stop {
    Stop::on(&INTERRUPTED)
}

/// Loads a scenario file (or a bundled one) with the context's hardware profiles.
pub fn load_scenario(path: &Path, ctx: &Context) -> Result<LoadedScenario, CliError> {
    Ok(load(path, &ctx.assets)?)
}
