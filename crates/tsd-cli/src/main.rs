//! `tsd`: train, evaluate, decompose, reproduce, benchmark.

mod cmd_maps;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Object transportation by deep RL and task space decomposition (Eoh 2023).
#[derive(Parser)]
#[command(name = "tsd", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the bundled maps with their size and default task.
    Maps(cmd_maps::MapsArgs),
}

fn main() {
    let cli = Cli::parse();
    let result: Result<()> = match cli.command {
        Command::Maps(a) => cmd_maps::run(&a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
