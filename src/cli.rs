//! The command line (§C). `main.rs` only calls [`main`].

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::error::{Error, Result};

#[derive(Parser, Debug)]
#[command(
    name = "granudem",
    version,
    about = "3D DEM of granular media (Oquendo & Muñoz 2008) with validation and calibration"
)]
pub struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene: writes summary.json, series.csv, particles.csv.
    Run {
        /// Scene file (JSON; `granudem schema` prints its schema).
        scene: PathBuf,
        /// Output folder (default results/run).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the JSON Schema of scene files.
    Schema,
}

/// Parses the arguments and runs the command.
pub fn main() -> Result<()> {
    let cli = Cli::parse();
    if let Some(t) = cli.threads {
        if t == 0 {
            return Err(Error::input("--threads", 0, "at least one thread"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| Error::Failed(e.to_string()))?;
    }
    match cli.command {
        Command::Run { scene, out } => {
            let out = out.unwrap_or_else(|| PathBuf::from("results/run"));
            crate::run::command(&scene, &out, cli.quiet)?;
        }
        Command::Schema => println!("{}", crate::scene::schema()),
    }
    Ok(())
}
