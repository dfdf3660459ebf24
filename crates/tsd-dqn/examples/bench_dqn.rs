//! Print the DQN benchmarks as JSON: `cargo run --release -p tsd-dqn --example bench_dqn [iters]`
//! (add `--no-default-features` for gemm's AVX2/FMA kernels on an AVX-512 machine).
#![allow(clippy::print_stdout)] // an example's job is to print

fn main() -> tsd_dqn::Result<()> {
    tsd_dqn::pin_matmul_threads(true);
    let iters: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(50);
    let upd = tsd_dqn::bench_update(iters)?;
    let single = tsd_dqn::bench_update_with(
        &tsd_dqn::DqnConfig::paper(),
        tsd_dqn::bench::PAPER_OBS_DIM,
        tsd_dqn::bench::PAPER_N_ACTIONS,
        iters,
    )?;
    let act = tsd_dqn::bench_act(iters * 4, 200)?;
    let parts = tsd_dqn::bench::bench_update_parts(iters)?;
    let json = serde_json::json!({ "gemm_kernels": tsd_dqn::network::gemm_kernels(), "update_double_dqn": upd, "update_dqn": single, "act": act, "parts": parts });
    println!(
        "{}",
        serde_json::to_string_pretty(&json).unwrap_or_default()
    );
    Ok(())
}
