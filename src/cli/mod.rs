//! Subcommands of the `ecoswarm` binary that are more than a few lines.

pub mod bench;
pub mod progress;
