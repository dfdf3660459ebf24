//! `tsd`: train, evaluate, decompose, reproduce, benchmark, export.

// The CLI's output is its purpose.
#![allow(clippy::print_stdout)]
// The doc comments of the clap arguments are the help text, whose `<L>`, `<map>` and `<out>`
// are placeholders, not HTML.
#![allow(rustdoc::invalid_html_tags)]

mod cmd_bench;
mod cmd_decompose;
mod cmd_eval;
mod cmd_export;
mod cmd_import;
mod cmd_maps;
mod cmd_reproduce;
mod cmd_robots;
mod cmd_soup;
mod cmd_train;
mod common;
mod eval_gif;
mod eval_mcap;
mod picture;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Object transportation by deep RL and task space decomposition (Eoh 2023): train a DQN to
/// push a box in a small square, then carry the box through large maps via sub-goals.
#[derive(Parser)]
#[command(name = "tsd", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a DQN in the standard learning environment (Algorithm 1).
    Train(cmd_train::TrainArgs),
    /// Evaluate a model in its SLE (Table 3) or on a map with or without TSD (Tables 4, 5).
    Eval(cmd_eval::EvalArgs),
    /// Decompose a map into sub-task spaces and sub-goals (Algorithms 2-4).
    Decompose(cmd_decompose::DecomposeArgs),
    /// The paper's Tables 4 and 5 with the shipped models, beside the paper's figures.
    Reproduce(cmd_reproduce::ReproduceArgs),
    /// Measure the simulator, the soak test, the DQN update or the decomposer.
    Bench(cmd_bench::BenchArgs),
    /// List the bundled maps with their size and default task.
    Maps(cmd_maps::MapsArgs),
    /// List the built-in robot profiles (--robot NAME): footprint, mass, limits, lidar.
    Robots(cmd_robots::RobotsArgs),
    /// Convert a ROS map_server occupancy grid (YAML + PGM/PNG) into a map file.
    ImportMap(cmd_import::ImportArgs),
    /// Export a model's Q-network as an ONNX file (docs/deploy.md).
    Export(cmd_export::ExportArgs),
    /// Average the weights of models fine-tuned from one model (a model soup).
    Soup(cmd_soup::SoupArgs),
    /// Interpolate a fine-tune's weights with those of the model it started from (WiSE-FT).
    Interpolate(cmd_soup::InterpolateArgs),
}

fn main() {
    // `tsd ... | head` closes stdout early: end quietly, as a Unix filter does, instead of
    // printing the println! panic (Rust ignores SIGPIPE).
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") {
            std::process::exit(141);
        }
        default_hook(info);
    }));
    tsd_dqn::pin_matmul_threads(true);
    let cli = Cli::parse();
    let result: Result<()> = match cli.command {
        Command::Train(a) => cmd_train::run(&a),
        Command::Eval(a) => cmd_eval::run(&a),
        Command::Decompose(a) => cmd_decompose::run(&a),
        Command::Reproduce(a) => cmd_reproduce::run(&a),
        Command::Bench(a) => cmd_bench::run(&a),
        Command::Maps(a) => cmd_maps::run(&a),
        Command::Robots(a) => cmd_robots::run(&a),
        Command::ImportMap(a) => cmd_import::run(&a),
        Command::Export(a) => cmd_export::run(&a),
        Command::Soup(a) => cmd_soup::run(&a),
        Command::Interpolate(a) => cmd_soup::run_interpolate(&a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", one_line(&e));
        std::process::exit(1);
    }
}

/// An error and its causes on one line, each cause once: a cause whose text its parent's
/// message already holds (`cannot read x: Is a directory`) is not repeated.
fn one_line(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if !text.contains(c.trim()) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&c);
        }
    }
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}
