//! The raster back end: tiny-skia paths on an opaque pixmap, lidar beams blended straight into
//! the pixels, and the RGB image handed to callers.

use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke, Transform,
};

use super::canvas::{Canvas, Line, Style};
use super::{is_finite, v2, RgbImage, Scene, WALL_RGB};
use crate::Vec2;

impl Scene<'_> {
    /// The scene as an RGB image `width_px` wide (see [`Scene::raster_size`] for the height).
    pub fn to_rgb(&self, width_px: u32) -> RgbImage {
        let pixmap = self.to_pixmap(width_px);
        let (width, height) = (pixmap.width(), pixmap.height());
        // Every pixel is opaque (an opaque background under source-over drawing), so the
        // premultiplied RGBA of the pixmap is plain RGB plus 255.
        let mut data = vec![0u8; width as usize * height as usize * 3];
        for (rgb, rgba) in data.chunks_exact_mut(3).zip(pixmap.data().chunks_exact(4)) {
            rgb.copy_from_slice(&rgba[..3]);
        }
        RgbImage {
            width,
            height,
            data,
        }
    }

    /// The scene drawn on a pixmap `width_px` wide.
    pub(super) fn to_pixmap(&self, width_px: u32) -> Pixmap {
        let (min, max) = self.view_bounds();
        let (w, h) = self.raster_size(width_px);
        let mut pixmap = Pixmap::new(w, h).expect("raster_size keeps both sides in 1..=8192");
        pixmap.fill(rgba(WALL_RGB, 1.0));
        let scale = w as f32 / (max.x - min.x);
        let mut canvas = RasterCanvas {
            pixmap,
            scale,
            origin: Vec2::new(min.x, max.y),
            builder: PathBuilder::new(),
        };
        self.draw(&mut canvas, min, max);
        canvas.pixmap
    }
}

/// A pixmap being drawn on, with the world-to-pixel transform.
struct RasterCanvas {
    pixmap: Pixmap,
    /// Pixels per metre.
    scale: f32,
    /// The world point at pixel (0, 0): the view's top-left corner.
    origin: Vec2,
    /// Reused between shapes, so that drawing allocates no path per shape.
    builder: PathBuilder,
}

impl RasterCanvas {
    fn px(&self, p: Vec2) -> (f32, f32) {
        (
            (p.x - self.origin.x) * self.scale,
            (self.origin.y - p.y) * self.scale,
        )
    }

    /// Paint the path built so far, then hand its storage back to the builder.
    fn paint(&mut self, style: Style) {
        self.paint_with(style, FillRule::Winding);
    }

    fn paint_with(&mut self, style: Style, fill_rule: FillRule) {
        let builder = std::mem::take(&mut self.builder);
        let Some(path) = builder.finish() else {
            return;
        };
        if let Some((rgb, a)) = style.fill {
            let paint = solid(rgb, a);
            self.pixmap
                .fill_path(&path, &paint, fill_rule, Transform::identity(), None);
        }
        if let Some(s) = style.stroke {
            let paint = solid(s.rgb, s.alpha);
            let stroke = Stroke {
                width: (s.width_m * self.scale).max(0.0),
                line_cap: LineCap::Round,
                line_join: LineJoin::Round,
                ..Stroke::default()
            };
            self.pixmap
                .stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
        self.builder = path.clear();
    }

    /// Add points as one open (or closed) subpath, dropping points within half a pixel of the
    /// last one kept.
    fn add_points<I: IntoIterator<Item = Vec2>>(&mut self, points: I, close: bool) {
        let mut last: Option<(f32, f32)> = None;
        let mut pending: Option<(f32, f32)> = None;
        for p in points.into_iter().filter(|p| is_finite(*p)) {
            let (x, y) = self.px(p);
            match last {
                None => self.builder.move_to(x, y),
                Some((lx, ly)) => {
                    if (x - lx).powi(2) + (y - ly).powi(2) < 0.25 {
                        pending = Some((x, y));
                        continue;
                    }
                    self.builder.line_to(x, y);
                }
            }
            last = Some((x, y));
            pending = None;
        }
        if let Some((x, y)) = pending {
            self.builder.line_to(x, y);
        }
        if close && last.is_some() {
            self.builder.close();
        }
    }
}

impl Canvas for RasterCanvas {
    fn unit(&self) -> f32 {
        1.0 / self.scale
    }

    fn rect(&mut self, min: Vec2, max: Vec2, style: Style) {
        self.add_points(
            [min, Vec2::new(max.x, min.y), max, Vec2::new(min.x, max.y)],
            true,
        );
        self.paint(style);
    }

    fn polygon<I: IntoIterator<Item = Vec2>>(&mut self, points: I, style: Style, _class: &str) {
        self.add_points(points, true);
        self.paint(style);
    }

