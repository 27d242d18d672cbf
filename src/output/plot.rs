//! SVG plots of force curves, shapes and marker fits.
//!
//! All plots are rendered with `plotters`' SVG backend into a `String` and
//! then written atomically: the text goes to a temporary file in the target's
//! folder, which is renamed onto the target. A failed plot therefore leaves
//! either the previous file or nothing, never a partial file. Text is emitted
//! as SVG `<text>` elements (no fonts are needed to render the plot).
//!
//! Input data are checked before anything is drawn: empty data,
//! mismatched lengths, non-finite values, non-positive values on a
//! logarithmic axis and out-of-range triangle indices give a
//! [`PlotError::InvalidData`] naming the output path, never a panic.
//!
//! Colours: series / shapes / marker sets take their colours in order from
//! [`SERIES_COLORS`] (cycling), phase bands from [`BAND_COLORS`].

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Canvas width of every plot, pixels.
pub const PLOT_WIDTH: u32 = 960;
/// Canvas height of every plot, pixels.
pub const PLOT_HEIGHT: u32 = 640;

/// Stroke / fill colours (RGB) of series, shapes and marker sets, in order
/// of appearance (cycled when there are more than ten).
pub const SERIES_COLORS: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// Fill colours (RGB, drawn with opacity [`BAND_OPACITY`]) of the vertical
/// bands, in order of appearance (cycled).
pub const BAND_COLORS: [(u8, u8, u8); 4] = [
    (255, 160, 122),
    (135, 206, 250),
    (144, 238, 144),
    (221, 160, 221),
];

/// Opacity of the band fill, in (0, 1].
pub const BAND_OPACITY: f64 = 0.3;

const TITLE_HEIGHT: u32 = 40;
const MARGIN: u32 = 20;
const X_LABEL_AREA: u32 = 55;
const Y_LABEL_AREA: u32 = 85;

/// Errors of the plot writers. Every variant names the output file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data cannot be plotted (empty, mismatched lengths, non-finite, ...).
    #[error("plot {}: invalid data: {reason}", path.display())]
    InvalidData { path: PathBuf, reason: String },
    /// plotters failed while rendering into memory.
    #[error("plot {}: drawing failed: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    /// Creating, writing or renaming the file failed (nothing was left behind).
    #[error("plot {}: cannot write the file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// One polyline through the points in order.
    #[default]
    Line,
    /// A filled circle (radius 3 px) at every point.
    Points,
    /// A cross (× of half-size 4 px) at every point.
    Crosses,
}

/// One data series: `x[i]`, `y[i]` in the plot's units. `x` and `y` must have
/// the same, non-zero length and finite values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text (empty = no legend entry).
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub style: SeriesStyle,
}

impl Series {
    /// A [`SeriesStyle::Line`] series.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            style: SeriesStyle::Line,
        }
    }

    /// A [`SeriesStyle::Points`] series.
    pub fn points(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            style: SeriesStyle::Points,
        }
    }
}

/// A shaded vertical span `x0 ≤ x ≤ x1` over the whole height of the plot,
/// with its label drawn at the top (e.g. the push / hold / recover phases).
/// Requires finite `x0 < x1`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    pub label: String,
    pub x0: f64,
    pub x1: f64,
}

/// A general x–y plot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// At least one series.
    pub series: Vec<Series>,
    /// Background bands (may be empty).
    pub vertical_bands: Vec<Band>,
    /// Logarithmic y axis; then every y value must be > 0.
    pub log_y: bool,
}

/// Measured and fitted positions of the same markers, `measured[i]` ↔
/// `fitted[i]` (m). Both must have the same, non-zero length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerSet {
    /// Legend stem: the entries read "`label` measured" and "`label` fitted".
    pub label: String,
    pub measured: Vec<[f64; 2]>,
    pub fitted: Vec<[f64; 2]>,
}

fn rgb(i: usize) -> RGBColor {
    let (r, g, b) = SERIES_COLORS[i % SERIES_COLORS.len()];
    RGBColor(r, g, b)
}

