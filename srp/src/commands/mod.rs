//! One module per subcommand: its clap arguments and its `run` function.

pub mod campaign;
pub mod completions;
pub mod hil;
pub mod paper;
pub mod pil;
pub mod report;
pub mod sensitivity;
pub mod settings;
pub mod soak;
pub mod step;
pub mod sweep;
