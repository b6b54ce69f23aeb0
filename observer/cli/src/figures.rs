//! SVG figures of the report (observer/doc/DESIGN.md §8).
//!
//! One figure per force axis over two wingbeats (0–200 %): the downstroke shaded light grey
//! and the upstroke darker grey, the measured force in black, the observer in cyan and the
//! regression in magenta, with axis labels, a legend and a title. Rendered with plotters'
//! SVG backend (no font files are needed: text is written as SVG `<text>` and laid out by the
//! viewer) into a string, then written atomically.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt;
use std::path::Path;

/// Colour of the downstroke shading (light grey).
pub const DOWNSTROKE_FILL: RGBColor = RGBColor(236, 236, 236);
/// Colour of the upstroke shading (darker grey).
pub const UPSTROKE_FILL: RGBColor = RGBColor(200, 200, 200);
/// Colour of the measured force.
pub const MEASURED_COLOR: RGBColor = RGBColor(0, 0, 0);
/// Colour of the observer's estimate.
pub const OBSERVER_COLOR: RGBColor = RGBColor(0, 255, 255);
/// Colour of the regression's estimate.
pub const REGRESSION_COLOR: RGBColor = RGBColor(255, 0, 255);

/// Legend labels of the three series.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesLabels {
    /// Label of the measured force.
    pub measured: String,
    /// Label of the observer's estimate.
    pub observer: String,
    /// Label of the regression's estimate.
    pub regression: String,
}

impl Default for SeriesLabels {
    fn default() -> Self {
        SeriesLabels {
            measured: "measured".into(),
            observer: "observer".into(),
            regression: "regression".into(),
        }
    }
}

/// The data of one force figure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FigureData {
    /// Sample positions in % of the wingbeat (0–200 for two wingbeats), increasing.
    pub x_percent: Vec<f64>,
    /// Measured force (N), one value per `x_percent`, if any.
    pub measured: Option<Vec<f64>>,
    /// Observer estimate (N), if any.
    pub observer: Option<Vec<f64>>,
    /// Regression estimate (N), if any.
    pub regression: Option<Vec<f64>>,
    /// Downstroke intervals in % (e.g. from
    /// [`sim::gait::Gait::downstroke_intervals_percent`]); the rest of the x range is the
    /// upstroke.
    pub downstroke: Vec<(f64, f64)>,
    /// Title; `None` gives "`<axis>` over two wingbeats".
    pub title: Option<String>,
    /// Legend labels.
    pub labels: SeriesLabels,
}

/// A figure that could not be drawn or written.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureError {
    /// The output file.
    pub file: String,
    /// What went wrong.
    pub message: String,
}

impl fmt::Display for FigureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file, self.message)
    }
}

impl std::error::Error for FigureError {}

/// Figure size in pixels.
pub const SIZE: (u32, u32) = (960, 540);

/// Renders the force figure of `axis_label` (e.g. `"Fx"`) and writes it to `path` atomically.
pub fn force_figure(path: &Path, axis_label: &str, data: &FigureData) -> Result<(), FigureError> {
    let file = path.display().to_string();
    let svg = render_force_figure(axis_label, data).map_err(|message| FigureError {
        file: file.clone(),
        message,
    })?;
    observer::log::write_atomic(path, svg.as_bytes()).map_err(|e| FigureError {
        file,
        message: format!("cannot write: {e}"),
    })
}

/// Renders the force figure to an SVG string (see [`force_figure`]).
pub fn render_force_figure(axis_label: &str, data: &FigureData) -> Result<String, String> {
    let series: Vec<(&str, &Vec<f64>, RGBColor)> = [
        (&data.labels.measured, &data.measured, MEASURED_COLOR),
        (&data.labels.observer, &data.observer, OBSERVER_COLOR),
        (&data.labels.regression, &data.regression, REGRESSION_COLOR),
    ]
    .into_iter()
    .filter_map(|(label, values, color)| values.as_ref().map(|v| (label.as_str(), v, color)))
    .collect();
    render_series(axis_label, data, &series)
}

/// Renders a figure with any number of series (label, values, colour) over `data.x_percent`
/// (the three fixed series of `data` are ignored), writing it to `path` atomically; used by
/// the scenario figure that shows every estimator.
pub fn series_figure(
    path: &Path,
    axis_label: &str,
    data: &FigureData,
    series: &[(&str, &Vec<f64>, RGBColor)],
) -> Result<(), FigureError> {
    let file = path.display().to_string();
    let fail = |message: String| FigureError {
        file: file.clone(),
        message,
    };
    let svg = render_series(axis_label, data, series).map_err(fail)?;
    observer::log::write_atomic(path, svg.as_bytes())
        .map_err(|e| fail(format!("cannot write: {e}")))
}