fn band_rgb(i: usize) -> RGBColor {
    let (r, g, b) = BAND_COLORS[i % BAND_COLORS.len()];
    RGBColor(r, g, b)
}

/// Reason strings of data problems; turned into [`PlotError::InvalidData`].
type DataResult<T> = Result<T, String>;

fn check_finite(what: &str, v: &[f64]) -> DataResult<()> {
    match v.iter().position(|a| !a.is_finite()) {
        Some(i) => Err(format!("{what}[{i}] = {} is not finite", v[i])),
        None => Ok(()),
    }
}

fn validate_line_plot(plot: &LinePlot) -> DataResult<()> {
    if plot.series.is_empty() {
        return Err("the plot has no series".into());
    }
    for (k, s) in plot.series.iter().enumerate() {
        let name = format!("series {k} ('{}')", s.label);
        if s.x.is_empty() {
            return Err(format!("{name} is empty"));
        }
        if s.x.len() != s.y.len() {
            return Err(format!(
                "{name} has {} x values but {} y values",
                s.x.len(),
                s.y.len()
            ));
        }
        check_finite(&format!("{name} x"), &s.x)?;
        check_finite(&format!("{name} y"), &s.y)?;
        if plot.log_y {
            if let Some(i) = s.y.iter().position(|&v| v <= 0.0) {
                return Err(format!(
                    "{name} y[{i}] = {} is not > 0, as a logarithmic y axis requires",
                    s.y[i]
                ));
            }
        }
    }
    for (k, b) in plot.vertical_bands.iter().enumerate() {
        if !(b.x0.is_finite() && b.x1.is_finite() && b.x0 < b.x1) {
            return Err(format!(
                "band {k} ('{}') must have finite x0 < x1, got x0 = {}, x1 = {}",
                b.label, b.x0, b.x1
            ));
        }
    }
    Ok(())
}

fn min_max<'a>(v: impl IntoIterator<Item = &'a f64>) -> (f64, f64) {
    v.into_iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        })
}

/// Linear axis range: the data range, padded by `pad` of its width on both
/// sides; a zero-width range is widened to ±(5 % of |value|, at least 1e-12).
fn linear_range(lo: f64, hi: f64, pad: f64) -> Range<f64> {
    let w = hi - lo;
    if w > 0.0 {
        (lo - pad * w)..(hi + pad * w)
    } else {
        let d = (0.05 * lo.abs()).max(1e-12);
        (lo - d)..(hi + d)
    }
}

/// Logarithmic axis range (values > 0): padded by a factor
/// `(hi/lo)^0.05` (or ×/÷ 2 for a single value).
fn log_range(lo: f64, hi: f64) -> Range<f64> {
    let f = if hi > lo { (hi / lo).powf(0.05) } else { 2.0 };
    (lo / f)..(hi * f)
}

fn draw_err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draws the title into the top strip and returns the rest of the canvas.
fn titled<'a>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
    title: &str,
) -> Result<DrawingArea<SVGBackend<'a>, Shift>, String> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, body) = root.split_vertically(TITLE_HEIGHT);
    let style = TextStyle::from(("sans-serif", 24).into_font()).pos(
        plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        ),
    );
    let (w, h) = top.dim_in_pixel();
    top.draw(&Text::new(
        title.to_string(),
        ((w / 2) as i32, (h / 2) as i32),
        style,
    ))
    .map_err(draw_err)?;
    Ok(body)
}

fn chart_builder<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    b
}

