//! Pictures as PNG and SVG: lines, limits, dots, bars, log and categorical axes (`run`: the
//! standard plots of a run, drawn from its log).

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

mod run;
pub use run::{comparison, standard};

/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`), compiled in so plots need no system fonts.
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // the bytes are a valid TrueType font, checked by the tests
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Stroke {
    /// A solid line.
    #[default]
    Solid,
    /// A dashed line (desired values, limits).
    Dashed,
    /// A dot at each point, no line (a scatter of runs).
    Markers,
    /// A solid line with a dot at each point (a few measured settings).
    SolidMarkers,
    /// A bar from 0 to each point, centred on its x, `width` wide (a histogram).
    Bars {
        /// Width of each bar, in x units; on a log x axis, in decades.
        width: f64,
    },
}

/// One series of a plot.
pub struct Series {
    /// Legend text; empty for none.
    pub name: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub stroke: Stroke,
    /// Index into the palette.
    pub color: usize,
}

impl Series {
    /// A solid line.
    pub fn solid(name: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series { name: name.into(), points, stroke: Stroke::Solid, color }
    }

    /// A dashed line.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series { name: name.into(), points, stroke: Stroke::Dashed, color }
    }
}

/// A 2-D plot.
#[derive(Default)]
pub struct Plot {
    /// File stem, e.g. `path`.
    pub stem: String,
    /// Title above the plot.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: String,
    /// Y axis label, with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// Same scale on both axes (an X–Y path).
    pub equal_aspect: bool,
    /// Vertical marks at these x values, with a legend text (the first obstacle contact).
    pub marks: Vec<(f64, String)>,
    /// A logarithmic x axis (points with x ≤ 0 are left out).
    pub log_x: bool,
    /// A logarithmic y axis (points with y ≤ 0 are left out).
    pub log_y: bool,
    /// Names for y = 0, 1, 2, …: a categorical y axis (one row per variation), labelled by
    /// name; the plot grows to give each row 28 px.
    pub y_categories: Vec<String>,
}

/// A tick label: as many decimals as the axis span needs, and never `-0`.
pub fn tick(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 { (2.0 - span.log10().floor()).clamp(0.0, 9.0) as usize } else { 3 };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { s.trim_start_matches('-').to_string() } else { s }
}

/// A tick label on a logarithmic axis: the value with at most 3 significant figures, plain
/// between 0.001 and 10⁶, as `1e-5` beyond.
pub fn log_tick(v: f64) -> String {
    if v.is_nan() || v <= 0.0 || v.is_infinite() {
        return String::new();
    }
    if !(1e-3..1e6).contains(&v) {
        let e = v.log10().floor();
        let m = v / 10f64.powf(e);
        return if (m - 1.0).abs() < 1e-6 { format!("1e{e}") } else { format!("{m:.1}e{e}") };
    }
    let decimals = (2.0 - v.log10().floor()).clamp(0.0, 5.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// The labelled entries a legend would have: none is drawn for fewer than two.
fn legend_entries(plot: &Plot) -> usize {
    plot.series.iter().filter(|s| !s.name.is_empty()).count() + plot.marks.len()
}

/// The corner of the plot area with the fewest data points in it, for the legend.
fn legend_corner(plot: &Plot, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    // positions in the axes' own scale (a log axis by its logarithm)
    let (fx, fy) = (axis_fn(plot.log_x), axis_fn(plot.log_y));
    let (x0, x1, y0, y1) = (fx(x0), fx(x1), fy(y0), fy(y1));
    // the legend box covers about a third of the width and (per entry) a twelfth of the height
    let entries = legend_entries(plot).max(1) as f64;
    let (w, h) = (0.35 * (x1 - x0), (0.06 * entries + 0.04).min(0.6) * (y1 - y0));
    let corners = [
        (SeriesLabelPosition::UpperRight, x1 - w, x1, y1 - h, y1),
        (SeriesLabelPosition::UpperLeft, x0, x0 + w, y1 - h, y1),
        (SeriesLabelPosition::LowerRight, x1 - w, x1, y0, y0 + h),
        (SeriesLabelPosition::LowerLeft, x0, x0 + w, y0, y0 + h),
    ];
    let count = |&(_, ax, bx, ay, by): &(SeriesLabelPosition, f64, f64, f64, f64)| {
        plot.series
            .iter()
            .flat_map(|s| &s.points)
            .map(|&(x, y)| (fx(x), fy(y)))
            .filter(|(x, y)| *x >= ax && *x <= bx && *y >= ay && *y <= by)
            .count()
    };
    // the first corner with the fewest points: upper right when it is as clear as any
    let best = corners.iter().min_by_key(|c| count(c)).map(|c| c.0.clone());
    best.unwrap_or(SeriesLabelPosition::UpperRight)
}

/// An axis's position function: the value, or its logarithm on a log axis.
fn axis_fn(log: bool) -> fn(f64) -> f64 {
    if log { |v: f64| if v > 0.0 { v.log10() } else { f64::NEG_INFINITY } } else { |v: f64| v }
}

/// Whether a point can be drawn on `plot`'s axes.
fn drawable(plot: &Plot, (x, y): (f64, f64)) -> bool {
    x.is_finite() && y.is_finite() && (!plot.log_x || x > 0.0) && (!plot.log_y || y > 0.0)
}

fn bounds(plot: &Plot) -> ((f64, f64), (f64, f64)) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = xr;
    for s in &plot.series {
        for &(x, y) in &s.points {
            if drawable(plot, (x, y)) {
                // a bar spans its width and reaches down to 0
                let (xa, xb) = bar_span(plot, s.stroke, x);
                xr = (xr.0.min(xa), xr.1.max(xb));
                yr = (yr.0.min(y), yr.1.max(y));
                if matches!(s.stroke, Stroke::Bars { .. }) && !plot.log_y {
                    yr = (yr.0.min(0.0), yr.1.max(0.0));
                }
            }
        }
    }
    let pad = |r: (f64, f64), log: bool| {
        if !r.0.is_finite() {
            return if log { (0.1, 10.0) } else { (-1.0, 1.0) };
        }
        if log {
            // a twentieth of a decade either side, and at least one decade in all
            let (a, b) = (r.0.log10(), r.1.log10());
            let (a, b) = if b - a < 1.0 { (0.5 * (a + b) - 0.5, 0.5 * (a + b) + 0.5) } else { (a, b) };
            let span = b - a;
            return (10f64.powf(a - 0.05 * span), 10f64.powf(b + 0.05 * span));
        }
        // past ±1e300 the span overflows and the axis's ticks never end: no plot shows more
        let r = (r.0.clamp(-1e300, 1e300), r.1.clamp(-1e300, 1e300));
        let span = (r.1 - r.0).max(1e-9 * r.0.abs().max(r.1.abs())).max(1e-12);
        (r.0 - 0.05 * span, r.1 + 0.05 * span)
    };
    let (mut xr, mut yr) = (pad(xr, plot.log_x), pad(yr, plot.log_y));
    if !plot.y_categories.is_empty() {
        yr = (-0.6, plot.y_categories.len() as f64 - 0.4);
    }
    if plot.equal_aspect && !plot.log_x && !plot.log_y {
        let half = 0.5 * (xr.1 - xr.0).max(yr.1 - yr.0);
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        xr = (cx - half, cx + half);
        yr = (cy - half, cy + half);
    }
    (xr, yr)
}

/// Room for the y axis's labels: a category's name is wider than a number.
fn y_label_width(plot: &Plot) -> u32 {
    let longest = plot.y_categories.iter().map(|c| c.chars().count()).max().unwrap_or(0) as u32;
    if longest == 0 { 72 } else { 24 + 8 * longest }
}

/// The picture's size in pixels.
fn size(plot: &Plot) -> (u32, u32) {
    if plot.equal_aspect {
        (760, 760)
    } else if !plot.y_categories.is_empty() {
        (960, (140 + 28 * plot.y_categories.len() as u32).max(400))
    } else {
        (960, 560)
    }
}

/// The x extent of a point: its bar's edges for a bar, else the point.
fn bar_span(plot: &Plot, stroke: Stroke, x: f64) -> (f64, f64) {
    match stroke {
        Stroke::Bars { width } if plot.log_x => (x * 10f64.powf(-0.5 * width), x * 10f64.powf(0.5 * width)),
        Stroke::Bars { width } => (x - 0.5 * width, x + 0.5 * width),
        _ => (x, x),
    }
}

/// A polyline split where it turns back on itself (by more than 100° in the picture, at
/// `(sx, sy)` pixels per unit), so that the thick line's mitred corners do not draw spikes
/// past the data (a voltage use of 0.99 drawn up to 1.03).
pub fn pieces(points: &[(f64, f64)], (sx, sy): (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for &p in points {
        if let [.., a, b] = cur[..] {
            let (u, v) = (((b.0 - a.0) * sx, (b.1 - a.1) * sy), ((p.0 - b.0) * sx, (p.1 - b.1) * sy));
            let (nu, nv) = ((u.0 * u.0 + u.1 * u.1).sqrt(), (v.0 * v.0 + v.1 * v.1).sqrt());
            // cos of the turn below cos 100°
            if nu > 0.0 && nv > 0.0 && (u.0 * v.0 + u.1 * v.1) < -0.17 * nu * nv {
                out.push(std::mem::replace(&mut cur, vec![b]));
            }
        }
        cur.push(p);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, plot: &Plot) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let ((x0, x1), (y0, y1)) = bounds(plot);
    match (plot.log_x, plot.log_y) {
        (false, false) => draw_on(root, plot, x0..x1, y0..y1),
        (true, false) => draw_on(root, plot, (x0..x1).log_scale(), y0..y1),
        (false, true) => draw_on(root, plot, x0..x1, (y0..y1).log_scale()),
        (true, true) => draw_on(root, plot, (x0..x1).log_scale(), (y0..y1).log_scale()),
    }
}

fn draw_on<DB: DrawingBackend, XR, YR>(root: DrawingArea<DB, Shift>, plot: &Plot, xr: XR, yr: YR) -> Result<()>
where
    DB::ErrorType: 'static,
    XR: AsRangedCoord<Value = f64>,
    YR: AsRangedCoord<Value = f64>,
    XR::CoordDescType: ValueFormatter<f64>,
    YR::CoordDescType: ValueFormatter<f64>,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing {}: {err}", plot.stem);
    root.fill(&WHITE).map_err(e)?;
    let ((x0, x1), (y0, y1)) = bounds(plot);
    let (w, h) = root.dim_in_pixel();
    let mut chart = ChartBuilder::on(&root)
        .caption(&plot.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(y_label_width(plot))
        .build_cartesian_2d(xr, yr)
        .map_err(e)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let (log_x, log_y) = (plot.log_x, plot.log_y);
    let fx = move |v: &f64| if log_x { log_tick(*v) } else { tick(*v, xs) };
    let cats = &plot.y_categories;
    let fy = move |v: &f64| {
        if !cats.is_empty() {
            let k = v.round();
            return if (v - k).abs() < 1e-6 && k >= 0.0 { cats.get(k as usize).cloned().unwrap_or_default() } else { String::new() };
        }
        if log_y { log_tick(*v) } else { tick(*v, ys) }
    };
    let rows = if cats.is_empty() { 10 } else { cats.len() + 1 };
    chart
        .configure_mesh()
        .y_labels(rows)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    // pixels per data unit, in the axes' own scale, for the corner test
    let (fxa, fya) = (axis_fn(log_x), axis_fn(log_y));
    let scale = (w as f64 / (fxa(x1) - fxa(x0)).max(1e-300), h as f64 / (fya(y1) - fya(y0)).max(1e-300));
    for s in &plot.series {
        let color = PALETTE[s.color % PALETTE.len()];
        let style = color.stroke_width(2);
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|&p| drawable(plot, p)).collect();
        let lined: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (fxa(x), fya(y))).collect();
        let anno = match s.stroke {
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, style)).map_err(e)?,
            Stroke::Solid | Stroke::SolidMarkers => {
                let mut parts = pieces(&lined, scale).into_iter().map(|part| {
                    let back: Vec<(f64, f64)> = part
                        .into_iter()
                        .map(|(x, y)| (if log_x { 10f64.powf(x) } else { x }, if log_y { 10f64.powf(y) } else { y }))
                        .collect();
                    PathElement::new(back, style)
                });
                // the first piece last: its annotation carries the legend entry
                let first = parts.next();
                chart.draw_series(parts).map_err(e)?;
                if s.stroke == Stroke::SolidMarkers {
                    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled()))).map_err(e)?;
                }
                chart.draw_series(first).map_err(e)?
            }
            Stroke::Markers => chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.mix(0.7).filled()))).map_err(e)?,
            Stroke::Bars { .. } => {
                let base = if log_y { y0 } else { 0.0 };
                chart
                    .draw_series(pts.iter().map(|&(x, y)| {
                        let (a, b) = bar_span(plot, s.stroke, x);
                        Rectangle::new([(a, base), (b, y)], color.mix(0.75).filled())
                    }))
                    .map_err(e)?
            }
        };
        if !s.name.is_empty() {
            let marker = s.stroke;
            anno.label(s.name.as_str()).legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                match marker {
                    Stroke::Markers => Circle::new((x + 11, y), 4, color.filled()).into_dyn(),
                    Stroke::Bars { .. } => Rectangle::new([(x, y - 5), (x + 22, y + 5)], color.mix(0.75).filled()).into_dyn(),
                    _ => PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)).into_dyn(),
                }
            });
        }
    }
    for (x, label) in &plot.marks {
        let grey = RGBColor(90, 90, 90);
        let style = grey.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new([(*x, y0), (*x, y1)], 4, 4, style))
            .map_err(e)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], grey.stroke_width(1)));
    }
    // a legend only where it tells series apart (or names a mark)
    if legend_entries(plot) >= 2 || !plot.marks.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(legend_corner(plot, (x0, x1), (y0, y1)))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Writes `plot` as `DIR/stem.png` and `DIR/stem.svg`; returns both paths.
pub fn write(plot: &Plot, dir: &Path) -> Result<(PathBuf, PathBuf)> {
    register_font();
    let size = size(plot);
    let png = dir.join(format!("{}.png", plot.stem));
    let svg = dir.join(format!("{}.svg", plot.stem));
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    draw(BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(), plot).with_context(|| format!("drawing {}", png.display()))?;
    write_png(&png, size, &rgb).with_context(|| format!("writing {}", png.display()))?;
    draw(SVGBackend::new(&svg, size).into_drawing_area(), plot).with_context(|| format!("writing {}", svg.display()))?;
    Ok((png, svg))
}

/// An 8-bit RGB image as a PNG file.
fn write_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}
