//! Drawing one preview frame into an RGB buffer with plotters: per motion a
//! labelled pair of views (front, side) of its stick figure, and under them
//! a timeline strip (the audio's loudness, the words at their times, the
//! current time). Layout and colours live here; no encoding.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{Figure, View};
use super::{Layout, Scene};
use crate::eval::plots::colour;

/// Pixels per second of timeline (the strip shows more time when wider).
const STRIP_PX_PER_S: f64 = 170.0;
/// Rows of word labels in the timeline, their spacing, and the least gap
/// between two labels on one row.
const LABEL_ROWS: usize = 2;
const LABEL_ROW_PX: i32 = 16;
const LABEL_GAP_PX: i32 = 4;

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn text(size: u32, colour: &RGBColor, pos: Pos) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(colour).pos(pos)
}

/// Draw frame `k` (at `t` s) of `scene` on `rgb` (`layout.size()`).
pub fn frame(
    rgb: &mut [u8],
    layout: &Layout,
    scene: &Scene<'_>,
    figures: &[Figure],
    k: usize,
    t: f64,
) -> Result<(), String> {
    let root = BitMapBackend::with_buffer(rgb, layout.size()).into_drawing_area();
    draw(&root, layout, scene, figures, k, t).map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

fn draw(
    root: &Area<'_>,
    layout: &Layout,
    scene: &Scene<'_>,
    figures: &[Figure],
    k: usize,
    t: f64,
) -> DrawResult {
    root.fill(&WHITE)?;
    let (vw, vh) = (layout.view.0 as i32, layout.view.1 as i32);
    let title = layout.title as i32;
    for (m, (motion, figure)) in scene.motions.iter().zip(figures).enumerate() {
        let colour = colour(m);
        let x0 = m as i32 * 2 * vw;
        root.draw(&Text::new(
            motion.name.to_string(),
            (x0 + vw, 6),
            text(18, &colour, Pos::new(HPos::Center, VPos::Top)),
        ))?;
        for (v, view) in View::ALL.into_iter().enumerate() {
            let vx = x0 + v as i32 * vw;
            if m > 0 || v > 0 {
                let grey = if v == 0 {
                    RGBColor(160, 160, 160)
                } else {
                    RGBColor(225, 225, 225)
                };
                root.draw(&PathElement::new(
                    vec![(vx, title), (vx, title + vh)],
                    grey.stroke_width(1),
                ))?;
            }
            root.draw(&Text::new(
                view.label(),
                (vx + vw / 2, title + vh - 4),
                text(
                    13,
                    &RGBColor(110, 110, 110),
                    Pos::new(HPos::Center, VPos::Bottom),
                ),
            ))?;
            let place = |p: [f64; 3]| {
                let (h, y) = view.project(p, figure.centre);
                (
                    vx + vw / 2 + (h * layout.scale) as i32,
                    title + (0.46 * f64::from(vh)) as i32
                        - ((y - layout.middle) * layout.scale) as i32,
                )
            };
            let pts = &figure.frames[k];
            for &(a, b) in &figure.bones {
                root.draw(&PathElement::new(
                    vec![place(pts[a]), place(pts[b])],
                    colour.stroke_width(3),
                ))?;
            }
            for p in pts {
                root.draw(&Circle::new(place(*p), 2, colour.filled()))?;
            }
            if let Some((h, radius)) = figure.head {
                let r = (layout.scale * radius).max(3.0) as i32;
                root.draw(&Circle::new(place(pts[h]), r, colour.stroke_width(2)))?;
            }
        }
    }
    strip(root, layout, scene, t)
}

/// The timeline under the figures: loudness, words, and the current time in the middle.
fn strip(root: &Area<'_>, layout: &Layout, scene: &Scene<'_>, t: f64) -> DrawResult {
    let (w, _) = layout.size();
    let w = w as i32;
    let top = (layout.title + layout.view.1) as i32;
    let h = layout.strip as i32;
    let half = f64::from(w) / 2.0 / STRIP_PX_PER_S;
    root.draw(&Rectangle::new(
        [(0, top), (w, top + h)],
        RGBColor(245, 245, 245).filled(),
    ))?;
    let x_of = |s: f64| ((s - t) * STRIP_PX_PER_S) as i32 + w / 2;
    let mid = top + h / 2 - 6;
    let baseline = top + h - 14;
    if let Some(env) = &scene.loudness {
        let (lo, hi) = (t - half, t + half);
        let first = ((lo / env.step_s).floor().max(0.0)) as usize;
        let last = ((hi / env.step_s).ceil().max(0.0) as usize).min(env.values.len());
        for i in first..last {
            let x = x_of(i as f64 * env.step_s);
            let a = (env.values[i] * f64::from(h) * 0.4) as i32;
            root.draw(&PathElement::new(
                vec![(x, mid - a), (x, mid + a)],
                RGBColor(200, 200, 200).stroke_width(2),
            ))?;
        }
    }
    // Labels start at their word's start; one that would run into the
    // label before it goes on the row above, so short neighbouring words
    // ("the river") stay readable.
    let mut row_ends = [i32::MIN; LABEL_ROWS];
    for word in scene.words {
        if word.end_s < t - half || word.start_s > t + half {
            continue;
        }
        let (a, b) = (x_of(word.start_s), x_of(word.end_s));
        let now = word.start_s <= t && t < word.end_s;
        let colour = if now {
            RGBColor(200, 30, 30)
        } else {
            RGBColor(60, 60, 60)
        };
        root.draw(&PathElement::new(
            vec![(a, baseline), (b.max(a + 1), baseline)],
            colour.stroke_width(3),
        ))?;
        let style = text(14, &colour, Pos::new(HPos::Left, VPos::Bottom));
        let width = root
            .estimate_text_size(&word.label, &style)
            .map_or(0, |(w, _)| w as i32);
        let row = (0..LABEL_ROWS)
            .find(|&r| a >= row_ends[r] + LABEL_GAP_PX)
            .unwrap_or_else(|| (0..LABEL_ROWS).min_by_key(|&r| row_ends[r]).unwrap_or(0));
        // A label cut by the left edge is drawn from the edge.
        row_ends[row] = a.max(0) + width;
        root.draw(&Text::new(
            word.label.clone(),
            (a, baseline - 4 - LABEL_ROW_PX * row as i32),
            style,
        ))?;
    }
    root.draw(&PathElement::new(
        vec![(w / 2, top), (w / 2, top + h)],
        RGBColor(200, 30, 30).stroke_width(1),
    ))?;
    let clock = format!("{t:.1} s");
    root.draw(&Text::new(
        clock.clone(),
        (w - 6, top + 4),
        text(13, &RGBColor(90, 90, 90), Pos::new(HPos::Right, VPos::Top)),
    ))?;
    Ok(())
}
