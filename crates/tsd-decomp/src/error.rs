//! The error type of `tsd-decomp`.

use std::path::PathBuf;

/// Result with [`DecompError`] as the default error.
pub type Result<T, E = DecompError> = std::result::Result<T, E>;

/// Everything that can go wrong while loading a map or decomposing a task space.
#[derive(Debug, thiserror::Error)]
pub enum DecompError {
    /// A map file could not be read.
    #[error("{path}: cannot read map file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A map file is not valid TOML for the map schema (syntax, unknown keys, wrong types).
    #[error("{origin}: {message}")]
    Parse {
        /// The file (or `<string>`, `bundled:NAME`).
        origin: String,
        /// What the parser said.
        message: String,
    },
    /// A map is well-formed TOML but geometrically invalid.
    #[error("{origin}: {item}: {problem}")]
    InvalidMap {
        /// The file (or `<string>`, `bundled:NAME`).
        origin: String,
        /// The item at fault, e.g. `boundary`, `obstacle 3 ("pillar")`, `task.goal`.
        item: String,
        /// What is wrong with it.
        problem: String,
    },
    /// No bundled map has that name.
    #[error("no bundled map named {name:?} (bundled: {available})")]
    UnknownMap {
        /// The name asked for.
        name: String,
        /// The bundled names, comma-separated.
        available: String,
    },
    /// An object or footprint specification is not usable (`--object`, `object=`, a profile).
    #[error("{what} `{value}`: {problem}")]
    BadObject {
        /// `object`, `robot footprint`, ...
        what: String,
        /// The value at fault (the text given, or the field and its value).
        value: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A point given for a task (start, goal) is not usable.
    #[error("{what} at ({x:.3}, {y:.3}): {problem}")]
    BadPoint {
        /// `box start`, `goal`, ...
        what: String,
        /// x in metres.
        x: f32,
        /// y in metres.
        y: f32,
        /// What is wrong with it.
        problem: String,
    },
    /// The goal cannot be reached from the start with the required clearance.
    #[error(
        "no path with clearance {clearance_m:.3} m from ({sx:.2}, {sy:.2}) to ({gx:.2}, {gy:.2})"
    )]
    Unreachable {
        /// Start x.
        sx: f32,
        /// Start y.
        sy: f32,
        /// Goal x.
        gx: f32,
        /// Goal y.
        gy: f32,
        /// The clearance that was required.
        clearance_m: f32,
    },
    /// The start and the goal are connected, but only through a gap too narrow for the object.
    ///
    /// The message names the object, the width the planner needs and the narrowest gap of
    /// the widest way. For any object or robot but the paper pair the gaps are exact
    /// ([`crate::MidpointConfig::exact_gaps`]) and the need is the object's least width plus
    /// its margin on each side: `no path for the box 0.60 × 0.60 m from (1.00, 2.00) to
    /// (8.00, 2.00): it needs a gap of at least 0.70 m (its width 0.60 m plus 0.050 m on each
    /// side: min_clearance_m 0.350 m); the widest way passes about 0.65 m at (4.18, 2.12)`.
    /// The paper pair's planner keeps its grid margin: `… it needs a gap of at least 0.70 m
    /// (min_clearance_m 0.250 m plus two 0.050 m grid cells on each side); …`.
    #[error(
        "no path for {object} from ({sx:.2}, {sy:.2}) to ({gx:.2}, {gy:.2}): it needs a gap of at least {needed_m:.2} m ({}); the widest way passes about {width_m:.2} m at ({x:.2}, {y:.2})",
        need_text(*.exact, *.min_clearance_m, *.cell_m, *.object_width_m, *.robot_width_m)
    )]
    TooNarrow {
        /// The object planned for, as the message names it: `the box 0.60 × 0.60 m`,
        /// `the rect 0.60 × 0.30 m`, `the cylinder ⌀ 0.40 m`.
        object: String,
        /// Start x.
        sx: f32,
        /// Start y.
        sy: f32,
        /// Goal x.
        gx: f32,
        /// Goal y.
        gy: f32,
        /// The narrowest gap's x, m.
        x: f32,
        /// The narrowest gap's y, m.
        y: f32,
        /// The gap's width (twice the clearance at its middle), m.
        width_m: f32,
        /// The width the planner needs, m: twice `min_clearance_m` (exact gaps), or twice
        /// `min_clearance_m` plus two grid cells (the paper pair's grid).
        needed_m: f32,
        /// The minimum clearance in force, m.
        min_clearance_m: f32,
        /// The planner's grid cell, m.
        cell_m: f32,
        /// Whether the gaps were measured exactly (the need is `2 · min_clearance_m`), not on
        /// the grid.
        exact: bool,
        /// The object's least width (the narrowest gap it passes pushed squarely), m.
        object_width_m: f32,
        /// The robot's width, where it is wider than the object and sets the need, m.
        robot_width_m: Option<f32>,
    },
    /// A ROS occupancy grid (map_server YAML + image) is invalid, or a point does not fit it.
    #[error("{file}: {field}: {problem}")]
    RosMap {
        /// The YAML file (or the image, for image errors).
        file: String,
        /// The field or item at fault: `resolution`, `image`, `start`, `goal`, ...
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A decomposition parameter is out of its range.
    #[error("invalid parameter {name} = {value}: {problem}")]
    BadParameter {
        /// Parameter name (as the CLI flag / Python argument spells it).
        name: String,
        /// The value given.
        value: f64,
        /// What is wrong with it.
        problem: String,
    },
}

/// A TOML parse error of `text` on one line: `line L, column C: message (in `the line`)`,
/// instead of the parser's multi-line snippet.
pub fn toml_error_line(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim();
    let Some(span) = e.span() else {
        return message.to_string();
    };
    let start = span.start.min(text.len());
    let before = text.get(..start).unwrap_or("");
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = text
        .get(line_start..start)
        .map_or(1, |s| s.chars().count() + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let shown: String = line.chars().take(80).collect();
    let ellipsis = if line.chars().count() > 80 { "..." } else { "" };
    format!("line {line_no}, column {column}: {message} (in `{shown}{ellipsis}`)")
}

/// What a [`DecompError::TooNarrow`] says the width needed is made of.
fn need_text(
    exact: bool,
    min_clearance_m: f32,
    cell_m: f32,
    object_width_m: f32,
    robot_width_m: Option<f32>,
) -> String {
    if let (true, Some(w)) = (exact, robot_width_m) {
        format!(
            "the robot's width {w:.2} m, wider than the object's {object_width_m:.2} m, plus {:.3} m on each side: min_clearance_m {min_clearance_m:.3} m",
            min_clearance_m - 0.5 * w
        )
    } else if exact {
        format!(
            "its width {object_width_m:.2} m plus {:.3} m on each side: min_clearance_m {min_clearance_m:.3} m",
            min_clearance_m - 0.5 * object_width_m
        )
    } else {
        format!(
            "min_clearance_m {min_clearance_m:.3} m plus two {cell_m:.3} m grid cells on each side"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_errors_are_reported_on_one_line_with_their_position() {
        let text = "a = 1\nb = [1, 2\n";
        let e = toml::from_str::<toml::Value>(text).unwrap_err();
        let line = toml_error_line(text, &e);
        assert!(!line.contains('\n'), "one line: {line}");
        assert!(line.starts_with("line 2, column"), "{line}");
        assert!(line.contains("(in `b = [1, 2`)"), "{line}");
    }
}