/// Draws mesh, bands, series and legend on an already built chart.
fn draw_line_plot_chart<'a, 'b: 'a, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, Y>>,
    plot: &LinePlot,
    y_range: Range<f64>,
) -> Result<(), String>
where
    Y: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let log_fmt = |v: &f64| format_log_tick(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15));
    if plot.log_y {
        mesh.y_label_formatter(&log_fmt);
    }
    mesh.draw().map_err(draw_err)?;

    let label_style = TextStyle::from(("sans-serif", 16).into_font()).pos(
        plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        ),
    );
    for (k, b) in plot.vertical_bands.iter().enumerate() {
        let fill = band_rgb(k).mix(BAND_OPACITY).filled();
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.x0, y_range.start), (b.x1, y_range.end)],
                fill,
            )))
            .map_err(draw_err)?;
        if !b.label.is_empty() {
            chart
                .plotting_area()
                .draw(&Text::new(
                    b.label.clone(),
                    (0.5 * (b.x0 + b.x1), y_range.end),
                    label_style.clone(),
                ))
                .map_err(draw_err)?;
        }
    }

    let mut any_label = false;
    for (k, s) in plot.series.iter().enumerate() {
        let color = rgb(k);
        let pts = s.x.iter().copied().zip(s.y.iter().copied());
        let ann = match s.style {
            SeriesStyle::Line => {
                let style = color.stroke_width(2);
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(draw_err)?
            }
            SeriesStyle::Points => chart
                .draw_series(pts.map(|p| Circle::new(p, 3, color.filled())))
                .map_err(draw_err)?,
            SeriesStyle::Crosses => chart
                .draw_series(pts.map(|p| Cross::new(p, 4, color.stroke_width(1))))
                .map_err(draw_err)?,
        };
        if !s.label.is_empty() {
            any_label = true;
            let style = s.style;
            ann.label(s.label.as_str())
                .legend(move |(x, y)| legend_glyph(style, color, x, y));
        }
    }
    if any_label {
        let position = if plot.vertical_bands.is_empty() {
            SeriesLabelPosition::UpperRight
        } else {
            // Upper right, but below the band labels.
            let area = chart.plotting_area();
            let font = TextStyle::from(("sans-serif", 12).into_font());
            let text_w = plot
                .series
                .iter()
                .filter_map(|s| area.estimate_text_size(&s.label, &font).ok())
                .map(|(w, _)| w as i32)
                .max()
                .unwrap_or(0);
            // plotters' legend box: text + 30 px glyph area + 2 × 10 px margin.
            let legend_w = text_w + 30 + 20;
            let (pw, _) = area.dim_in_pixel();
            SeriesLabelPosition::Coordinate(pw as i32 - legend_w - 5, 26)
        };
        chart
            .configure_series_labels()
            .position(position)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Tick label on a logarithmic axis: `1e3`, `2.5e-4`, ... (mantissa to
/// three significant digits, trailing zeros dropped).
fn format_log_tick(v: f64) -> String {
    let s = format!("{v:.2e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// Legend symbol of a series style at legend position (x, y) in pixels.
fn legend_glyph<DB: DrawingBackend>(
    style: SeriesStyle,
    color: RGBColor,
    x: i32,
    y: i32,
) -> DynElement<'static, DB, (i32, i32)> {
    match style {
        SeriesStyle::Line => {
            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)).into_dyn()
        }
        SeriesStyle::Points => Circle::new((x + 10, y), 3, color.filled()).into_dyn(),
        SeriesStyle::Crosses => Cross::new((x + 10, y), 4, color.stroke_width(1)).into_dyn(),
    }
}

fn render_line_plot(plot: &LinePlot) -> Result<String, String> {
    let (xlo, xhi) = min_max(
        plot.series
            .iter()
            .flat_map(|s| s.x.iter())
            .chain(plot.vertical_bands.iter().flat_map(|b| [&b.x0, &b.x1])),
    );
    let (ylo, yhi) = min_max(plot.series.iter().flat_map(|s| s.y.iter()));
    let x_range = linear_range(xlo, xhi, 0.0);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (PLOT_WIDTH, PLOT_HEIGHT)).into_drawing_area();
        let body = titled(&root, &plot.title)?;
        let mut builder = chart_builder(&body);
        if plot.log_y {
            let y_range = log_range(ylo, yhi);
            let mut chart = builder
                .build_cartesian_2d(x_range, y_range.clone().log_scale())
                .map_err(draw_err)?;
            draw_line_plot_chart(&mut chart, plot, y_range)?;
        } else {
            let y_range = linear_range(ylo, yhi, 0.05);
            let mut chart = builder
                .build_cartesian_2d(x_range, y_range.clone())
                .map_err(draw_err)?;
            draw_line_plot_chart(&mut chart, plot, y_range)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(buf)
}

/// Writes a general x–y plot as SVG to `path` (atomically).
///
/// Axis ranges: x spans the data and the bands exactly; y spans the data
/// with 5 % padding (a factor (max/min)^0.05 on a logarithmic axis).
pub fn write_line_plot(path: &Path, plot: &LinePlot) -> Result<(), PlotError> {
    validate_line_plot(plot).map_err(|reason| invalid(path, reason))?;
    let svg = render_line_plot(plot).map_err(|message| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    })?;
    write_atomic(path, &svg)
}

