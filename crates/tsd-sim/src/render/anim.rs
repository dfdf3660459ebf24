//! The animated GIF of a recorded run ([`Recording`]): one raster frame of the [`Scene`] (the
//! map, the plan in force, the box's trail so far, the lidar beams, the current sub-goal, the
//! box and the robot) every `every` control steps, and a progress bar along the bottom edge.
//!
//! Frames are taken at steps `0, every, 2·every, …` and at the last step, so a run of `n`
//! steps gives `ceil(n / every) + 1` frames ([`frame_steps`]). The default `every`
//! ([`auto_every`]) keeps a run to at most [`AUTO_FRAMES`]` + 1` frames.
//!
//! Colours come from one fixed palette: the renderer's colours and their blends with the free
//! space and the walls (what anti-aliasing and translucent fills make), so that no frame is
//! quantised on its own and nothing flickers. After the first, each frame stores only the
//! rectangle that changed, with the unchanged pixels in it transparent.

use std::borrow::Cow;
use std::path::Path;

use tsd_decomp::Plan;

use super::scene::write_file;
use super::{
    LiveState, RenderError, RgbImage, Scene, BEAM_RGB, BOX_RGB, CURRENT_GOAL_RGB, FAILURE_RGB,
    FREE_RGB, GOAL_RGB, MIDPOINT_RGB, OUTLINE_RGB, PASSAGE_RGB, ROBOT_RGB, SQUARE_PALETTE,
    SUBGOAL_RGB, SUCCESS_RGB, TIGHT_RGB, TRAIL_RGB, WALL_RGB,
};
use crate::replay::Recording;
use crate::Vec2;

/// The most frames (after the first) that the default frame interval gives a run.
pub const AUTO_FRAMES: u64 = 240;
/// The palette index left transparent in the frames after the first.
const TRANSPARENT: u8 = 255;

/// How to draw and time an animation.
#[derive(Clone, Debug, PartialEq)]
pub struct GifOptions {
    /// A frame every this many control steps (`None`: [`auto_every`] of the run's length).
    pub every: Option<u32>,
    /// The width of the frames, px (16..=4096); the height follows the map's aspect ratio.
    pub width_px: u32,
    /// How long each frame shows, in hundredths of a second.
    pub delay_cs: u16,
    /// How long the last frame shows, in hundredths of a second.
    pub hold_cs: u16,
}

impl Default for GifOptions {
    /// Frames 640 px wide at 20 per second, the last held for 2 s.
    fn default() -> Self {
        GifOptions {
            every: None,
            width_px: 640,
            delay_cs: 5,
            hold_cs: 200,
        }
    }
}

/// What was written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GifSummary {
    /// Frames in the animation.
    pub frames: usize,
    /// Control steps between frames.
    pub every: u32,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Size of the file, bytes.
    pub bytes: usize,
}

/// The default frame interval for a run of `n_steps`: `ceil(n_steps / AUTO_FRAMES)`, at least 1.
pub fn auto_every(n_steps: usize) -> u32 {
    let e = (n_steps as u64).div_ceil(AUTO_FRAMES).max(1);
    u32::try_from(e).unwrap_or(u32::MAX)
}

/// The steps drawn for a run of `n_steps`: `0, every, 2·every, …` and `n_steps` itself, so
/// `ceil(n_steps / every) + 1` of them (`every` 0 counts as 1).
pub fn frame_steps(n_steps: usize, every: u32) -> Vec<usize> {
    let every = every.max(1) as usize;
    let mut steps: Vec<usize> = (0..=n_steps).step_by(every).collect();
    if steps.last() != Some(&n_steps) {
        steps.push(n_steps);
    }
    steps
}

/// Write the animation of `rec` to `path` (atomically, see [`crate::fsio::write_atomic`]).
/// `plan` is the plan the run started with (`None`: none drawn; re-plans come from `rec`).
pub fn save_gif(
    path: impl AsRef<Path>,
    rec: &Recording,
    plan: Option<&Plan>,
    opts: &GifOptions,
) -> Result<GifSummary, RenderError> {
    let path = path.as_ref();
    let (bytes, summary) = encode(rec, plan, opts, path)?;
    write_file(path, &bytes)?;
    Ok(summary)
}

