//! The object's part of observation layout v2 (the `obs` module describes the layouts): the yaw
//! pair of the object's symmetry and the object's descriptor. A module of its own so that the
//! environment computes them without importing the layout's description (which imports the
//! environment's configuration).

use tsd_decomp::Shape;

/// Floats the object's descriptor appends in layout v2: the shape one-hot (3), the length and
/// the width (2).
pub const OBJECT_DESCRIPTOR_LEN: usize = 5;

/// The divisor of the object's length and width in layout v2, m (a fixed 1 m, so that the
/// value is the extent in metres and one model reads every object on one scale).
pub const OBJECT_SCALE_M: f32 = 1.0;

/// The yaw pair of layout v2 for `shape` at yaw `psi` relative to the robot's heading (rad):
/// `(cos kψ, sin kψ)` with `k` the shape's symmetry (4 square, 2 rectangle), `(0, 0)` for a
/// cylinder.
pub fn yaw_pair(shape: &Shape, psi: f32) -> (f32, f32) {
    match shape.symmetry() {
        0 => (0.0, 0.0),
        k => {
            let a = k as f32 * psi;
            (a.cos(), a.sin())
        }
    }
}

/// Write the object's descriptor of layout v2 into `out` ([`OBJECT_DESCRIPTOR_LEN`] floats):
/// `[is_square, is_rect, is_cylinder, length / OBJECT_SCALE_M, width / OBJECT_SCALE_M]`.
pub fn object_descriptor(shape: &Shape, out: &mut [f32]) {
    debug_assert_eq!(out.len(), OBJECT_DESCRIPTOR_LEN, "descriptor buffer length");
    let (onehot, l, w) = match *shape {
        Shape::Square { side_m } => ([1.0, 0.0, 0.0], side_m, side_m),
        Shape::Rect { length_m, width_m } => ([0.0, 1.0, 0.0], length_m, width_m),
        Shape::Cylinder { diameter_m } => ([0.0, 0.0, 1.0], diameter_m, diameter_m),
    };
    out[..3].copy_from_slice(&onehot);
    out[3] = l / OBJECT_SCALE_M;
    out[4] = w / OBJECT_SCALE_M;
}