/// Writes the force curves of a trial: the sensor (bottom) force — the sum
/// of the vertical bottom multipliers ℓ₁ (thesis 3.1.2, Eq. 3.28) — and the
/// pusher force against time, with the protocol phases as labelled bands.
///
/// * `t` — sample times, s; `bottom_force` — N, same length as `t`;
/// * `pusher_force` — N, same length as `t`, or empty to omit the curve;
/// * `phases` — `(label, t_start, t_end)` in s, `t_start < t_end`.
pub fn write_force_plot(
    path: &Path,
    t: &[f64],
    bottom_force: &[f64],
    pusher_force: &[f64],
    phases: &[(String, f64, f64)],
    title: &str,
) -> Result<(), PlotError> {
    if bottom_force.len() != t.len() {
        return Err(invalid(
            path,
            format!(
                "bottom_force has {} samples but t has {}",
                bottom_force.len(),
                t.len()
            ),
        ));
    }
    if !pusher_force.is_empty() && pusher_force.len() != t.len() {
        return Err(invalid(
            path,
            format!(
                "pusher_force has {} samples but t has {} (give the same number, or none)",
                pusher_force.len(),
                t.len()
            ),
        ));
    }
    let mut series = vec![Series::line(
        "bottom (sensor) force",
        t.to_vec(),
        bottom_force.to_vec(),
    )];
    if !pusher_force.is_empty() {
        series.push(Series::line(
            "pusher force",
            t.to_vec(),
            pusher_force.to_vec(),
        ));
    }
    let plot = LinePlot {
        title: title.to_string(),
        x_label: "time t (s)".into(),
        y_label: "force (N)".into(),
        series,
        vertical_bands: phases
            .iter()
            .map(|(label, x0, x1)| Band {
                label: label.clone(),
                x0: *x0,
                x1: *x1,
            })
            .collect(),
        log_y: false,
    };
    write_line_plot(path, &plot)
}

fn check_points(what: &str, pts: &[[f64; 2]]) -> DataResult<()> {
    if pts.is_empty() {
        return Err(format!("{what} has no points"));
    }
    match pts
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(i) => Err(format!(
            "{what} point {i} = ({}, {}) is not finite",
            pts[i][0], pts[i][1]
        )),
        None => Ok(()),
    }
}

/// Axis ranges with equal scale (same metres per pixel on both axes) for
/// a plotting area of `pw × ph` pixels, covering the box
/// `[xlo, xhi] × [ylo, yhi]` padded by 5 % of its larger side.
fn equal_aspect_ranges(
    (xlo, xhi): (f64, f64),
    (ylo, yhi): (f64, f64),
    (pw, ph): (u32, u32),
) -> (Range<f64>, Range<f64>) {
    let (pw, ph) = (pw.max(1) as f64, ph.max(1) as f64);
    let mut ext = (xhi - xlo).max(yhi - ylo);
    if ext <= 0.0 {
        ext = (0.1 * xlo.abs().max(ylo.abs())).max(1e-3);
    }
    let ext = 1.1 * ext;
    let scale = (ext / pw).max(ext / ph);
    let (cx, cy) = (0.5 * (xlo + xhi), 0.5 * (ylo + yhi));
    let (hx, hy) = (0.5 * scale * pw, 0.5 * scale * ph);
    ((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))
}

