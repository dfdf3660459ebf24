//! The picture of a map evaluation (`tsd eval --png/--svg`, `tsd reproduce`'s img/): the map,
//! the plan (with TSD) and the box's trajectories.

use std::path::Path;

use anyhow::Result;
use tsd_decomp::{Map, Plan};
use tsd_sim::render::{Scene, Trajectory};
use tsd_sim::EvalReport;

/// The picture of an evaluation: the map, the plan (with TSD), the box's trajectories.
pub fn picture_of<'a>(
    map: &'a Map,
    plan: &'a Plan,
    report: &EvalReport,
    with_plan: bool,
) -> SceneOwned<'a> {
    let trajectories = report
        .trial_results
        .iter()
        .map(|t| Trajectory {
            points: t.trajectory.clone(),
            success: t.success,
        })
        .collect();
    let title = format!(
        "{}: L = {} m, {}; {}/{} successes",
        map.name,
        report.sle_size,
        match report.max_subgoal_distance {
            Some(d) => format!("d_max = {d} m"),
            None => "without TSD".to_string(),
        },
        report.successes,
        report.trials
    );
    SceneOwned {
        map,
        plan: with_plan.then_some(plan),
        trajectories,
        title,
    }
}

/// A scene that owns its trajectories.
pub struct SceneOwned<'a> {
    map: &'a Map,
    plan: Option<&'a Plan>,
    trajectories: Vec<Trajectory>,
    title: String,
}

impl SceneOwned<'_> {
    fn scene(&self) -> Scene<'_> {
        let mut s = Scene::new(self.map)
            .with_trajectories(&self.trajectories)
            .with_title(self.title.clone());
        if let Some(p) = self.plan {
            s = s.with_plan(p);
        }
        s
    }

    /// Write the SVG.
    pub fn save_svg(&self, path: &Path) -> Result<()> {
        self.scene().save_svg(path)?;
        Ok(())
    }

    /// Write the PNG (its folder must exist).
    pub fn save_png(&self, path: &Path, width_px: u32) -> Result<()> {
        self.scene().save_png(path, width_px)?;
        Ok(())
    }
}