/// Checks `series` against `data.x_percent` and renders them to an SVG string: the one
/// renderer behind [`render_force_figure`] and [`series_figure`].
fn render_series(
    axis_label: &str,
    data: &FigureData,
    series: &[(&str, &Vec<f64>, RGBColor)],
) -> Result<String, String> {
    let x = &data.x_percent;
    if x.is_empty() {
        return Err("no samples to plot".into());
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(format!("x_percent[{i}] is not finite"));
    }
    if x.windows(2).any(|w| w[1] < w[0]) {
        return Err("x_percent must be non-decreasing".into());
    }
    for (label, values, _) in series {
        if values.len() != x.len() {
            return Err(format!(
                "series '{label}' has {} values, x_percent has {}",
                values.len(),
                x.len()
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!("series '{label}' value {i} is not finite"));
        }
    }
    // Round the x range out to multiples of 10 %, so samples covering 0–199.97 % show the
    // full 0–200 % axis.
    let (x0, x1) = {
        let a = (x[0].min(0.0) / 10.0).floor() * 10.0;
        let b = (x[x.len() - 1].max(0.0) / 10.0).ceil() * 10.0;
        if b > a { (a, b) } else { (a, a + 10.0) }
    };
    let (y0, y1) = y_range(series.iter().flat_map(|(_, v, _)| v.iter().copied()));
    let title = data
        .title
        .clone()
        .unwrap_or_else(|| format!("{axis_label} over two wingbeats"));

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(&root, &title, axis_label, data, series, (x0, x1), (y0, y1))
            .map_err(|e| format!("cannot draw: {e}"))?;
        root.present().map_err(|e| format!("cannot draw: {e}"))?;
    }
    Ok(svg)
}

/// The y range covering all values with a 5 % margin (a unit-free fallback when flat or empty).
fn y_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.1 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// Legend font size (px) and row height (px).
const LEGEND_FONT: u32 = 16;
const LEGEND_ROW: i32 = 26;
/// Width of an entry's sample (line or swatch) plus the gap before its text (px).
const LEGEND_SAMPLE: i32 = 36;
/// Space after an entry (px).
const LEGEND_GAP: i32 = 28;

/// What a legend entry shows before its label.
#[derive(Clone, Copy)]
enum Sample {
    Line(RGBColor),
    Swatch(RGBColor),
}

/// Estimated text width (px). plotters writes `font-size` = size / 1.24, and sans-serif text
/// averages about 0.5 em per character (DejaVu Sans measured here; 0.58 leaves a margin). The
/// SVG viewer lays the text out, so this only decides where legend entries go.
fn text_width(text: &str, font_px: u32) -> i32 {
    (text.chars().count() as f64 * 0.58 * font_px as f64 / 1.24).ceil() as i32
}