/// The animation of `rec` as the bytes of a GIF file (see [`save_gif`]).
pub fn gif_bytes(
    rec: &Recording,
    plan: Option<&Plan>,
    opts: &GifOptions,
) -> Result<(Vec<u8>, GifSummary), RenderError> {
    encode(rec, plan, opts, Path::new("(memory)"))
}

/// Check the options against the recording: `every` at least 1, the width in range, a
/// recording with at least its start.
fn check(rec: &Recording, opts: &GifOptions) -> Result<(), RenderError> {
    let bad = |name: &str, value: String, problem: &str| RenderError::BadOption {
        name: name.into(),
        value,
        problem: problem.into(),
    };
    if opts.every == Some(0) {
        return Err(bad(
            "every",
            "0".into(),
            "a frame every N steps needs N >= 1",
        ));
    }
    if !(16..=4096).contains(&opts.width_px) {
        return Err(bad(
            "width_px",
            opts.width_px.to_string(),
            "must be in 16..=4096",
        ));
    }
    if rec.steps.is_empty() {
        return Err(bad(
            "recording",
            "no steps".into(),
            "an animation needs at least the start of a run",
        ));
    }
    Ok(())
}

fn encode(
    rec: &Recording,
    plan: Option<&Plan>,
    opts: &GifOptions,
    path: &Path,
) -> Result<(Vec<u8>, GifSummary), RenderError> {
    check(rec, opts)?;
    let n = rec.n_steps();
    let every = opts.every.unwrap_or_else(|| auto_every(n));
    let steps = frame_steps(n, every);
    let trail = rec.box_trail();
    let (w, h) = frame_scene(rec, plan, &trail, 0).raster_size(opts.width_px);
    let fail = |e: gif::EncodingError| RenderError::Encode {
        path: path.to_path_buf(),
        message: format!("gif: {e}"),
    };
    let palette = Palette::new();
    let mut out = Vec::new();
    let mut enc = gif::Encoder::new(&mut out, w as u16, h as u16, &palette.rgb).map_err(fail)?;
    enc.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
    let mut lut = vec![u16::MAX; 1 << 18];
    let mut prev: Option<Vec<u8>> = None;
    for (j, &s) in steps.iter().enumerate() {
        let mut img = frame_scene(rec, plan, &trail, s).to_rgb(opts.width_px);
        let last = j + 1 == steps.len();
        let bar = match (last, rec.success) {
            (true, Some(true)) => SUCCESS_RGB,
            (true, Some(false)) => FAILURE_RGB,
            _ => CURRENT_GOAL_RGB,
        };
        draw_progress(&mut img, s as f32 / n.max(1) as f32, bar);
        let idx = palette.indices(&img.data, &mut lut);
        let delay = if last { opts.hold_cs } else { opts.delay_cs };
        enc.write_frame(&delta_frame(prev.as_deref(), &idx, (w, h), delay))
            .map_err(fail)?;
        prev = Some(idx);
    }
    enc.into_inner().map_err(fail)?;
    let summary = GifSummary {
        frames: steps.len(),
        every,
        width: w,
        height: h,
        bytes: out.len(),
    };
    Ok((out, summary))
}

/// The scene at entry `s` of the recording: the plan in force then, the trail up to it.
fn frame_scene<'a>(
    rec: &'a Recording,
    plan: Option<&'a Plan>,
    trail: &'a [Vec2],
    s: usize,
) -> Scene<'a> {
    let st = &rec.steps[s];
    let plan = match st.plan_index {
        0 => plan,
        i => rec.replans.get(i - 1).or(plan),
    };
    let state = LiveState {
        robot: st.robot,
        box_pose: st.box_pose,
        goal: Some(st.goal),
        lidar_endpoints: rec.lidar_at(s),
        box_trail: &trail[..=s],
    };
    let mut scene = Scene::new(&rec.map)
        .with_bodies(rec.bodies)
        .with_state(state);
    if let Some((min, max)) = rec.view {
        scene = scene.with_view(min, max);
    }
    match plan {
        Some(p) => scene.with_plan(p),
        None => scene,
    }
}

