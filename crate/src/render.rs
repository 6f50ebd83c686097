//! Drawing a UV layout as an image (tiny-skia): islands filled, seams, flipped triangles in red, and an
//! optional distortion heat map or checker.
//!
//! [`render_layout`] returns a [`Pixmap`] (tiny-skia's, premultiplied RGBA), [`render_png`] the PNG bytes (8-bit
//! RGBA); [`encode_png`] and [`straight_rgba`] turn a drawn pixmap into either.
//! The view covers `[0,1]²` (v up, so the image's top is v = 1), widened to the layout's bounds if islands lie
//! outside. Colours: each island (faces sharing a UV vertex) gets its own pastel colour; a triangle whose
//! orientation disagrees with its island's majority is red; seams (UV edges used by one face) are dark lines.
//! With [`Heat`] the fill is the per-face distortion instead: white at 1 to red at [`RenderOptions::heat_max`]
//! and above, with a legend bar along the bottom edge.
//!
//! `dreamuv render in.glb -o layout.png --heat conformal` draws a file's own UVs.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use tiny_skia::{
    Color, FillRule, Paint, PathBuilder, PremultipliedColorU8, Rect, Stroke, Transform,
};

pub use tiny_skia::Pixmap;

use crate::charts::{components, Connectivity};
use crate::mesh::signed_area_2d;
use crate::{metrics, Error, Result};

/// Which distortion the heat map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Heat {
    /// Conformal distortion s1/s2.
    Conformal,
    /// Isometric distortion max(s1, 1/s2) after area normalisation.
    Isometric,
}

/// How a layout is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RenderOptions {
    /// Image width and height in pixels. Default 1024. Valid: 16..=8192.
    pub size: u32,
    /// Fill faces by distortion instead of island colour. Default none.
    pub heat: Option<Heat>,
    /// Distortion drawn fully red. Default 3. Valid: > 1.
    pub heat_max: f64,
    /// Draw an 8x8 checker of the unit square under the islands. Default false.
    pub checker: bool,
    /// Draw seams (boundary edges). Default true.
    pub seams: bool,
    /// Island (faces sharing a UV vertex, in order of first face) to highlight; others are dimmed. Default none.
    pub highlight: Option<usize>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            size: 1024,
            heat: None,
            heat_max: 3.0,
            checker: false,
            seams: true,
            highlight: None,
        }
    }
}

fn island_color(i: usize) -> Color {
    // a golden-ratio walk over pastel hues from orange to magenta: red means a flipped triangle
    let h = (0.12 + 0.76 * (i as f32 * 0.618_034).fract()) * 6.0;
    let (s, v) = (0.45, 0.92);
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    Color::from_rgba(r + m, g + m, b + m, 1.0).unwrap_or(Color::WHITE)
}

/// White at distortion 1, yellow half way, red at `max` (on a log scale).
fn heat_color(v: f64, max: f64) -> Color {
    if !v.is_finite() {
        return Color::from_rgba8(120, 120, 120, 255);
    }
    let t = (v.max(1.0).ln() / max.max(1.0001).ln()).clamp(0.0, 1.0) as f32;
    let (g, b) = if t < 0.5 {
        (1.0, 1.0 - 2.0 * t)
    } else {
        (1.0 - (t - 0.5) * 2.0, 0.0)
    };
    Color::from_rgba(1.0, g, b, 1.0).unwrap_or(Color::WHITE)
}

