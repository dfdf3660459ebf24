//! Measure the simulator:
//! `cargo run --release -p tsd-sim --example bench_sim -- [SUBSTEPS] [SOLVER_ITERATIONS]`.
//!
//! Prints the [`tsd_sim::SimBench`] figures as JSON (the defaults of the env unless given).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut cfg = tsd_sim::SimBenchConfig::default();
    if let Some(s) = args.first() {
        cfg.env.substeps = s.parse()?;
    }
    if let Some(s) = args.get(1) {
        cfg.env.physics.solver_iterations = s.parse()?;
    }
    let bench = tsd_sim::bench_sim(&cfg)?;
    let json = serde_json::to_string_pretty(&bench)?;
    #[allow(clippy::print_stdout)] // the example's output is its measurement
    {
        println!("{json}");
    }
    Ok(())
}
