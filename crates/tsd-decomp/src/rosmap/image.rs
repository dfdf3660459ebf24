//! Readers for the images of ROS occupancy grids: PGM (P5 binary, P2 ascii; 8- or 16-bit) by
//! hand, PNG through the `png` crate (gray, gray + alpha, RGB, RGBA, palette; colour is reduced
//! to luminance, Rec. 601 weights, as GraphicsMagick's grayscale conversion in nav2's
//! map_server does).

use std::io::BufReader;
use std::path::Path;

use crate::{DecompError, Result};

/// The largest image accepted, in pixels (a guard against absurd headers, 16 k × 16 k).
pub(crate) const MAX_PIXELS: usize = 1 << 28;

/// A gray image, row 0 at the top, as stored in the file.
#[derive(Clone, Debug)]
pub(crate) struct GrayImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The value of white (255 for 8-bit images, up to 65535).
    pub maxval: u16,
    /// Row-major samples in `0..=maxval`, row 0 at the top.
    pub samples: Vec<u16>,
    /// Alpha per pixel (0..=255), when the image has an alpha channel.
    pub alpha: Option<Vec<u8>>,
}

fn err(path: &Path, problem: impl Into<String>) -> DecompError {
    DecompError::RosMap {
        file: path.display().to_string(),
        field: "image".to_string(),
        problem: problem.into(),
    }
}

/// Read a PGM or PNG image, chosen by its magic bytes (not its extension).
pub(crate) fn read_image(path: &Path) -> Result<GrayImage> {
    let bytes = crate::fsio::read_regular(path).map_err(|source| DecompError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.starts_with(b"\x89PNG") {
        read_png(path, &bytes)
    } else if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        parse_pgm(&bytes).map_err(|p| err(path, p))
    } else {
        Err(err(
            path,
            "unsupported image format: expected a PGM (P5 or P2) or a PNG file",
        ))
    }
}

fn check_size(width: usize, height: usize) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("the image is empty ({width} x {height} pixels)"));
    }
    match width.checked_mul(height) {
        Some(n) if n <= MAX_PIXELS => Ok(()),
        _ => Err(format!(
            "the image is too large ({width} x {height} pixels, at most {MAX_PIXELS})"
        )),
    }
}

/// Parse a PGM (P5 or P2) from memory.
pub(crate) fn parse_pgm(bytes: &[u8]) -> Result<GrayImage, String> {
    let binary = match bytes.get(..2) {
        Some(b"P5") => true,
        Some(b"P2") => false,
        _ => return Err("not a PGM file (magic P5 or P2 expected)".into()),
    };
    let mut pos = 2;
    let mut header = [0usize; 3];
    for (k, name) in ["width", "height", "maxval"].iter().enumerate() {
        header[k] = next_number(bytes, &mut pos)
            .ok_or_else(|| format!("PGM header: missing or malformed {name}"))?;
    }
    let [width, height, maxval] = header;
    check_size(width, height)?;
    if maxval == 0 || maxval > 65535 {
        return Err(format!("PGM header: maxval {maxval} is not in 1..=65535"));
    }
    let n = width * height;
    let mut samples = Vec::with_capacity(n);
    if binary {
        // Exactly one whitespace byte separates the header from the raster.
        match bytes.get(pos) {
            Some(b) if b.is_ascii_whitespace() => pos += 1,
            _ => return Err("PGM header: no whitespace after maxval".into()),
        }
        let bps = if maxval < 256 { 1 } else { 2 };
        let raster = &bytes[pos..];
        if raster.len() < n * bps {
            return Err(format!(
                "the PGM raster is truncated: {} bytes for {width} x {height} pixels, {} expected",
                raster.len(),
                n * bps
            ));
        }
        if bps == 1 {
            samples.extend(raster[..n].iter().map(|&b| u16::from(b)));
        } else {
            samples.extend(
                raster[..2 * n]
                    .chunks_exact(2)
                    .map(|c| u16::from_be_bytes([c[0], c[1]])),
            );
        }
    } else {
        for i in 0..n {
            let v = next_number(bytes, &mut pos).ok_or_else(|| {
                format!("the P2 raster is truncated or malformed at pixel {i} of {n}")
            })?;
            if v > maxval {
                return Err(format!("pixel {i} has value {v} above maxval {maxval}"));
            }
            samples.push(v as u16);
        }
    }
    if let Some(i) = samples.iter().position(|&v| usize::from(v) > maxval) {
        return Err(format!(
            "pixel {i} has value {} above maxval {maxval}",
            samples[i]
        ));
    }
    Ok(GrayImage {
        width,
        height,
        maxval: maxval as u16,
        samples,
        alpha: None,
    })
}