/// One drawing layer of an equal-aspect plot, in data coordinates (m).
enum Layer {
    /// Polylines (each a list of points) with a legend entry if `label` is
    /// non-empty.
    Lines {
        label: String,
        color: RGBColor,
        opacity: f64,
        /// Stroke width in pixels.
        width: u32,
        lines: Vec<Vec<(f64, f64)>>,
    },
    /// Filled circles.
    Points {
        label: String,
        color: RGBColor,
        points: Vec<(f64, f64)>,
    },
    /// Crosses.
    Crosses {
        label: String,
        color: RGBColor,
        points: Vec<(f64, f64)>,
    },
}

/// Builds a chart with equal scales covering the box, draws the mesh, the
/// layers in order and the legend.
fn render_equal_aspect(
    title: &str,
    axes: [&str; 2],
    bbox_x: (f64, f64),
    bbox_y: (f64, f64),
    layers: &[Layer],
) -> Result<String, String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (PLOT_WIDTH, PLOT_HEIGHT)).into_drawing_area();
        let body = titled(&root, title)?;
        // First pass: the plotting-area size in pixels for this layout.
        let dims = chart_builder(&body)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .map_err(draw_err)?
            .plotting_area()
            .dim_in_pixel();
        let (xr, yr) = equal_aspect_ranges(bbox_x, bbox_y, dims);
        let mut chart = chart_builder(&body)
            .build_cartesian_2d(xr, yr)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(axes[0])
            .y_desc(axes[1])
            .light_line_style(BLACK.mix(0.05))
            .bold_line_style(BLACK.mix(0.15))
            .draw()
            .map_err(draw_err)?;
        for layer in layers {
            match layer {
                Layer::Lines {
                    label,
                    color,
                    opacity,
                    width,
                    lines,
                } => {
                    let (color, style) = (*color, color.mix(*opacity).stroke_width(*width));
                    let ann = chart
                        .draw_series(lines.iter().map(|l| PathElement::new(l.clone(), style)))
                        .map_err(draw_err)?;
                    if !label.is_empty() {
                        ann.label(label.as_str())
                            .legend(move |(x, y)| legend_glyph(SeriesStyle::Line, color, x, y));
                    }
                }
                Layer::Points {
                    label,
                    color,
                    points,
                } => {
                    let color = *color;
                    let ann = chart
                        .draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))
                        .map_err(draw_err)?;
                    if !label.is_empty() {
                        ann.label(label.as_str())
                            .legend(move |(x, y)| legend_glyph(SeriesStyle::Points, color, x, y));
                    }
                }
                Layer::Crosses {
                    label,
                    color,
                    points,
                } => {
                    let color = *color;
                    let ann = chart
                        .draw_series(
                            points
                                .iter()
                                .map(|&p| Cross::new(p, 4, color.stroke_width(1))),
                        )
                        .map_err(draw_err)?;
                    if !label.is_empty() {
                        ann.label(label.as_str())
                            .legend(move |(x, y)| legend_glyph(SeriesStyle::Crosses, color, x, y));
                    }
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .draw()
            .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    Ok(buf)
}

/// Opacity of the full-mesh wireframes of the first and last shape in
/// [`write_shapes_plot`] (their outlines are drawn opaque).
pub const SHAPE_MESH_OPACITY: f64 = 0.35;
/// Stroke width (pixels) of the shape outlines in [`write_shapes_plot`];
/// mesh edges are 1 pixel wide.
pub const SHAPE_OUTLINE_WIDTH: u32 = 2;

