//! The SVG back end: a document in metres (y negated) with a title and a legend line above the
//! view, and the text helpers it needs.

use std::fmt::Write as _;

use super::canvas::{Canvas, Line, Style};
use super::{is_finite, v2, Scene, SVG_WIDTH_PX};
use crate::Vec2;

impl Scene<'_> {
    /// The scene as an SVG document (UTF-8 text), in metres with y negated.
    pub fn to_svg(&self) -> String {
        let (min, max) = self.view_bounds();
        let span = max - min;
        let unit = span.x / SVG_WIDTH_PX;
        let title = self.title_line();
        let legend = self.legend();
        let legend_chars: usize = legend.iter().map(|(t, _)| t.chars().count()).sum();
        let label_font = (span.max_element() / 60.0).max(14.0 * unit);
        // Shrink the text lines to the width (about 0.55 em per character in sans-serif).
        let longest = title.chars().count().max(legend_chars).max(1) as f32;
        let font = label_font.min(0.97 * span.x / (0.55 * longest));
        let lines = if legend.is_empty() { 1.0 } else { 2.0 };
        let band = font * (0.6 + 1.3 * lines);
        // The viewBox in SVG coordinates (x, -y): the view plus the text band above it.
        let (vx, vy, vw, vh) = (min.x, -max.y - band, span.x, span.y + band);
        let view_box = [vx, vy, vw, vh];
        let svg = svg_open(&title, view_box, (min, max));
        let mut canvas = SvgCanvas {
            out: svg,
            unit,
            font: label_font,
        };
        self.draw(&mut canvas, min, max);
        let mut svg = canvas.out;
        svg.push_str("</g>\n");
        let x = min.x + font * 0.3;
        let text = |svg: &mut String, class: &str, line: f32| {
            text_open(svg, class, Vec2::new(x, vy + font * line), font, unit);
        };
        text(&mut svg, "title", 1.2);
        svg.push_str(&xml_escape(&title));
        svg.push_str("</text>\n");
        if !legend.is_empty() {
            text(&mut svg, "legend", 2.5);
            write_legend(&mut svg, &legend);
            svg.push_str("</text>\n");
        }
        svg.push_str("</svg>\n");
        svg
    }
}

/// The start of the document: the root element with its `viewBox` (`[x, y, w, h]` in SVG
/// coordinates), the title, a white background, and the group clipped to the view
/// `(min, max)` (world coordinates) that the drawing goes into.
fn svg_open(title: &str, view_box: [f32; 4], (min, max): (Vec2, Vec2)) -> String {
    let [vx, vy, vw, vh] = view_box;
    let span = max - min;
    let mut svg = String::with_capacity(16 * 1024);
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}" width="{}" height="{}">"#,
        trim_num(vx),
        trim_num(vy),
        trim_num(vw),
        trim_num(vh),
        SVG_WIDTH_PX,
        (SVG_WIDTH_PX * vh / vw).round()
    );
    svg.push('\n');
    let _ = writeln!(svg, "<title>{}</title>", xml_escape(title));
    let _ = writeln!(
        svg,
        r#"<rect x="{}" y="{}" width="{}" height="{}" fill="white"/>"#,
        trim_num(vx),
        trim_num(vy),
        trim_num(vw),
        trim_num(vh)
    );
    // Everything but the text is clipped to the view, away from the text band.
    let _ = writeln!(
        svg,
        r#"<clipPath id="view"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
        trim_num(min.x),
        trim_num(-max.y),
        trim_num(span.x),
        trim_num(span.y)
    );
    svg.push_str("<g clip-path=\"url(#view)\">\n");
    svg
}

/// The legend's pieces, each in its colour (a `tspan`) or in the line's black.
fn write_legend(svg: &mut String, legend: &[(String, Option<[u8; 3]>)]) {
    for (text, colour) in legend {
        match colour {
            Some(rgb) => {
                let _ = write!(
                    svg,
                    r#"<tspan fill="{}">{}</tspan>"#,
                    hex(*rgb),
                    xml_escape(text)
                );
            }
            None => svg.push_str(&xml_escape(text)),
        }
    }
}

/// The SVG document being written, with its nominal pixel size and label font, m.
struct SvgCanvas {
    out: String,
    unit: f32,
    font: f32,
}

