//! `clutch reproduce`: the paper's experiment in simulation, its recording and report.

use std::path::PathBuf;

use clap::Args;
use clutch_lab::reproduce::reproduce;
use clutch_recording::Encoding;

use super::args::encoding;
use super::console::emit;
use super::error::Error;

// The options of `reproduce` (its help text is the doc comment of `Command::Reproduce`).
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output folder.
    #[arg(long, default_value = "out/reproduce")]
    out_dir: PathBuf,
    /// Simulated time, s.
    #[arg(long, default_value_t = 150.0)]
    duration: f64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Message encoding of the recording: `protobuf` (compact, the default) or `json`.
    #[arg(long, default_value = "protobuf", value_parser = encoding)]
    encoding: Encoding,
}

pub fn run(quiet: bool, a: &ReproduceArgs) -> Result<(), Error> {
    let made = reproduce(&a.out_dir, a.duration, a.seed, a.encoding, quiet)?;
    // A failed print (a full or closed stdout) leaves the folder's files as they were.
    emit(&made.text)?;
    Ok(made.commit()?)
}
