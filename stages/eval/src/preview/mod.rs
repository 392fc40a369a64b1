//! Pictures of motion: stick figures of the upper body by forward
//! kinematics, front and side views, several motions side by side (natural,
//! predicted, ablations), over a timeline strip with the words and the
//! audio's loudness. Encodes an animated GIF or a PNG contact sheet; raw RGB
//! frames for other encoders (the CLI pipes them to ffmpeg for MP4). Pure:
//! no files, no processes.
//!
//! Owns [`PreviewParams`], the layout and the encoders; [`figure`] the
//! skeleton, [`draw`] the drawing.

pub mod draw;
pub mod figure;

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use figure::{Figure, View};
use gesture_core::error::InputError;
use gesture_formats::bvh::Bvh;

/// One motion to show, with its label.
pub struct Motion<'a> {
    pub name: &'a str,
    pub bvh: &'a Bvh,
}

/// A word on the timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct WordSpan {
    pub label: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// The audio's loudness on the timeline: values in 0..=1 every `step_s`.
pub struct Loudness {
    pub step_s: f64,
    pub values: Vec<f64>,
}

impl Loudness {
    /// RMS per 20 ms of mono `samples` at `rate` Hz, scaled to the loudest.
    pub fn of(samples: &[f32], rate: u32) -> Self {
        let step = (rate as usize / 50).max(1);
        let mut values: Vec<f64> = samples
            .chunks(step)
            .map(|c| (c.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / c.len() as f64).sqrt())
            .collect();
        let top = values.iter().copied().fold(0.0, f64::max);
        if top > 0.0 {
            values.iter_mut().for_each(|v| *v /= top);
        }
        Self {
            step_s: step as f64 / f64::from(rate.max(1)),
            values,
        }
    }
}

/// What a preview shows.
pub struct Scene<'a> {
    pub motions: Vec<Motion<'a>>,
    pub words: &'a [WordSpan],
    pub loudness: Option<Loudness>,
}

/// The preview's params.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PreviewParams {
    /// Frames per second of the animation (GIF delays are whole 1/100 s: 10,
    /// 20, 25 and 50 are exact).
    pub fps: f64,
    /// First time shown, s.
    pub start_s: f64,
    /// End of the time shown, s; None: the longest motion's end.
    pub end_s: Option<f64>,
    /// One view's size in pixels (each motion has two side by side).
    pub view: (u32, u32),
    /// Frames of a PNG contact sheet (evenly spaced from `start_s`).
    pub sheet_frames: usize,
}

impl Default for PreviewParams {
    fn default() -> Self {
        Self {
            fps: 10.0,
            start_s: 0.0,
            end_s: None,
            view: (180, 220),
            sheet_frames: 4,
        }
    }
}

/// Where things go in a frame, and the figures' scale.
pub struct Layout {
    /// Motions side by side.
    pub motions: usize,
    pub view: (u32, u32),
    /// Heights of the title row and the timeline strip.
    pub title: u32,
    pub strip: u32,
    /// Pixels per file unit, the same for every figure and view.
    pub scale: f64,
    /// Height (file units, from the root's mean) drawn at the views' middle:
    /// the middle of the figures' vertical extent.
    pub middle: f64,
}

impl Layout {
    pub fn size(&self) -> (u32, u32) {
        (
            self.motions as u32 * 2 * self.view.0,
            self.title + self.view.1 + self.strip,
        )
    }
}

/// The times of the animation's frames: `start_s`, then every 1/fps while
/// before the end (at most the longest motion's end).
pub fn frame_times(p: &PreviewParams, duration_s: f64) -> Vec<f64> {
    let end = p.end_s.map_or(duration_s, |e| e.min(duration_s));
    let count = ((end - p.start_s) * p.fps - 1e-9).ceil().max(0.0) as usize;
    (0..count).map(|k| p.start_s + k as f64 / p.fps).collect()
}

/// A motion's length, s.
fn duration(b: &Bvh) -> f64 {
    b.num_frames() as f64 / b.fps()
}