/// A bar along the bottom edge, `fraction` of the width long, in `rgb`.
fn draw_progress(img: &mut RgbImage, fraction: f32, rgb: [u8; 3]) {
    let rows = (img.height / 100).clamp(2, 6).min(img.height);
    let filled = (fraction.clamp(0.0, 1.0) * img.width as f32).round() as usize;
    let w = img.width as usize;
    for y in (img.height - rows) as usize..img.height as usize {
        for px in img.data[y * w * 3..(y * w + filled) * 3].chunks_exact_mut(3) {
            px.copy_from_slice(&rgb);
        }
    }
}

/// The frame of palette indices `idx` (`w × h`): whole the first time, else the rectangle that
/// differs from `prev`, unchanged pixels transparent (a one-pixel frame when nothing changed).
fn delta_frame(
    prev: Option<&[u8]>,
    idx: &[u8],
    (w, h): (u32, u32),
    delay: u16,
) -> gif::Frame<'static> {
    let frame = |left: usize, top: usize, fw: usize, fh: usize, buffer: Vec<u8>| gif::Frame {
        delay,
        dispose: gif::DisposalMethod::Keep,
        transparent: prev.map(|_| TRANSPARENT),
        left: left as u16,
        top: top as u16,
        width: fw as u16,
        height: fh as u16,
        buffer: Cow::Owned(buffer),
        ..gif::Frame::default()
    };
    let (w, h) = (w as usize, h as usize);
    let Some(prev) = prev else {
        return frame(0, 0, w, h, idx.to_vec());
    };
    let (mut x0, mut x1, mut y0, mut y1) = (w, 0, h, 0);
    for y in 0..h {
        let (a, b) = (&prev[y * w..(y + 1) * w], &idx[y * w..(y + 1) * w]);
        if let Some(first) = (0..w).find(|&x| a[x] != b[x]) {
            let last = (0..w).rev().find(|&x| a[x] != b[x]).unwrap_or(first);
            (x0, x1, y0, y1) = (x0.min(first), x1.max(last), y0.min(y), y1.max(y));
        }
    }
    if x0 > x1 {
        return frame(0, 0, 1, 1, vec![TRANSPARENT]);
    }
    let mut buffer = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
    for y in y0..=y1 {
        let row = y * w;
        buffer.extend((x0..=x1).map(|x| {
            let i = idx[row + x];
            if i == prev[row + x] {
                TRANSPARENT
            } else {
                i
            }
        }));
    }
    frame(x0, y0, x1 - x0 + 1, y1 - y0 + 1, buffer)
}

/// The fixed palette: the renderer's colours, their blends over the free space and over the
/// walls, index [`TRANSPARENT`] kept free.
struct Palette {
    /// 256 colours, `[r, g, b]` each.
    rgb: Vec<u8>,
    /// The colours in use (all but the transparent index).
    colours: Vec<[u8; 3]>,
}

impl Palette {
    fn new() -> Palette {
        let mut bases = vec![
            FREE_RGB,
            WALL_RGB,
            OUTLINE_RGB,
            BOX_RGB,
            ROBOT_RGB,
            SUCCESS_RGB,
            FAILURE_RGB,
            SUBGOAL_RGB,
            GOAL_RGB,
            MIDPOINT_RGB,
            BEAM_RGB,
            TRAIL_RGB,
            CURRENT_GOAL_RGB,
            PASSAGE_RGB,
            TIGHT_RGB,
        ];
        bases.extend(SQUARE_PALETTE);
        let mut colours = bases.clone();
        let mut add = |c: [u8; 3]| {
            if !colours.contains(&c) {
                colours.push(c);
            }
        };
        // The sub-task spaces' fills (10% over the free space) and where two or three overlap.
        let tints: Vec<[u8; 3]> = SQUARE_PALETTE
            .iter()
            .map(|c| mix(*c, FREE_RGB, 0.1))
            .collect();
        for (i, t) in tints.iter().enumerate() {
            add(*t);
            for (j, c) in SQUARE_PALETTE.iter().enumerate().skip(i + 1) {
                let two = mix(*c, *t, 0.1);
                add(two);
                for c3 in SQUARE_PALETTE.iter().skip(j + 1) {
                    add(mix(*c3, two, 0.1));
                }
            }
        }
        // Anti-aliased edges and translucent strokes over the free space and over the walls.
        for (under, levels) in [
            (FREE_RGB, &[0.1f32, 0.2, 0.35, 0.5, 0.7, 0.85][..]),
            (WALL_RGB, &[0.25, 0.5, 0.75][..]),
        ] {
            for t in levels {
                for b in &bases {
                    add(mix(*b, under, *t));
                }
            }
        }
        colours.truncate(TRANSPARENT as usize);
        let mut rgb = vec![0u8; 256 * 3];
        for (slot, c) in rgb.chunks_exact_mut(3).zip(&colours) {
            slot.copy_from_slice(c);
        }
        Palette { rgb, colours }
    }

