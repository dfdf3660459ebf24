//! Python bindings of tsd: the native module `tsd._tsd`, wrapped by the `tsd` package
//! (`python/tsd`). Bindings only: every piece of logic lives in the Rust crates below.

mod controller;
mod env;
mod errors;
mod map;
mod plan;
mod policy;
mod sle_eval;
mod train;
mod vector;

/// Native core of the `tsd` package: maps, decomposition, the pushing environments and policies.
#[pyo3::pymodule]
mod _tsd {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::controller::{robot_profile, PyController};
    #[pymodule_export]
    use crate::env::{observation_elements, resolve_env_config, PyPushEnv};
    #[pymodule_export]
    use crate::errors::{
        ActionError, ConfigError, MapError, ModelError, PlanError, ResetNeeded, SimError, TsdError,
    };
    #[pymodule_export]
    use crate::map::{load_map, maps, PyMap};
    #[pymodule_export]
    use crate::plan::{decompose, default_max_subgoal_distance, PyPlan};
    #[pymodule_export]
    use crate::policy::{
        builtin_models, default_model, evaluate, export_onnx, interpolate, robots, soup, PyPolicy,
    };
    #[pymodule_export]
    use crate::sle_eval::evaluate_sle;
    #[pymodule_export]
    use crate::train::{train, train_config};
    #[pymodule_export]
    use crate::vector::PyVectorPushEnv;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        tsd_dqn::pin_matmul_threads(false);
        // What the pin set in the C environment, for `import tsd` to show in `os.environ`
        // (which Python read once, at start-up).
        let pinned: Vec<(String, String)> = ["RAYON_NUM_THREADS", tsd_dqn::PINNED_THREADS_VAR]
            .into_iter()
            .filter_map(|k| std::env::var(k).ok().map(|v| (k.to_string(), v)))
            .collect();
        m.setattr("_THREAD_ENV", pinned)?; // not in `__all__`: private
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("DEFAULT_SLE_SIZE_M", tsd_decomp::DEFAULT_SLE_SIZE_M)?;
        m.add(
            "MAX_SUBGOAL_BUDGET",
            tsd_sim::runner::MAX_BUDGET_PER_SUBGOAL,
        )?;
        // The runner's defaults (ε_s, m, and the step budget of a sub-goal), for the Python
        // defaults of Transport-v0 and `evaluate`.
        m.add(
            "SUBGOAL_RADIUS_M",
            f64::from(tsd_sim::runner::DEFAULT_SUBGOAL_RADIUS_M),
        )?;
        m.add(
            "SUBGOAL_BUDGET",
            tsd_sim::runner::DEFAULT_BUDGET_PER_SUBGOAL,
        )
    }
}
