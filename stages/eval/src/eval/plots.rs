//! The evaluation report's pictures, as PNG bytes: the systems' speed
//! histograms overlaid, per-joint jerk bars and the FGD per system. Drawn
//! with plotters into an RGB buffer and encoded with `png`; no file I/O.
//! Text goes through plotters' font-kit (fontconfig's sans-serif).

use plotters::prelude::*;

use super::score::SystemScore;

const SIZE: (u32, u32) = (960, 540);
/// Wide enough for 14 joint names side by side.
const WIDE: (u32, u32) = (1400, 560);

/// Colours of the systems, in order (natural first).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// The colour of system (or figure) `i`, the same in every picture.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draw with `f` on a white canvas and encode it as PNG.
fn render(
    size: (u32, u32),
    f: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> DrawResult,
) -> Result<Vec<u8>, String> {
    let (w, h) = size;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        f(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    encode_png(&rgb, size)
}

/// 8-bit RGB pixels (`size` = width, height) as PNG bytes.
pub fn encode_png(rgb: &[u8], size: (u32, u32)) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

/// Every system's normalised speed histogram as a line over bin centres.
pub fn speed_histograms(systems: &[SystemScore], title: &str) -> Result<Vec<u8>, String> {
    let bins = systems
        .iter()
        .map(|s| s.speed_histogram.len())
        .max()
        .unwrap_or(0);
    let top = systems
        .iter()
        .flat_map(|s| s.speed_histogram.iter().copied())
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 1.1;
    render(SIZE, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0f64..bins.max(1) as f64, 0f64..top)?;
        chart
            .configure_mesh()
            .x_desc("speed (cm/s)")
            .y_desc("share of frames")
            .draw()?;
        for (i, s) in systems.iter().enumerate() {
            let c = colour(i);
            let points = s
                .speed_histogram
                .iter()
                .enumerate()
                .map(|(b, &v)| (b as f64 + 0.5, v));
            chart
                .draw_series(LineSeries::new(points, c.stroke_width(2)))?
                .label(s.name.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

/// Bars of one value per (group, system): groups along x, systems side by side.
/// `one_per_group`: system i is the only bar of group i (full width).
fn grouped_bars(
    title: &str,
    one_per_group: bool,
    y_desc: &str,
    groups: &[String],
    systems: &[SystemScore],
    value: impl Fn(&SystemScore, usize) -> Option<f64>,
) -> Result<Vec<u8>, String> {
    let n = systems.len().max(1);
    let value = &value;
    let top = (0..groups.len())
        .flat_map(|g| systems.iter().filter_map(move |s| value(s, g)))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.1;
    let size = if groups.len() > 6 { WIDE } else { SIZE };
    render(size, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(90)
            .build_cartesian_2d(0f64..groups.len() as f64, 0f64..top)?;
        let label = |x: &f64| {
            let g = x.floor() as usize;
            if (x - g as f64 - 0.5).abs() < 1e-6 {
                groups.get(g).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(groups.len() * 2 + 1)
            .x_label_formatter(&label)
            .x_label_style(("sans-serif", 14))
            .y_desc(y_desc)
            .draw()?;
        let width = if one_per_group { 0.8 } else { 0.8 / n as f64 };
        for (i, s) in systems.iter().enumerate() {
            let c = colour(i);
            let bars = (0..groups.len()).filter_map(|g| {
                let v = value(s, g)?.min(top);
                let slot = if one_per_group { 0.0 } else { i as f64 };
                let x0 = g as f64 + 0.1 + slot * width;
                Some(Rectangle::new([(x0, 0.0), (x0 + width, v)], c.filled()))
            });
            let series = chart.draw_series(bars)?;
            if !one_per_group {
                series.label(s.name.clone()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled())
                });
            }
        }
        if !one_per_group {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        Ok(())
    })
}

/// Mean jerk per joint, one bar per system.
pub fn joint_jerk(
    systems: &[SystemScore],
    joints: &[String],
    title: &str,
) -> Result<Vec<u8>, String> {
    grouped_bars(
        title,
        false,
        "mean jerk (cm/s^3)",
        joints,
        systems,
        |s, j| s.joint_jerk.get(j).copied(),
    )
}

/// The FGD of every system with one (feature space).
pub fn fgd_bars(systems: &[SystemScore], title: &str) -> Result<Vec<u8>, String> {
    let with: Vec<SystemScore> = systems
        .iter()
        .filter(|s| matches!(s.fgd, Some(Ok(_))))
        .cloned()
        .collect();
    let names: Vec<String> = with.iter().map(|s| s.name.clone()).collect();
    grouped_bars(title, true, "FGD (feature space)", &names, &with, |s, g| {
        let mine = names.iter().position(|n| *n == s.name)?;
        match (&s.fgd, mine == g) {
            (Some(Ok((f, _))), true) => Some(*f),
            _ => None,
        }
    })
}