/// The next decimal number of a PGM header or P2 raster, skipping whitespace and `#` comments.
fn next_number(bytes: &[u8], pos: &mut usize) -> Option<usize> {
    loop {
        match bytes.get(*pos)? {
            b'#' => {
                while *bytes.get(*pos)? != b'\n' {
                    *pos += 1;
                }
            }
            b if b.is_ascii_whitespace() => *pos += 1,
            _ => break,
        }
    }
    let start = *pos;
    let mut value: usize = 0;
    while let Some(b) = bytes.get(*pos).filter(|b| b.is_ascii_digit()) {
        value = value.checked_mul(10)?.checked_add(usize::from(b - b'0'))?;
        *pos += 1;
    }
    if *pos == start {
        return None;
    }
    // A number must end at whitespace, a comment or the end of the data.
    match bytes.get(*pos) {
        None => Some(value),
        Some(b) if b.is_ascii_whitespace() || *b == b'#' => Some(value),
        Some(_) => None,
    }
}

fn read_png(path: &Path, bytes: &[u8]) -> Result<GrayImage> {
    let bad = |e: png::DecodingError| err(path, format!("cannot decode the PNG: {e}"));
    let mut decoder = png::Decoder::new(BufReader::new(std::io::Cursor::new(bytes)));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(bad)?;
    let (w, h) = reader.info().size();
    let (width, height) = (w as usize, h as usize);
    check_size(width, height).map_err(|p| err(path, p))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| err(path, "the PNG is too large"))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(bad)?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => {
            return Err(err(path, "the PNG palette was not expanded"));
        }
    };
    if info.bit_depth != png::BitDepth::Eight {
        return Err(err(
            path,
            format!("unexpected PNG bit depth {:?}", info.bit_depth),
        ));
    }
    let n = width * height;
    let mut samples = Vec::with_capacity(n);
    let has_alpha = channels == 2 || channels == 4;
    let mut alpha = Vec::with_capacity(if has_alpha { n } else { 0 });
    for row in buf.chunks(info.line_size).take(height) {
        for px in row[..width * channels].chunks_exact(channels) {
            let gray = if channels >= 3 {
                luminance(px[0], px[1], px[2])
            } else {
                px[0]
            };
            samples.push(u16::from(gray));
            if has_alpha {
                alpha.push(px[channels - 1]);
            }
        }
    }
    Ok(GrayImage {
        width,
        height,
        maxval: 255,
        samples,
        alpha: has_alpha.then_some(alpha),
    })
}

/// Rec. 601 luma of an 8-bit RGB colour, rounded.
pub(crate) fn luminance(r: u8, g: u8, b: u8) -> u8 {
    let y = 0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b);
    y.round().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_pgm_with_comment_is_parsed_top_row_first() {
        let mut data = b"P5\n# a comment\n3 2\n255\n".to_vec();
        data.extend([0, 100, 255, 1, 2, 3]);
        let img = parse_pgm(&data).expect("valid P5");
        assert_eq!((img.width, img.height, img.maxval), (3, 2, 255));
        assert_eq!(img.samples, vec![0, 100, 255, 1, 2, 3], "raster order");
    }

    #[test]
    fn sixteen_bit_pgm_is_big_endian() {
        let mut data = b"P5 2 1 65535\n".to_vec();
        data.extend([0x01, 0x02, 0xff, 0xff]);
        let img = parse_pgm(&data).expect("valid 16-bit P5");
        assert_eq!(img.samples, vec![0x0102, 0xffff]);
        assert_eq!(img.maxval, 65535);
    }

    #[test]
    fn ascii_pgm_is_parsed_and_values_above_maxval_are_refused() {
        let img = parse_pgm(b"P2\n2 2\n15\n0 15\n# c\n7 3\n").expect("valid P2");
        assert_eq!(img.samples, vec![0, 15, 7, 3]);
        let e = parse_pgm(b"P2 1 1 15 16").expect_err("16 > maxval 15");
        assert!(e.contains("above maxval"), "message was {e:?}");
    }

    #[test]
    fn truncated_pgm_is_an_error_not_a_panic() {
        let e = parse_pgm(b"P5 4 4 255\n\x00\x00").expect_err("truncated");
        assert!(e.contains("truncated"), "message was {e:?}");
        assert!(parse_pgm(b"P5 4").is_err(), "header without height");
        assert!(parse_pgm(b"P5 0 4 255\n").is_err(), "zero width");
        assert!(
            parse_pgm(b"P5 99999999 99999999 255\n").is_err(),
            "absurd size"
        );
    }

    #[test]
    fn luminance_uses_rec601_weights() {
        assert_eq!(luminance(255, 255, 255), 255);
        assert_eq!(luminance(0, 0, 0), 0);
        assert_eq!(luminance(255, 0, 0), 76);
        assert_eq!(luminance(0, 255, 0), 150);
    }
}
