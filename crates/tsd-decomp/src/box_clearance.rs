//! The clearances the box needs from the walls, m: what the map's task, the midpoint chain and
//! the decomposition keep by default. One home for both, so that `map.rs` and `midpoints.rs`
//! need not import each other.

/// The default clearance for a map's task and the comfortable clearance of a plan: the box's
/// half-diagonal (0.4 m box) plus 0.1 m.
pub const DEFAULT_CLEARANCE_M: f32 = 0.282_842_7 + 0.1;

/// The least clearance a plan keeps by default where passages are narrow: the box's half-width
/// (0.2 m) plus 5 cm, m. Squarely aligned, a box centred this far from a wall does not touch it.
pub const MIN_CLEARANCE_M: f32 = 0.25;