/// Positions of legend entries flowed left to right in rows of at most `width` px:
/// (entry index, x, row).
fn legend_layout(labels: &[&str], width: i32) -> Vec<(usize, i32, i32)> {
    let mut out = Vec::with_capacity(labels.len());
    let (mut x, mut row) = (0, 0);
    for (i, label) in labels.iter().enumerate() {
        let w = LEGEND_SAMPLE + text_width(label, LEGEND_FONT);
        if x > 0 && x + w > width {
            x = 0;
            row += 1;
        }
        out.push((i, x, row));
        x += w + LEGEND_GAP;
    }
    out
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    axis_label: &str,
    data: &FigureData,
    series: &[(&str, &Vec<f64>, RGBColor)],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let body = root.titled(title, ("sans-serif", 26))?;

    // The legend flows in rows under the plot, so it never hides a curve and long labels fit.
    let mut entries: Vec<(&str, Sample)> = series
        .iter()
        .map(|&(label, _, color)| (label, Sample::Line(color)))
        .collect();
    entries.push(("downstroke", Sample::Swatch(DOWNSTROKE_FILL)));
    entries.push(("upstroke", Sample::Swatch(UPSTROKE_FILL)));
    let left = 96; // aligned with the plot's y axis
    let labels: Vec<&str> = entries.iter().map(|e| e.0).collect();
    let layout = legend_layout(&labels, SIZE.0 as i32 - left - 16);
    let rows = layout.last().map_or(0, |l| l.2 + 1);
    let legend_h = rows * LEGEND_ROW + 12;
    let (_, body_h) = body.dim_in_pixel();
    let (plot_area, legend_area) = body.split_vertically(body_h as i32 - legend_h);

    let mut chart = ChartBuilder::on(&plot_area)
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;

    // Shading first, so the grid and curves are drawn over it: the whole range is the
    // upstroke, overdrawn by the downstroke intervals.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(x0, y0), (x1, y1)],
        UPSTROKE_FILL.filled(),
    )))?;
    chart.draw_series(
        data.downstroke
            .iter()
            .map(|&(a, b)| (a.max(x0), b.min(x1)))
            .filter(|(a, b)| a.is_finite() && b.is_finite() && b > a)
            .map(|(a, b)| Rectangle::new([(a, y0), (b, y1)], DOWNSTROKE_FILL.filled())),
    )?;

    let y_step = y1 - y0;
    chart
        .configure_mesh()
        .x_desc("% of wingbeat")
        .y_desc(format!("{axis_label} force (N)"))
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 15))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| tick_label(*v, y_step))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.15))
        .draw()?;

    for &(_, values, color) in series {
        chart.draw_series(LineSeries::new(
            data.x_percent.iter().copied().zip(values.iter().copied()),
            color.stroke_width(2),
        ))?;
    }

    let font = ("sans-serif", LEGEND_FONT).into_font().color(&BLACK);
    for (i, x, row) in layout {
        let (label, sample) = entries[i];
        let (x, y) = (left + x, 6 + row * LEGEND_ROW + LEGEND_ROW / 2);
        match sample {
            Sample::Line(color) => {
                legend_area.draw(&PathElement::new(
                    vec![(x, y), (x + 28, y)],
                    color.stroke_width(3),
                ))?;
            }
            Sample::Swatch(fill) => {
                let corners = [(x, y - 8), (x + 28, y + 8)];
                legend_area.draw(&Rectangle::new(corners, fill.filled()))?;
                legend_area.draw(&Rectangle::new(corners, BLACK.mix(0.4).stroke_width(1)))?;
            }
        }
        legend_area.draw(&Text::new(
            label.to_string(),
            (x + LEGEND_SAMPLE, y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// A y tick label with as many decimals as the axis span needs, and no "-0".
fn tick_label(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 {
        // Ticks are at least span/20 apart (plotters picks 1-2-5 steps, ≤ ~20 ticks).
        (-(span / 20.0).log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        3
    };
    let s = format!("{v:.decimals$}");
    // Negative zero after rounding prints as "-0.00".
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> FigureData {
        let n = 400;
        let x: Vec<f64> = (0..n).map(|i| 200.0 * i as f64 / (n - 1) as f64).collect();
        let w = |p: f64| (p / 100.0 * std::f64::consts::TAU).sin();
        FigureData {
            measured: Some(x.iter().map(|&p| 0.3 * w(p) + 0.05).collect()),
            observer: Some(x.iter().map(|&p| 0.28 * w(p - 2.0) + 0.05).collect()),
            regression: Some(x.iter().map(|&p| 0.25 * w(p + 3.0) + 0.04).collect()),
            x_percent: x,
            downstroke: vec![(0.0, 50.0), (100.0, 150.0)],
            title: None,
            labels: SeriesLabels::default(),
        }
    }

    #[test]
    fn svg_has_colours_labels_and_is_well_formed() {
        let dir = std::env::temp_dir().join(format!("observer-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("fx.svg");
        force_figure(&path, "Fx", &sample()).expect("figure");
        let svg = std::fs::read_to_string(&path).expect("read");
        assert!(svg.trim_start().starts_with("<svg"), "{}", &svg[..80]);
        assert!(svg.trim_end().ends_with("</svg>"));
        for colour in ["#000000", "#00FFFF", "#FF00FF", "#ECECEC", "#C8C8C8"] {
            assert!(svg.contains(colour), "missing colour {colour}");
        }
        for text in [
            "measured",
            "observer",
            "regression",
            "downstroke",
            "upstroke",
            "% of wingbeat",
            "Fx force (N)",
            "Fx over two wingbeats",
        ] {
            assert!(svg.contains(text), "missing text {text}");
        }
        // Each series is one polyline plus its legend sample, in its colour.
        // (Legend samples are drawn 3 px wide, the series 2 px.)
        for colour in ["#00FFFF", "#FF00FF"] {
            let n = svg
                .matches(&format!(
                    "<polyline fill=\"none\" opacity=\"1\" stroke=\"{colour}\""
                ))
                .count();
            assert_eq!(n, 2, "{colour}");
        }
        std::fs::copy(&path, dir.join("sample.svg")).expect("keep a copy to look at");
    }

    #[test]
    fn absent_series_are_left_out() {
        let mut d = sample();
        d.regression = None;
        d.observer = None;
        let svg = render_force_figure("Fz", &d).expect("svg");
        assert!(!svg.contains("#FF00FF") && !svg.contains("#00FFFF"));
        assert!(svg.contains("measured") && !svg.contains(">regression<"));
    }

    #[test]
    fn rejects_bad_data() {
        let mut d = sample();
        d.observer = Some(vec![0.0; 3]);
        assert!(
            render_force_figure("Fx", &d)
                .expect_err("length")
                .contains("observer")
        );
        let mut d = sample();
        if let Some(m) = d.measured.as_mut() {
            m[5] = f64::NAN;
        }
        assert!(
            render_force_figure("Fx", &d)
                .expect_err("nan")
                .contains("measured")
        );
        let d = FigureData::default();
        assert!(render_force_figure("Fx", &d).is_err());
        let e = force_figure(Path::new("/nonexistent-dir/x.svg"), "Fx", &sample())
            .expect_err("unwritable");
        assert!(e.to_string().contains("/nonexistent-dir/x.svg"));
    }

    #[test]
    fn long_labels_flow_into_rows_within_the_figure() {
        let labels = [
            "measured (load cell, inertia-compensated)",
            "momentum observer (joints only)",
            "regression (MLP, phase features)",
            "downstroke",
            "upstroke",
        ];
        let width = 800;
        let layout = legend_layout(&labels, width);
        assert!(layout.last().expect("entries").2 >= 1, "{layout:?}");
        for &(i, x, _) in &layout {
            assert!(x + LEGEND_SAMPLE + text_width(labels[i], LEGEND_FONT) <= width);
        }
        let short = legend_layout(&["a", "b", "c"], width);
        assert!(short.iter().all(|e| e.2 == 0));
        // Render one with long labels and a noisy measurement, to look at.
        let mut d = sample();
        d.labels = SeriesLabels {
            measured: labels[0].into(),
            observer: labels[1].into(),
            regression: labels[2].into(),
        };
        let mut state = 1u64;
        if let Some(m) = d.measured.as_mut() {
            for v in m.iter_mut() {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v += 0.01 * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
            }
        }
        d.title = Some("Fz: held-out condition 7 (3 Hz, 1 m/s, pitch -10°) <&>".into());
        let svg = render_force_figure("Fz", &d).expect("svg");
        let dir = std::env::temp_dir().join(format!("observer-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        observer::log::write_atomic(&dir.join("sample_long.svg"), svg.as_bytes()).expect("write");
        assert!(svg.contains("pitch -10°) &lt;&amp;&gt;"));
    }

    #[test]
    fn x_axis_rounds_out_to_the_full_range() {
        let mut d = sample();
        let n = d.x_percent.len();
        d.x_percent = (0..n).map(|i| 199.97 * i as f64 / (n - 1) as f64).collect();
        let svg = render_force_figure("Fx", &d).expect("svg");
        // plotters writes a text's content on its own line.
        assert!(svg.contains(">\n200\n</text>"), "no 200 % tick");
    }

    #[test]
    fn tick_labels() {
        assert_eq!(tick_label(0.3, 0.65), "0.30");
        assert_eq!(tick_label(-0.0001, 0.65), "0.00");
        assert_eq!(tick_label(-0.05, 0.65), "-0.05");
        assert_eq!(tick_label(2.0, 40.0), "2");
        assert_eq!(tick_label(0.005, 0.1), "0.005");
        assert_eq!(tick_label(200.0, 400.0), "200");
    }

    #[test]
    fn flat_data_does_not_panic() {
        let d = FigureData {
            x_percent: vec![0.0, 100.0, 200.0],
            measured: Some(vec![0.0; 3]),
            ..FigureData::default()
        };
        assert!(render_force_figure("Fy", &d).is_ok());
    }
}
