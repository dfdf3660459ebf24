//! The drawing surface both back ends implement, in world coordinates, and the pens and
//! paints the scene hands to it.

use crate::Vec2;

/// A stroke: colour, opacity, width in metres.
#[derive(Clone, Copy, Debug)]
pub(super) struct Line {
    pub rgb: [u8; 3],
    pub alpha: f32,
    pub width_m: f32,
}

impl Line {
    /// A stroke of `rgb` at opacity `alpha`, `width_m` metres wide.
    pub fn new(rgb: [u8; 3], alpha: f32, width_m: f32) -> Self {
        Line {
            rgb,
            alpha,
            width_m,
        }
    }
}

/// How to paint a closed shape: an optional fill `(colour, opacity)` and an optional stroke.
#[derive(Clone, Copy, Debug)]
pub(super) struct Style {
    pub fill: Option<([u8; 3], f32)>,
    pub stroke: Option<Line>,
}

impl Style {
    /// A fill alone.
    pub fn fill(rgb: [u8; 3], alpha: f32) -> Self {
        Style {
            fill: Some((rgb, alpha)),
            stroke: None,
        }
    }

    /// A stroke alone.
    pub fn stroke(rgb: [u8; 3], alpha: f32, width_m: f32) -> Self {
        Style {
            fill: None,
            stroke: Some(Line::new(rgb, alpha, width_m)),
        }
    }
}

/// A drawing surface in world coordinates (metres, y up). Non-finite points are skipped.
pub(super) trait Canvas {
    /// Metres per pixel (nominal for the SVG).
    fn unit(&self) -> f32;
    fn begin_group(&mut self, _id: &str) {}
    fn end_group(&mut self) {}
    fn rect(&mut self, min: Vec2, max: Vec2, style: Style);
    fn polygon<I: IntoIterator<Item = Vec2>>(&mut self, points: I, style: Style, class: &str);
    /// Closed rings filled together by the even-odd rule (pieces and their holes).
    fn region<'r, I: IntoIterator<Item = &'r [[f32; 2]]>>(
        &mut self,
        rings: I,
        style: Style,
        class: &str,
    );
    fn polyline<I: IntoIterator<Item = Vec2>>(&mut self, points: I, stroke: Line, class: &str);
    fn circles<I: IntoIterator<Item = Vec2>>(
        &mut self,
        centres: I,
        radius_m: f32,
        style: Style,
        class: &str,
    );
    /// Segments from `origin` to each end (lidar beams), without allocating per beam.
    fn beams(&mut self, origin: Vec2, ends: &[Vec2], stroke: Line);
    /// A short text label (SVG only).
    fn label(&mut self, _at: Vec2, _text: &str) {}
}