/// Writes several node-position sets of the same triangle mesh (e.g. the
/// shapes of a trial at successive instants) with equal axis scales and a
/// legend, shape `k` in colour `k` of [`SERIES_COLORS`].
///
/// Every shape is drawn as its **boundary outline**: one closed polyline
/// per boundary loop (edges of exactly one triangle), in loop order, its
/// first point repeated at the end. Only the **first and last** shapes are
/// also drawn as full wireframes (each triangle one closed 4-point
/// polyline, at opacity [`SHAPE_MESH_OPACITY`]), so that up to ten shapes
/// of a fine mesh stay readable.
///
/// * `triangles` — node ids of each triangle, all `< n_nodes`;
/// * `shapes` — `(label, node positions in m)`, every set with the same
///   number of nodes.
pub fn write_shapes_plot(
    path: &Path,
    title: &str,
    triangles: &[[usize; 3]],
    shapes: &[(String, Vec<[f64; 2]>)],
) -> Result<(), PlotError> {
    write_shapes_plot_in(path, title, ["x (m)", "y (m)"], triangles, shapes)
}

/// [`write_shapes_plot`] with the axis labels of the plane the coordinates
/// are in (e.g. `["u (m)", "z (m)"]` for a grasp's closing plane).
pub fn write_shapes_plot_in(
    path: &Path,
    title: &str,
    axes: [&str; 2],
    triangles: &[[usize; 3]],
    shapes: &[(String, Vec<[f64; 2]>)],
) -> Result<(), PlotError> {
    let bad = |reason: String| invalid(path, reason);
    if triangles.is_empty() {
        return Err(bad("no triangles".into()));
    }
    if shapes.is_empty() {
        return Err(bad("no shapes".into()));
    }
    let n = shapes[0].1.len();
    for (label, nodes) in shapes {
        if nodes.len() != n {
            return Err(bad(format!(
                "shape '{label}' has {} nodes but shape '{}' has {n}",
                nodes.len(),
                shapes[0].0
            )));
        }
        check_points(&format!("shape '{label}'"), nodes).map_err(bad)?;
    }
    for (k, tri) in triangles.iter().enumerate() {
        if let Some(&id) = tri.iter().find(|&&id| id >= n) {
            return Err(bad(format!(
                "triangle {k} refers to node {id}, but the shapes have {n} nodes"
            )));
        }
    }
    let loops = boundary_loops(triangles);
    let all = || shapes.iter().flat_map(|(_, v)| v.iter());
    let bx = min_max(all().map(|p| &p[0]));
    let by = min_max(all().map(|p| &p[1]));
    let last = shapes.len() - 1;
    let mut layers = Vec::with_capacity(shapes.len() + 2);
    for (k, (_, nodes)) in shapes.iter().enumerate() {
        if k == 0 || k == last {
            layers.push(Layer::Lines {
                label: String::new(),
                color: rgb(k),
                opacity: SHAPE_MESH_OPACITY,
                width: 1,
                lines: triangles
                    .iter()
                    .map(|t| {
                        let p = |i: usize| (nodes[t[i]][0], nodes[t[i]][1]);
                        vec![p(0), p(1), p(2), p(0)]
                    })
                    .collect(),
            });
        }
    }
    for (k, (label, nodes)) in shapes.iter().enumerate() {
        layers.push(Layer::Lines {
            label: label.clone(),
            color: rgb(k),
            opacity: 1.0,
            width: SHAPE_OUTLINE_WIDTH,
            lines: loops
                .iter()
                .map(|l| l.iter().map(|&i| (nodes[i][0], nodes[i][1])).collect())
                .collect(),
        });
    }
    let svg =
        render_equal_aspect(title, axes, bx, by, &layers).map_err(|message| PlotError::Draw {
            path: path.to_path_buf(),
            message,
        })?;
    write_atomic(path, &svg)
}