    /// The palette index of each pixel of `rgb` (3 bytes a pixel), through `lut`: the nearest
    /// colour of each cell of 4 × 4 × 4 values (2¹⁸ cells), found on first use.
    fn indices(&self, rgb: &[u8], lut: &mut [u16]) -> Vec<u8> {
        rgb.chunks_exact(3)
            .map(|p| {
                let cell =
                    (p[0] as usize >> 2) << 12 | (p[1] as usize >> 2) << 6 | (p[2] as usize >> 2);
                if lut[cell] == u16::MAX {
                    let centre = [p[0], p[1], p[2]].map(|v| (v & !3) | 2);
                    lut[cell] = self.nearest(centre) as u16;
                }
                lut[cell] as u8
            })
            .collect()
    }

    /// The index of the colour nearest `c` (squared distance weighted 2, 4, 3 for r, g, b).
    fn nearest(&self, c: [u8; 3]) -> usize {
        let d = |p: &[u8; 3]| {
            let e = |i: usize| (p[i] as i32 - c[i] as i32).pow(2);
            2 * e(0) + 4 * e(1) + 3 * e(2)
        };
        (0..self.colours.len())
            .min_by_key(|&i| d(&self.colours[i]))
            .unwrap_or(0)
    }
}

/// `over` at opacity `t` over `under`, rounded.
fn mix(over: [u8; 3], under: [u8; 3], t: f32) -> [u8; 3] {
    let m = |i: usize| (under[i] as f32 + (over[i] as f32 - under[i] as f32) * t).round() as u8;
    [m(0), m(1), m(2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_steps_take_every_nth_step_and_the_last() {
        assert_eq!(frame_steps(10, 5), vec![0, 5, 10]);
        assert_eq!(frame_steps(11, 5), vec![0, 5, 10, 11]);
        assert_eq!(frame_steps(0, 5), vec![0]);
        assert_eq!(frame_steps(3, 1), vec![0, 1, 2, 3]);
        for (n, e) in [(1234usize, 7u32), (240, 1), (241, 240), (5, 100)] {
            let expected = (n as u64).div_ceil(e as u64) as usize + 1;
            assert_eq!(frame_steps(n, e).len(), expected, "{n} steps, every {e}");
        }
    }

    #[test]
    fn auto_every_keeps_runs_to_at_most_241_frames() {
        for n in [0usize, 1, 239, 240, 241, 5000, 123_457] {
            let frames = frame_steps(n, auto_every(n)).len() as u64;
            assert!(frames <= AUTO_FRAMES + 1, "{n} steps: {frames} frames");
        }
        assert_eq!(auto_every(100), 1);
    }

    #[test]
    fn the_palette_holds_the_renderers_colours_exactly() {
        let p = Palette::new();
        assert!(
            p.colours.len() < TRANSPARENT as usize,
            "{} colours, none cut off",
            p.colours.len()
        );
        let mut lut = vec![u16::MAX; 1 << 18];
        for c in [
            FREE_RGB,
            WALL_RGB,
            ROBOT_RGB,
            BOX_RGB,
            BEAM_RGB,
            CURRENT_GOAL_RGB,
        ] {
            let i = p.indices(&c, &mut lut)[0] as usize;
            assert_eq!(&p.rgb[i * 3..i * 3 + 3], &c, "colour {c:?}");
        }
    }
}
