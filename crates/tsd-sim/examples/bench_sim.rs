//! Measure the simulator: `cargo run --release -p tsd-sim --example bench_sim`.
//!
//! Prints the [`tsd_sim::SimBench`] figures as JSON.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let bench = tsd_sim::bench_sim(&tsd_sim::SimBenchConfig::default())?;
    let json = serde_json::to_string_pretty(&bench)?;
    #[allow(clippy::print_stdout)] // the example's output is its measurement
    {
        println!("{json}");
    }
    Ok(())
}