/// The boundary of a triangle mesh as node loops: the edges that belong to
/// exactly one triangle, chained end to end. Each closed loop lists its
/// nodes in order with the first repeated at the end; at a node where the
/// boundary touches itself (more than two boundary edges) the walk takes
/// the edges in id order, which still covers every boundary edge exactly
/// once. Loops start at their smallest node id and are sorted by it.
pub fn boundary_loops(triangles: &[[usize; 3]]) -> Vec<Vec<usize>> {
    use std::collections::{BTreeMap, BTreeSet};
    let mut count: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut adjacent: BTreeMap<usize, BTreeSet<usize>> = BTreeMap::new();
    for (&(a, b), &c) in &count {
        if c == 1 {
            adjacent.entry(a).or_default().insert(b);
            adjacent.entry(b).or_default().insert(a);
        }
    }
    let mut loops = Vec::new();
    while let Some((&start, _)) = adjacent.iter().find(|(_, nb)| !nb.is_empty()) {
        let mut path = vec![start];
        let mut at = start;
        // Stops at the start (a closed loop) or where the chain ends (an
        // open chain, only for a degenerate boundary).
        while let Some(&next) = adjacent.get(&at).and_then(|nb| nb.first()) {
            for (x, y) in [(at, next), (next, at)] {
                if let Some(nb) = adjacent.get_mut(&x) {
                    nb.remove(&y);
                }
            }
            path.push(next);
            at = next;
            if at == start {
                break;
            }
        }
        loops.push(path);
    }
    loops
}

/// Writes measured marker positions (filled circles) against fitted ones
/// (crosses) with a thin line from each measured marker to its fitted
/// counterpart, one colour per set ([`SERIES_COLORS`] in order), equal axis
/// scales, positions in m. Used to judge shape fits (held / final shape,
/// thesis 5.2, Eqs. 5.1, 5.2).
pub fn write_markers_plot(path: &Path, title: &str, sets: &[MarkerSet]) -> Result<(), PlotError> {
    let bad = |reason: String| invalid(path, reason);
    if sets.is_empty() {
        return Err(bad("no marker sets".into()));
    }
    for s in sets {
        check_points(&format!("marker set '{}' measured", s.label), &s.measured).map_err(bad)?;
        check_points(&format!("marker set '{}' fitted", s.label), &s.fitted).map_err(bad)?;
        if s.measured.len() != s.fitted.len() {
            return Err(bad(format!(
                "marker set '{}' has {} measured but {} fitted markers",
                s.label,
                s.measured.len(),
                s.fitted.len()
            )));
        }
    }
    let all = || {
        sets.iter()
            .flat_map(|s| s.measured.iter().chain(s.fitted.iter()))
    };
    let bx = min_max(all().map(|p| &p[0]));
    let by = min_max(all().map(|p| &p[1]));
    let xy = |p: &[f64; 2]| (p[0], p[1]);
    let mut layers = Vec::with_capacity(3 * sets.len());
    for (k, s) in sets.iter().enumerate() {
        let color = rgb(k);
        layers.push(Layer::Lines {
            label: String::new(),
            color,
            opacity: 0.4,
            width: 1,
            lines: s
                .measured
                .iter()
                .zip(&s.fitted)
                .map(|(m, f)| vec![xy(m), xy(f)])
                .collect(),
        });
        layers.push(Layer::Points {
            label: format!("{} measured", s.label),
            color,
            points: s.measured.iter().map(xy).collect(),
        });
        layers.push(Layer::Crosses {
            label: format!("{} fitted", s.label),
            color,
            points: s.fitted.iter().map(xy).collect(),
        });
    }
    let svg =
        render_equal_aspect(title, ["x (m)", "y (m)"], bx, by, &layers).map_err(|message| {
            PlotError::Draw {
                path: path.to_path_buf(),
                message,
            }
        })?;
    write_atomic(path, &svg)
}

fn invalid(path: &Path, reason: String) -> PlotError {
    PlotError::InvalidData {
        path: path.to_path_buf(),
        reason,
    }
}

/// Writes `contents` to `path` whole or not at all: a new temporary file in
/// the same folder (`.<name>.<pid>.<n>.tmp`) is written, synced and renamed
/// onto `path`; on any failure the temporary file is removed.
fn write_atomic(path: &Path, contents: &str) -> Result<(), PlotError> {
    super::atomic::write_file_atomic(path, contents.as_bytes()).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}