    fn region<'r, I: IntoIterator<Item = &'r [[f32; 2]]>>(
        &mut self,
        rings: I,
        style: Style,
        _class: &str,
    ) {
        for ring in rings {
            self.add_points(ring.iter().copied().map(v2), true);
        }
        self.paint_with(style, FillRule::EvenOdd);
    }

    fn polyline<I: IntoIterator<Item = Vec2>>(&mut self, points: I, stroke: Line, _class: &str) {
        self.add_points(points, false);
        self.paint(Style {
            fill: None,
            stroke: Some(stroke),
        });
    }

    fn circles<I: IntoIterator<Item = Vec2>>(
        &mut self,
        centres: I,
        radius_m: f32,
        style: Style,
        _class: &str,
    ) {
        let r = radius_m * self.scale;
        if r.is_nan() || r <= 0.0 {
            return;
        }
        for p in centres.into_iter().filter(|p| is_finite(*p)) {
            let (x, y) = self.px(p);
            self.builder.push_circle(x, y, r);
        }
        self.paint(style);
    }

    fn beams(&mut self, origin: Vec2, ends: &[Vec2], stroke: Line) {
        // One-pixel lines blended straight into the pixels: tiny-skia's anti-aliased hairlines
        // cost about 20 µs a beam, this about 1 µs, and it allocates nothing.
        let (ox, oy) = self.px(origin);
        for e in ends.iter().filter(|e| is_finite(**e)) {
            let (x, y) = self.px(*e);
            blend_line(&mut self.pixmap, (ox, oy), (x, y), stroke.rgb, stroke.alpha);
        }
    }
}

/// Draw a one-pixel anti-aliased line (Wu's: the coverage of each step split between the two
/// pixels across the line) in `rgb` at opacity `alpha`, clipped to the pixmap. The pixmap
/// must be opaque, as every pixmap here is.
fn blend_line(pixmap: &mut Pixmap, a: (f32, f32), b: (f32, f32), rgb: [u8; 3], alpha: f32) {
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.abs().max(dy.abs());
    if !(len.is_finite() && alpha > 0.0) {
        return;
    }
    // Clip the parameter range to the image (plus a pixel) so that long beams off-screen cost
    // nothing; this also bounds the loop below.
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, d, lo, hi) in [(a.0, dx, -1.0, w as f32), (a.1, dy, -1.0, h as f32)] {
        if d.abs() < 1e-12 {
            if p < lo || p > hi {
                return;
            }
        } else {
            let (ta, tb) = ((lo - p) / d, (hi - p) / d);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    if t0 > t1 {
        return;
    }
    let steps = (len * (t1 - t0)).ceil().max(1.0) as i64;
    let pixels = pixmap.pixels_mut();
    let mut plot = |x: i64, y: i64, cov: f32| {
        if x < 0 || y < 0 || x >= w || y >= h || cov <= 0.0 {
            return;
        }
        let k = alpha * cov;
        let px = &mut pixels[(y * w + x) as usize];
        let mix = |dst: u8, src: u8| (dst as f32 + (src as f32 - dst as f32) * k).round() as u8;
        let c = tiny_skia::PremultipliedColorU8::from_rgba(
            mix(px.red(), rgb[0]),
            mix(px.green(), rgb[1]),
            mix(px.blue(), rgb[2]),
            255,
        );
        if let Some(c) = c {
            *px = c;
        }
    };
    let x_major = dx.abs() >= dy.abs();
    for i in 0..=steps {
        let t = t0 + (t1 - t0) * i as f32 / steps as f32;
        // Pixel centres are at integer + 0.5.
        let (x, y) = (a.0 + dx * t - 0.5, a.1 + dy * t - 0.5);
        if x_major {
            let (xi, yf) = (x.round() as i64, y.floor());
            let f = y - yf;
            plot(xi, yf as i64, 1.0 - f);
            plot(xi, yf as i64 + 1, f);
        } else {
            let (yi, xf) = (y.round() as i64, x.floor());
            let f = x - xf;
            plot(xf as i64, yi, 1.0 - f);
            plot(xf as i64 + 1, yi, f);
        }
    }
}

/// A tiny-skia colour.
fn rgba(rgb: [u8; 3], alpha: f32) -> Color {
    Color::from_rgba8(
        rgb[0],
        rgb[1],
        rgb[2],
        (alpha.clamp(0.0, 1.0) * 255.0).round() as u8,
    )
}

/// An anti-aliased solid paint.
fn solid(rgb: [u8; 3], alpha: f32) -> Paint<'static> {
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    paint.set_color(rgba(rgb, alpha));
    paint
}