/// The figures of `scene` at `times`, and a layout that fits them all.
fn prepare(scene: &Scene<'_>, p: &PreviewParams, times: &[f64]) -> (Vec<Figure>, Layout) {
    let figures: Vec<Figure> = scene
        .motions
        .iter()
        .map(|m| Figure::new(m.bvh, times))
        .collect();
    let (mut h, mut v) = (1e-6f64, [f64::INFINITY, f64::NEG_INFINITY]);
    for f in &figures {
        for view in View::ALL {
            let (fh, fv) = f.extent(view);
            h = h.max(fh[0].abs()).max(fh[1].abs());
            v = [v[0].min(fv[0]), v[1].max(fv[1])];
        }
    }
    let (vw, vh) = (f64::from(p.view.0), f64::from(p.view.1));
    let span = (v[1] - v[0]).max(1e-6);
    // 7% margins around the figures, and room for the head circle and the view label.
    let scale = (0.86 * vw / (2.0 * h)).min(0.78 * vh / span);
    let layout = Layout {
        motions: scene.motions.len(),
        view: p.view,
        title: 30,
        // Room for the words and the loudness; the clock alone needs a line.
        strip: if scene.words.is_empty() && scene.loudness.is_none() {
            24
        } else {
            64
        },
        scale,
        middle: (v[0] + v[1]) / 2.0,
    };
    (figures, layout)
}

fn check(scene: &Scene<'_>, p: &PreviewParams) -> Result<f64, InputError> {
    if scene.motions.is_empty() {
        return Err(InputError::new("nothing to preview: no motion given"));
    }
    if !(p.fps.is_finite() && p.fps > 0.0 && p.fps <= 100.0) {
        return Err(InputError::at(
            "preview.fps",
            format!("must be in (0, 100], got {}", p.fps),
        ));
    }
    if p.view.0 < 64 || p.view.1 < 64 {
        return Err(InputError::at(
            "preview.view",
            "each view needs at least 64 x 64 pixels",
        ));
    }
    let longest = scene
        .motions
        .iter()
        .map(|m| duration(m.bvh))
        .fold(0.0, f64::max);
    if p.start_s < 0.0 || p.start_s >= longest {
        return Err(InputError::at(
            "preview.start_s",
            format!(
                "{} s is outside the motion (0 to {longest:.2} s)",
                p.start_s
            ),
        ));
    }
    Ok(longest)
}

/// Receives each frame's RGB bytes and its (width, height) in pixels.
pub type FrameSink<'a> = dyn FnMut(&[u8], (u32, u32)) -> Result<(), String> + 'a;

/// Every frame of the animation as RGB bytes, handed to `sink` in order
/// with its size; the frame count.
pub fn frames(
    scene: &Scene<'_>,
    p: &PreviewParams,
    sink: &mut FrameSink<'_>,
) -> Result<usize, InputError> {
    let longest = check(scene, p)?;
    let times = frame_times(p, longest);
    let (figures, layout) = prepare(scene, p, &times);
    let (w, h) = layout.size();
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    for (k, &t) in times.iter().enumerate() {
        draw::frame(&mut rgb, &layout, scene, &figures, k, t).map_err(InputError::new)?;
        sink(&rgb, (w, h)).map_err(InputError::new)?;
    }
    Ok(times.len())
}

/// Grey levels of the palette, after the colour cube.
const GREYS: u32 = 40;

/// The 256-colour palette of [`quantise`]: a 6 x 6 x 6 RGB cube, then
/// 40 greys (black to white) for antialiased edges and pale fills.
fn palette() -> Vec<u8> {
    let mut out = Vec::with_capacity(256 * 3);
    for r in 0..6u32 {
        for g in 0..6u32 {
            for b in 0..6u32 {
                out.extend([r, g, b].map(|c| (c * 51) as u8));
            }
        }
    }
    for k in 0..GREYS {
        let v = (k * 255 / (GREYS - 1)) as u8;
        out.extend([v, v, v]);
    }
    out
}

/// Each RGB pixel's nearest palette index: near-greys to the grey ramp,
/// the rest per channel to the cube (no dithering: the figures are flat
/// colours on white).
fn quantise(rgb: &[u8], out: &mut Vec<u8>) {
    out.clear();
    out.extend(rgb.chunks_exact(3).map(|px| {
        let (lo, hi) = (px.iter().min().unwrap_or(&0), px.iter().max().unwrap_or(&0));
        if hi - lo < 12 {
            let mean = px.iter().map(|&c| u32::from(c)).sum::<u32>() / 3;
            return (216 + (mean * (GREYS - 1) + 127) / 255) as u8;
        }
        let q = |c: u8| (u32::from(c) * 5 + 127) / 255;
        (q(px[0]) * 36 + q(px[1]) * 6 + q(px[2])) as u8
    }));
}

