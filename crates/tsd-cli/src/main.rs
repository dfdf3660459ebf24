//! `tsd`: train, evaluate, decompose, reproduce, benchmark.

fn main() {
    println!("tsd {}", env!("CARGO_PKG_VERSION"));
}