impl SvgCanvas {
    fn paint_attrs(&mut self, style: Style) {
        match style.fill {
            Some((rgb, a)) => {
                let _ = write!(self.out, r#" fill="{}""#, hex(rgb));
                if a < 1.0 {
                    let _ = write!(self.out, r#" fill-opacity="{}""#, trim_num(a));
                }
            }
            None => self.out.push_str(r#" fill="none""#),
        }
        if let Some(s) = style.stroke {
            self.stroke_attrs(s);
        }
    }

    fn stroke_attrs(&mut self, s: Line) {
        let _ = write!(
            self.out,
            r#" stroke="{}" stroke-width="{}""#,
            hex(s.rgb),
            trim_num(s.width_m)
        );
        if s.alpha < 1.0 {
            let _ = write!(self.out, r#" stroke-opacity="{}""#, trim_num(s.alpha));
        }
    }

    /// `x,y x,y ...` in SVG coordinates, dropping points closer than half a pixel to the last.
    fn points<I: IntoIterator<Item = Vec2>>(&mut self, points: I, decimate: bool) -> usize {
        let tol2 = if decimate {
            (0.5 * self.unit).powi(2)
        } else {
            0.0
        };
        let mut last: Option<Vec2> = None;
        let mut pending: Option<Vec2> = None;
        let mut n = 0;
        for p in points.into_iter().filter(|p| is_finite(*p)) {
            if let Some(l) = last {
                if (p - l).length_squared() < tol2 {
                    pending = Some(p);
                    continue;
                }
            }
            self.point(p, n);
            n += 1;
            last = Some(p);
            pending = None;
        }
        if let Some(p) = pending {
            self.point(p, n);
            n += 1;
        }
        n
    }

    fn point(&mut self, p: Vec2, n: usize) {
        if n > 0 {
            self.out.push(' ');
        }
        let _ = write!(self.out, "{},{}", trim_num(p.x), trim_num(-p.y));
    }
}

impl Canvas for SvgCanvas {
    fn unit(&self) -> f32 {
        self.unit
    }

    fn begin_group(&mut self, id: &str) {
        let _ = writeln!(self.out, r#"<g id="{id}">"#);
    }

    fn end_group(&mut self) {
        self.out.push_str("</g>\n");
    }

    fn rect(&mut self, min: Vec2, max: Vec2, style: Style) {
        let _ = write!(
            self.out,
            r#"<rect x="{}" y="{}" width="{}" height="{}""#,
            trim_num(min.x),
            trim_num(-max.y),
            trim_num(max.x - min.x),
            trim_num(max.y - min.y)
        );
        self.paint_attrs(style);
        self.out.push_str("/>\n");
    }

    fn polygon<I: IntoIterator<Item = Vec2>>(&mut self, points: I, style: Style, class: &str) {
        let _ = write!(self.out, r#"<polygon class="{class}" points=""#);
        self.points(points, false);
        self.out.push('"');
        self.paint_attrs(style);
        if style.stroke.is_some() {
            self.out.push_str(r#" stroke-linejoin="round""#);
        }
        self.out.push_str("/>\n");
    }

    fn region<'r, I: IntoIterator<Item = &'r [[f32; 2]]>>(
        &mut self,
        rings: I,
        style: Style,
        class: &str,
    ) {
        let _ = write!(self.out, r#"<path class="{class}" d=""#);
        let mut any = false;
        for ring in rings {
            let mut first = true;
            for p in ring.iter().copied().map(v2).filter(|p| is_finite(*p)) {
                let _ = write!(
                    self.out,
                    "{}{},{}",
                    if first { "M" } else { "L" },
                    trim_num(p.x),
                    trim_num(-p.y)
                );
                first = false;
            }
            if !first {
                self.out.push('Z');
                any = true;
            }
        }
        if !any {
            self.out.push_str("M0,0");
        }
        self.out.push_str(r#"" fill-rule="evenodd""#);
        self.paint_attrs(style);
        self.out.push_str("/>\n");
    }

    fn polyline<I: IntoIterator<Item = Vec2>>(&mut self, points: I, stroke: Line, class: &str) {
        let _ = write!(self.out, r#"<polyline class="{class}" points=""#);
        self.points(points, true);
        self.out.push_str(r#"" fill="none""#);
        self.stroke_attrs(stroke);
        self.out
            .push_str(r#" stroke-linejoin="round" stroke-linecap="round"/>"#);
        self.out.push('\n');
    }

    fn circles<I: IntoIterator<Item = Vec2>>(
        &mut self,
        centres: I,
        radius_m: f32,
        style: Style,
        class: &str,
    ) {
        for p in centres.into_iter().filter(|p| is_finite(*p)) {
            let _ = write!(
                self.out,
                r#"<circle class="{class}" cx="{}" cy="{}" r="{}""#,
                trim_num(p.x),
                trim_num(-p.y),
                trim_num(radius_m)
            );
            self.paint_attrs(style);
            self.out.push_str("/>\n");
        }
    }

    fn beams(&mut self, origin: Vec2, ends: &[Vec2], stroke: Line) {
        if ends.is_empty() {
            return;
        }
        self.out.push_str(r#"<path class="lidar" d=""#);
        for e in ends.iter().filter(|e| is_finite(**e)) {
            let _ = write!(
                self.out,
                "M{},{}L{},{}",
                trim_num(origin.x),
                trim_num(-origin.y),
                trim_num(e.x),
                trim_num(-e.y)
            );
        }
        self.out.push_str(r#"" fill="none""#);
        self.stroke_attrs(stroke);
        self.out.push_str("/>\n");
    }

    fn label(&mut self, at: Vec2, text: &str) {
        if !is_finite(at) {
            return;
        }
        text_open(
            &mut self.out,
            "label",
            Vec2::new(at.x, -at.y),
            self.font * 0.8,
            self.unit,
        );
        self.out.push_str(&xml_escape(text));
        self.out.push_str("</text>\n");
    }
}

/// `#rrggbb`.
fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

/// A number with at most 3 decimals (millimetres), without trailing zeros.
pub(super) fn trim_num(v: f32) -> String {
    if !v.is_finite() {
        return "0".to_string();
    }
    let mut s = format!("{v:.3}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// Open a `<text>` element at `at` (SVG coordinates) of `font_m` metres. The text is laid out
/// in nominal pixels and scaled to metres: some renderers (librsvg) garble glyphs whose font
/// size is a small fraction of a user unit.
fn text_open(out: &mut String, class: &str, at: Vec2, font_m: f32, unit: f32) {
    let unit = if unit > 0.0 && unit.is_finite() {
        unit
    } else {
        1.0
    };
    let _ = write!(
        out,
        r#"<text class="{class}" transform="translate({} {}) scale({:.6})" font-family="sans-serif" font-size="{}" fill="black" xml:space="preserve">"#,
        trim_num(at.x),
        trim_num(at.y),
        unit,
        trim_num(font_m / unit)
    );
}

/// `s` with XML's special characters escaped.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(ch),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_without_trailing_zeros() {
        assert_eq!(trim_num(6.0), "6");
        assert_eq!(trim_num(-0.0001), "0");
        assert_eq!(trim_num(1.25), "1.25");
        assert_eq!(trim_num(f32::NAN), "0");
    }
}