/// The bounding box (left, top, width, height) where `a` and `b` differ;
/// one pixel when they are equal.
fn changed(a: &[u8], b: &[u8], w: usize) -> (usize, usize, usize, usize) {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        if p != q {
            let (x, y) = (i % w, i / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    if x0 == usize::MAX {
        return (0, 0, 1, 1);
    }
    (x0, y0, x1 - x0 + 1, y1 - y0 + 1)
}

/// The animation as a looping GIF: each frame after the first stores only
/// the rectangle that changed.
pub fn gif(scene: &Scene<'_>, p: &PreviewParams) -> Result<(Vec<u8>, usize), InputError> {
    let delay = (100.0 / p.fps).round().max(1.0) as u16;
    let mut encoder: Option<gif::Encoder<Vec<u8>>> = None;
    let (mut previous, mut current) = (Vec::new(), Vec::new());
    let gif_err = |e: gif::EncodingError| format!("GIF: {e}");
    let count = frames(scene, p, &mut |rgb, (w, h)| {
        let (wu, hu) = (u16::try_from(w), u16::try_from(h));
        let (Ok(wu), Ok(hu)) = (wu, hu) else {
            return Err(format!("{w} x {h} pixels is too large for a GIF"));
        };
        if encoder.is_none() {
            let mut e = gif::Encoder::new(Vec::new(), wu, hu, &palette()).map_err(gif_err)?;
            e.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
            encoder = Some(e);
        }
        quantise(rgb, &mut current);
        let (x, y, cw, ch) = if previous.is_empty() {
            (0, 0, w as usize, h as usize)
        } else {
            changed(&previous, &current, w as usize)
        };
        let mut pixels = Vec::with_capacity(cw * ch);
        for row in y..y + ch {
            let at = row * w as usize + x;
            pixels.extend_from_slice(&current[at..at + cw]);
        }
        let frame = gif::Frame {
            delay,
            left: x as u16,
            top: y as u16,
            width: cw as u16,
            height: ch as u16,
            buffer: Cow::Owned(pixels),
            ..gif::Frame::default()
        };
        if let Some(e) = encoder.as_mut() {
            e.write_frame(&frame).map_err(gif_err)?;
        }
        std::mem::swap(&mut previous, &mut current);
        Ok(())
    })?;
    let out = match encoder {
        Some(e) => e.into_inner().map_err(|e| InputError::new(gif_err(e)))?,
        None => Vec::new(),
    };
    Ok((out, count))
}

/// A PNG contact sheet: `sheet_frames` frames, evenly spaced from
/// `start_s` to the end, one under the other.
pub fn contact_sheet(scene: &Scene<'_>, p: &PreviewParams) -> Result<Vec<u8>, InputError> {
    let longest = check(scene, p)?;
    let end = p.end_s.map_or(longest, |e| e.min(longest));
    let n = p.sheet_frames.max(1);
    let times: Vec<f64> = (0..n)
        .map(|i| p.start_s + i as f64 * (end - p.start_s) / n as f64)
        .collect();
    let (figures, layout) = prepare(scene, p, &times);
    let (w, h) = layout.size();
    let frame_bytes = (w * h * 3) as usize;
    let mut sheet = vec![255u8; frame_bytes * n];
    for (k, &t) in times.iter().enumerate() {
        let rgb = &mut sheet[k * frame_bytes..(k + 1) * frame_bytes];
        draw::frame(rgb, &layout, scene, &figures, k, t).map_err(InputError::new)?;
    }
    indexed_png(&sheet, (w, h * n as u32)).map_err(InputError::new)
}

/// RGB pixels as a PNG of [`palette`] indices (about 40% of the RGB file's size).
fn indexed_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, String> {
    let mut indices = Vec::new();
    quantise(rgb, &mut indices);
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Indexed);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_palette(palette());
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer
        .write_image_data(&indices)
        .map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests;