/// Draw `uv`/`uv_faces` (with the 3D `positions`/`faces` for the heat map) into a new pixmap.
pub fn render_layout(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    uv: &[Vec2],
    uv_faces: &[[u32; 3]],
    opts: &RenderOptions,
) -> Result<Pixmap> {
    if !(16..=8192).contains(&opts.size) {
        return Err(Error::InvalidOption {
            name: "size",
            reason: format!("{} is outside 16..=8192", opts.size),
        });
    }
    if uv_faces.iter().flatten().any(|&i| i as usize >= uv.len()) {
        return Err(Error::InvalidOption {
            name: "uv_faces",
            reason: "a UV face indexes past the UV vertices".into(),
        });
    }
    let size = opts.size as f32;
    let mut pm = Pixmap::new(opts.size, opts.size)
        .ok_or_else(|| Error::Internal("pixmap allocation".into()))?;
    pm.fill(Color::from_rgba8(250, 250, 250, 255));
    // view: [0,1]^2 widened to the finite bounds of the used UVs
    let (mut lo, mut hi) = (Vec2::ZERO, Vec2::ONE);
    for p in uv_faces
        .iter()
        .flatten()
        .map(|&i| uv[i as usize])
        .filter(|p| p.is_finite())
    {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let margin = 4.0;
    let scale = (size - 2.0 * margin) / (hi - lo).max_element().max(1e-12);
    let to_px = |p: Vec2| {
        (
            (p.x - lo.x) * scale + margin,
            size - margin - (p.y - lo.y) * scale,
        )
    };

    if opts.checker {
        let cell = scale / 8.0;
        let mut paint = Paint::default();
        paint.set_color_rgba8(225, 225, 232, 255);
        for i in 0..8 {
            for j in 0..8 {
                if (i + j) % 2 == 0 {
                    let (x, y) = to_px(Vec2::new(i as f32 / 8.0, (j + 1) as f32 / 8.0));
                    if let Some(r) = Rect::from_xywh(x, y, cell, cell) {
                        pm.fill_rect(r, &paint, Transform::identity(), None);
                    }
                }
            }
        }
    }
    // unit square outline
    let frame = {
        let (x0, y0) = to_px(Vec2::new(0.0, 1.0));
        Rect::from_xywh(x0, y0, scale, scale).map(PathBuilder::from_rect)
    };
    if let Some(frame) = &frame {
        let mut paint = Paint::default();
        paint.set_color_rgba8(160, 160, 170, 255);
        pm.stroke_path(
            frame,
            &paint,
            &Stroke {
                width: 1.0,
                ..Default::default()
            },
            Transform::identity(),
            None,
        );
    }

    let island = components(uv_faces, Connectivity::Vertex);
    let n_islands = island.iter().map(|&i| i as usize + 1).max().unwrap_or(0);
    let mut orient = vec![0.0f64; n_islands];
    let areas: Vec<f64> = uv_faces.iter().map(|t| signed_area_2d(uv, t)).collect();
    for (f, &a) in areas.iter().enumerate() {
        if a.is_finite() {
            orient[island[f] as usize] += a;
        }
    }
    let distortion = match opts.heat {
        Some(_) if faces.len() == uv_faces.len() => {
            Some(metrics::face_distortion(positions, faces, uv, uv_faces))
        }
        Some(_) => {
            return Err(Error::InvalidOption {
                name: "heat",
                reason: "3D faces and UV faces differ in count".into(),
            })
        }
        None => None,
    };
    // the faces island by island (in face order within one; islands in the order of their first face), and
    // consecutive faces of one colour and one winding filled as one path: one fill per island rather than one
    // per run of a file's face order, and no seam of double-blended edge pixels between neighbouring
    // triangles; the winding is part of the key so that two overlapping faces of opposite winding never
    // cancel out
    // the fills are anti-aliased only when no seams are drawn: a seam's anti-aliased stroke covers every
    // island's outline, and a fill without coverage per pixel takes a fifth to a third of the time (the
    // fills are most of the drawing, and the page draws a layout before it shows one)
    let mut paint = Paint {
        anti_alias: !opts.seams,
        ..Default::default()
    };
    let mut batch: Option<(Color, bool)> = None;
    let mut pb = PathBuilder::new();
    let mut fill = |pb: PathBuilder, color: Color| {
        if let Some(path) = pb.finish() {
            paint.set_color(color);
            pm.fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    };
    let mut order: Vec<u32> = (0..uv_faces.len() as u32).collect();
    order.sort_by_key(|&f| island[f as usize]);
    for f in order.into_iter().map(|f| f as usize) {
        let t = &uv_faces[f];
        let pts = t.map(|i| uv[i as usize]);
        if pts.iter().any(|p| !p.is_finite()) {
            continue;
        }
        let isl = island[f] as usize;
        let flipped = areas[f] != 0.0 && (areas[f] > 0.0) != (orient[isl] > 0.0);
        let mut color = if flipped {
            Color::from_rgba8(230, 30, 30, 255)
        } else if let (Some(d), Some(h)) = (&distortion, opts.heat) {
            heat_color(
                d[f][if h == Heat::Conformal { 0 } else { 1 }],
                opts.heat_max,
            )
        } else {
            island_color(isl)
        };
        if opts.highlight.is_some_and(|h| h != isl) {
            color.set_alpha(0.25);
        }
        let key = (color, areas[f] > 0.0);
        if let Some((c, _)) = batch.filter(|&b| b != key) {
            fill(std::mem::replace(&mut pb, PathBuilder::new()), c);
        }
        batch = Some(key);
        let [a, b, c] = pts.map(to_px);
        pb.move_to(a.0, a.1);
        pb.line_to(b.0, b.1);
        pb.line_to(c.0, c.1);
        pb.close();
    }
    if let Some((c, _)) = batch {
        fill(pb, c);
    }
    if opts.seams {
        let mut count = std::collections::HashMap::<(u32, u32), u32>::new();
        for t in uv_faces {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let mut pb = PathBuilder::new();
        let mut edges: Vec<_> = count
            .into_iter()
            .filter(|&(_, c)| c == 1)
            .map(|(e, _)| e)
            .collect();
        crate::sort::sort(&mut edges);
        for (a, b) in edges {
            let (pa, pb2) = (uv[a as usize], uv[b as usize]);
            if pa.is_finite() && pb2.is_finite() {
                let (p, q) = (to_px(pa), to_px(pb2));
                pb.move_to(p.0, p.1);
                pb.line_to(q.0, q.1);
            }
        }
        if let Some(path) = pb.finish() {
            let mut paint = Paint {
                anti_alias: true,
                ..Default::default()
            };
            paint.set_color_rgba8(40, 40, 60, 255);
            pm.stroke_path(
                &path,
                &paint,
                &Stroke {
                    width: (size / 1024.0).max(1.0),
                    ..Default::default()
                },
                Transform::identity(),
                None,
            );
        }
    }
    if opts.heat.is_some() {
        // legend: distortion 1 .. heat_max along the bottom edge
        let (w, h) = (size * 0.4, (size * 0.02).max(4.0));
        for i in 0..64 {
            let v = (opts.heat_max.max(1.0001).ln() * i as f64 / 63.0).exp();
            let mut p = Paint::default();
            p.set_color(heat_color(v, opts.heat_max));
            if let Some(r) = Rect::from_xywh(
                margin + w * i as f32 / 64.0,
                size - margin - h,
                w / 64.0 + 0.5,
                h,
            ) {
                pm.fill_rect(r, &p, Transform::identity(), None);
            }
        }
    }
    Ok(pm)
}

/// [`render_layout`] encoded as PNG.
pub fn render_png(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    uv: &[Vec2],
    uv_faces: &[[u32; 3]],
    opts: &RenderOptions,
) -> Result<Vec<u8>> {
    Ok(encode_png(&render_layout(
        positions, faces, uv, uv_faces, opts,
    )?))
}

/// A pixmap as an 8-bit RGBA PNG, colours demultiplied, as tiny-skia's own encoder writes it but without the
/// `png` crate and its inflaters in the engine. Each row takes the filter whose output has the smallest sum
/// of absolute values (PNG's adaptive heuristic), and the filtered rows are deflated by `miniz_oxide` at
/// level 2: on layout images within 5-7% of level 6's size, the deflate in about half its time.
///
/// The work goes row by row and the deflate chunk by chunk, each through a function of its own: a browser
/// runs the first image with its baseline compiler and switches to optimised code only at a function's next
/// call, so one loop over the whole image would run slow to its end.
pub fn encode_png(pm: &Pixmap) -> Vec<u8> {
    const BPP: usize = 4;
    let (w, h) = (pm.width() as usize, pm.height() as usize);
    let stride = BPP * w;
    let mut rgba = vec![0u8; stride * h];
    let zero = vec![0u8; stride];
    let mut raw = Vec::with_capacity(h * (stride + 1));
    let mut trial = vec![0u8; stride];
    let mut best = vec![0u8; stride];
    for y in 0..h {
        let (above, rest) = rgba.split_at_mut(y * stride);
        let up = if y > 0 {
            &above[(y - 1) * stride..]
        } else {
            &zero[..]
        };
        let pixels = &pm.pixels()[y * w..(y + 1) * w];
        raw.push(filter_row(
            pixels,
            &mut rest[..stride],
            up,
            &mut trial,
            &mut best,
        ));
        raw.extend_from_slice(&best);
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::with_capacity(13);
    ihdr.extend((w as u32).to_be_bytes());
    ihdr.extend((h as u32).to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]); // 8 bits, RGBA, deflate, adaptive filtering, no interlace
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(&mut png, b"IDAT", &deflate_zlib(&raw, 2));
    chunk(&mut png, b"IEND", &[]);
    png
}

/// A pixmap's pixels as straight (not premultiplied) RGBA bytes, row after row: the pixmap's own bytes when
/// every pixel is opaque (as every layout is: it is drawn on an opaque background), where premultiplied and
/// straight are the same.
pub fn straight_rgba(pm: &Pixmap) -> std::borrow::Cow<'_, [u8]> {
    if pm.pixels().iter().all(|px| px.alpha() == u8::MAX) {
        return std::borrow::Cow::Borrowed(pm.data());
    }
    let mut out = vec![0u8; pm.data().len()];
    demultiply(pm.pixels(), &mut out);
    std::borrow::Cow::Owned(out)
}

/// Premultiplied `pixels` as straight RGBA bytes in `out` (4 per pixel).
fn demultiply(pixels: &[PremultipliedColorU8], out: &mut [u8]) {
    for (px, out) in pixels.iter().zip(out.chunks_exact_mut(4)) {
        let c = px.demultiply();
        out.copy_from_slice(&[c.red(), c.green(), c.blue(), c.alpha()]);
    }
}

/// One row of premultiplied `pixels` as straight RGBA bytes in `row`, then PNG's filter for it (`up` is the
/// row above, zeros for the first): the filter type whose output has the smallest sum of absolute values,
/// that output in `best` (`trial` is scratch).
#[inline(never)]
fn filter_row(
    pixels: &[PremultipliedColorU8],
    row: &mut [u8],
    up: &[u8],
    trial: &mut Vec<u8>,
    best: &mut Vec<u8>,
) -> u8 {
    const BPP: usize = 4;
    demultiply(pixels, row);
    let row = &*row;
    let stride = row.len();
    let mut best_kind = 0u8;
    let mut best_sum = u64::MAX;
    for kind in 0..5u8 {
        let left = |i: usize| if i >= BPP { row[i - BPP] } else { 0 };
        let corner = |i: usize| if i >= BPP { up[i - BPP] } else { 0 };
        match kind {
            0 => trial.copy_from_slice(row),
            1 => (0..stride).for_each(|i| trial[i] = row[i].wrapping_sub(left(i))),
            2 => (0..stride).for_each(|i| trial[i] = row[i].wrapping_sub(up[i])),
            3 => (0..stride).for_each(|i| {
                trial[i] = row[i].wrapping_sub(((left(i) as u16 + up[i] as u16) / 2) as u8)
            }),
            _ => (0..stride).for_each(|i| {
                let (a, b, c) = (left(i), up[i], corner(i));
                let p = a as i16 + b as i16 - c as i16;
                let (pa, pb, pc) = (
                    (p - a as i16).abs(),
                    (p - b as i16).abs(),
                    (p - c as i16).abs(),
                );
                let pred = if pa <= pb && pa <= pc {
                    a
                } else if pb <= pc {
                    b
                } else {
                    c
                };
                trial[i] = row[i].wrapping_sub(pred);
            }),
        }
        let sum: u64 = trial.iter().map(|&v| (v as i8).unsigned_abs() as u64).sum();
        if sum < best_sum {
            best_sum = sum;
            best_kind = kind;
            std::mem::swap(best, trial);
        }
    }
    best_kind
}

/// Input bytes per call of the deflate (see [`encode_png`]).
const DEFLATE_CHUNK: usize = 1 << 16;

/// `input` as a zlib stream at `level`: the bytes `miniz_oxide::deflate::compress_to_vec_zlib` writes, the
/// input given to the compressor [`DEFLATE_CHUNK`] bytes at a time.
fn deflate_zlib(input: &[u8], level: u8) -> Vec<u8> {
    use miniz_oxide::deflate::core::{
        compress, create_comp_flags_from_zip_params, CompressorOxide, TDEFLFlush, TDEFLStatus,
    };
    let mut compressor =
        CompressorOxide::new(create_comp_flags_from_zip_params(level.into(), 1, 0));
    let mut out = Vec::with_capacity(input.len() / 8);
    let mut buf = vec![0u8; DEFLATE_CHUNK];
    let mut rest = input;
    loop {
        let take = rest.len().min(DEFLATE_CHUNK);
        let flush = if take == rest.len() {
            TDEFLFlush::Finish
        } else {
            TDEFLFlush::None
        };
        let (status, used, wrote) = compress(&mut compressor, &rest[..take], &mut buf, flush);
        out.extend_from_slice(&buf[..wrote]);
        rest = &rest[used..];
        // Okay: more to give or to take out; Done: the stream is finished (the other statuses are for
        // bad parameters and output callbacks, which this call has not)
        if status != TDEFLStatus::Okay {
            break;
        }
    }
    out
}

/// Append one PNG chunk: length, type, data, CRC-32 of type and data.
fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend(kind);
    out.extend(data);
    let mut table = [0u32; 256];
    for (i, t) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *t = c;
    }
    let crc = !out[start..].iter().fold(!0u32, |c, &b| {
        table[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8)
    });
    out.extend(crc.to_be_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_png_encoder_writes_what_a_decoder_reads_back() {
        // every filter gets used: noise, flat runs, gradients, transparent pixels
        let (w, h) = (37u32, 23u32);
        let mut pm = Pixmap::new(w, h).unwrap();
        let mut rng = crate::learned::Rng::new(1);
        for (i, px) in pm.pixels_mut().iter_mut().enumerate() {
            let (x, y) = (i as u32 % w, i as u32 / w);
            let v = (rng.next_u64() & 0xFF) as u8;
            let rgba = match y % 4 {
                0 => [v, v / 2, 255 - v, 255],
                1 => [(x * 7) as u8, (y * 11) as u8, 90, 255],
                2 => [30, 60, 90, 255],
                _ => [0, 0, 0, if x % 3 == 0 { 0 } else { 255 }],
            };
            *px = tiny_skia::ColorU8::from_rgba(rgba[0], rgba[1], rgba[2], rgba[3]).premultiply();
        }
        let back = Pixmap::decode_png(&encode_png(&pm)).unwrap();
        assert_eq!((back.width(), back.height()), (w, h));
        assert_eq!(back.data(), pm.data());
    }

    #[test]
    fn straight_rgba_is_the_pixels_demultiplied_and_an_opaque_pixmap_as_it_is() {
        let mut pm = Pixmap::new(4, 2).unwrap();
        pm.fill(Color::from_rgba8(200, 100, 50, 255));
        assert!(matches!(straight_rgba(&pm), std::borrow::Cow::Borrowed(_)));
        assert_eq!(&straight_rgba(&pm)[..4], &[200, 100, 50, 255]);
        // one translucent pixel: every pixel demultiplied
        pm.pixels_mut()[5] = tiny_skia::ColorU8::from_rgba(200, 100, 50, 128).premultiply();
        let out = straight_rgba(&pm);
        assert!(matches!(out, std::borrow::Cow::Owned(_)));
        assert_eq!(&out[..4], &[200, 100, 50, 255]);
        let px = &out[20..24];
        assert_eq!(px[3], 128);
        for (got, want) in px[..3].iter().zip([200u8, 100, 50]) {
            assert!(got.abs_diff(want) <= 2, "{px:?}");
        }
    }

    fn pixel(pm: &Pixmap, x: u32, y: u32) -> [u8; 4] {
        let p = pm.pixel(x, y).unwrap();
        [p.red(), p.green(), p.blue(), p.alpha()]
    }

    #[test]
    fn the_deflate_in_chunks_writes_the_bytes_of_the_deflate_in_one_call() {
        // an image-like input of several chunks: flat runs, a gradient, noise, and a short tail
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 56) as u8
        };
        let mut input = vec![0u8; 3 * super::DEFLATE_CHUNK + 1234];
        for (i, b) in input.iter_mut().enumerate() {
            *b = match (i / 5000) % 3 {
                0 => 7,
                1 => (i % 251) as u8,
                _ => noise(),
            };
        }
        for level in [1, 2, 6] {
            let one = miniz_oxide::deflate::compress_to_vec_zlib(&input, level);
            assert_eq!(super::deflate_zlib(&input, level), one, "level {level}");
        }
        let empty = miniz_oxide::deflate::compress_to_vec_zlib(&[], 2);
        assert_eq!(super::deflate_zlib(&[], 2), empty);
    }

    #[test]
    fn flipped_triangle_is_red_and_island_is_not() {
        // island 1: a quad in the lower-left quarter; island 2: a big ccw triangle with one cw triangle inside.
        let uv = vec![
            Vec2::new(0.05, 0.05),
            Vec2::new(0.45, 0.05),
            Vec2::new(0.45, 0.45),
            Vec2::new(0.05, 0.45),
            Vec2::new(0.55, 0.55),
            Vec2::new(0.95, 0.55),
            Vec2::new(0.95, 0.95),
            Vec2::new(0.55, 0.95),
        ];
        let faces = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [4, 7, 6]];
        let pos: Vec<Vec3> = uv.iter().map(|p| p.extend(0.0)).collect();
        let pm = render_layout(
            &pos,
            &faces,
            &uv,
            &faces,
            &RenderOptions {
                size: 200,
                ..Default::default()
            },
        )
        .unwrap();
        // centre of island 1 (uv 0.25,0.25) -> pixel ~ (50, 150)
        let a = pixel(&pm, 50, 150);
        assert!(
            !(a[0] > 200 && a[1] < 60),
            "island 1 must not be red: {a:?}"
        );
        assert!(a != [250, 250, 250, 255], "island 1 must be filled");
        // the second triangle of the upper island (uv ~ 0.65, 0.85) is covered by the flipped one drawn last
        let b = pixel(&pm, 130, 40);
        assert!(
            b[0] > 200 && b[1] < 60 && b[2] < 60,
            "flipped face must be red: {b:?}"
        );
        // background stays background
        assert_eq!(pixel(&pm, 190, 190), [250, 250, 250, 255]);
        let png = render_png(
            &pos,
            &faces,
            &uv,
            &faces,
            &RenderOptions {
                size: 64,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn bad_options_and_indices_are_errors() {
        let uv = vec![Vec2::ZERO, Vec2::X, Vec2::Y];
        let pos = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(render_layout(
            &pos,
            &[[0, 1, 2]],
            &uv,
            &[[0, 1, 2]],
            &RenderOptions {
                size: 4,
                ..Default::default()
            }
        )
        .is_err());
        assert!(render_layout(
            &pos,
            &[[0, 1, 2]],
            &uv,
            &[[0, 1, 9]],
            &RenderOptions::default()
        )
        .is_err());
        let nan = vec![Vec2::NAN, Vec2::X, Vec2::Y];
        assert!(render_layout(
            &pos,
            &[[0, 1, 2]],
            &nan,
            &[[0, 1, 2]],
            &RenderOptions::default()
        )
        .is_ok());
    }
}
