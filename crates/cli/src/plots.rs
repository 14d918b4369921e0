//! Pictures of a run, as PNG and SVG, drawn from its log.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use omnitrack_sim::Log;
use plotters::coord::Shift;
use plotters::prelude::*;

/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`), compiled in so plots need no system fonts.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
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

/// One line of a plot.
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Dashed (desired values, limits) or solid.
    pub dashed: bool,
    /// Index into the palette.
    pub color: usize,
}

/// A 2-D line plot.
pub struct Plot {
    /// File stem, e.g. `path`.
    pub stem: String,
    /// Title above the plot.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: String,
    /// Y axis label, with unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Same scale on both axes (an X–Y path).
    pub equal_aspect: bool,
    /// Vertical marks at these x values, with a legend text (the first obstacle contact).
    pub marks: Vec<(f64, String)>,
}

/// A tick label: as many decimals as the axis span needs, and never `-0`.
pub fn tick(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 { (2.0 - span.log10().floor()).clamp(0.0, 9.0) as usize } else { 3 };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') { s.trim_start_matches('-').to_string() } else { s }
}

/// The corner of the plot area with the fewest data points in it, for the legend.
fn legend_corner(plot: &Plot, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    // the legend box covers about a third of the width and (per entry) a twelfth of the height
    let entries = plot.series.iter().filter(|s| !s.name.is_empty()).count().max(1) as f64;
    let (w, h) = (0.35 * (x1 - x0), (0.06 * entries + 0.04).min(0.6) * (y1 - y0));
    let corners = [
        (SeriesLabelPosition::UpperRight, x1 - w, x1, y1 - h, y1),
        (SeriesLabelPosition::UpperLeft, x0, x0 + w, y1 - h, y1),
        (SeriesLabelPosition::LowerRight, x1 - w, x1, y0, y0 + h),
        (SeriesLabelPosition::LowerLeft, x0, x0 + w, y0, y0 + h),
    ];
    let count = |&(_, ax, bx, ay, by): &(SeriesLabelPosition, f64, f64, f64, f64)| {
        plot.series.iter().flat_map(|s| &s.points).filter(|(x, y)| *x >= ax && *x <= bx && *y >= ay && *y <= by).count()
    };
    // the first corner with the fewest points: upper right when it is as clear as any
    let best = corners.iter().min_by_key(|c| count(c)).map(|c| c.0.clone());
    best.unwrap_or(SeriesLabelPosition::UpperRight)
}

fn bounds(plot: &Plot) -> ((f64, f64), (f64, f64)) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = xr;
    for s in &plot.series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                xr = (xr.0.min(x), xr.1.max(x));
                yr = (yr.0.min(y), yr.1.max(y));
            }
        }
    }
    let pad = |r: (f64, f64)| {
        if !r.0.is_finite() {
            return (-1.0, 1.0);
        }
        // past ±1e300 the span overflows and the axis's ticks never end: no plot shows more
        let r = (r.0.clamp(-1e300, 1e300), r.1.clamp(-1e300, 1e300));
        let span = (r.1 - r.0).max(1e-9 * r.0.abs().max(r.1.abs())).max(1e-12);
        (r.0 - 0.05 * span, r.1 + 0.05 * span)
    };
    let (mut xr, mut yr) = (pad(xr), pad(yr));
    if plot.equal_aspect {
        let half = 0.5 * (xr.1 - xr.0).max(yr.1 - yr.0);
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        xr = (cx - half, cx + half);
        yr = (cy - half, cy + half);
    }
    (xr, yr)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, plot: &Plot) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing {}: {err}", plot.stem);
    root.fill(&WHITE).map_err(e)?;
    let ((x0, x1), (y0, y1)) = bounds(plot);
    let mut chart = ChartBuilder::on(&root)
        .caption(&plot.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    chart
        .configure_mesh()
        .x_label_formatter(&|v| tick(*v, xs))
        .y_label_formatter(&|v| tick(*v, ys))
        .x_desc(&plot.x_label)
        .y_desc(&plot.y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    for s in &plot.series {
        let color = PALETTE[s.color % PALETTE.len()];
        let style = color.stroke_width(2);
        let pts = s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite());
        let anno = if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 8, 5, style)).map_err(e)?
        } else {
            chart.draw_series(LineSeries::new(pts, style)).map_err(e)?
        };
        if !s.name.is_empty() {
            anno.label(s.name.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)));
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
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(legend_corner(plot, (x0, x1), (y0, y1)))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// Writes `plot` as `DIR/stem.png` and `DIR/stem.svg`; returns both paths.
pub fn write(plot: &Plot, dir: &Path) -> Result<(PathBuf, PathBuf)> {
    register_font();
    let size = if plot.equal_aspect { (760, 760) } else { (960, 560) };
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

fn col(log: &Log, name: &str) -> Result<Vec<f64>> {
    log.column(name).ok_or_else(|| anyhow!("the log has no column `{name}`"))
}

/// Values in thousandths (m to mm, rad to mrad): errors read as people write them.
fn milli(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x * 1e3).collect()
}

fn against(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    t.iter().copied().zip(v.iter().copied()).collect()
}

/// The standard plots of a run: velocity errors (cf. the paper's Fig. 5(a)), the X–Y path
/// (Fig. 5(b)), tracking errors and voltages.
pub fn standard(log: &Log, scenario: &str, wheels: usize, limit_v: f64) -> Result<Vec<Plot>> {
    let t = col(log, "t")?;
    let diff = |a: &str, b: &str| -> Result<Vec<f64>> { Ok(col(log, a)?.iter().zip(col(log, b)?).map(|(x, y)| x - y).collect()) };
    let mut plots = Vec::new();
    plots.push(Plot {
        stem: "velocity_errors".into(),
        title: format!("{scenario}: velocity errors, body frame{}", if scenario.starts_with("fig5") { " (cf. Fig. 5a)" } else { "" }),
        x_label: "time t (s)".into(),
        y_label: "V - V_d  (m/s; rad/s for omega)".into(),
        series: vec![
            Series { name: "V_x - V_x,d (m/s)".into(), points: against(&t, &diff("vx", "vx_d")?), dashed: false, color: 0 },
            Series { name: "V_y - V_y,d (m/s)".into(), points: against(&t, &diff("vy", "vy_d")?), dashed: false, color: 1 },
            Series { name: "omega - omega_d (rad/s)".into(), points: against(&t, &diff("omega", "omega_d")?), dashed: false, color: 2 },
        ],
        equal_aspect: false,
        marks: vec![],
    });
    plots.push(Plot {
        stem: "path".into(),
        title: format!("{scenario}: path in the X-Y plane{}", if scenario.starts_with("fig5") { " (cf. Fig. 5b)" } else { "" }),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        series: vec![
            Series { name: "robot".into(), points: against(&col(log, "x")?, &col(log, "y")?), dashed: false, color: 0 },
            Series { name: "desired".into(), points: against(&col(log, "x_d")?, &col(log, "y_d")?), dashed: true, color: 1 },
        ],
        equal_aspect: true,
        marks: vec![],
    });
    plots.push(Plot {
        stem: "tracking_errors".into(),
        title: format!("{scenario}: tracking error e = X - X_d, world frame"),
        x_label: "time t (s)".into(),
        y_label: "error (mm; mrad for theta)".into(),
        series: vec![
            Series { name: "e_x (mm)".into(), points: against(&t, &milli(&col(log, "ex")?)), dashed: false, color: 0 },
            Series { name: "e_y (mm)".into(), points: against(&t, &milli(&col(log, "ey")?)), dashed: false, color: 1 },
            Series { name: "e_theta (mrad)".into(), points: against(&t, &milli(&col(log, "etheta")?)), dashed: false, color: 2 },
        ],
        equal_aspect: false,
        marks: vec![],
    });
    let mut series: Vec<Series> = (1..=wheels)
        .map(|i| Ok(Series { name: format!("u{i}"), points: against(&t, &col(log, &format!("u{i}"))?), dashed: false, color: i - 1 }))
        .collect::<Result<_>>()?;
    // a limit far past any supply (1e307 V) is drawn as none: it would flatten the voltages
    if limit_v.is_finite() && limit_v <= 1e6 {
        let (a, b) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0));
        series.push(Series { name: format!("+/-{limit_v} V limit"), points: vec![(a, limit_v), (b, limit_v)], dashed: true, color: 7 });
        series.push(Series { name: String::new(), points: vec![(a, -limit_v), (b, -limit_v)], dashed: true, color: 7 });
    }
    plots.push(Plot {
        stem: "voltages".into(),
        title: format!("{scenario}: motor voltages"),
        x_label: "time t (s)".into(),
        y_label: "armature voltage u (V)".into(),
        series,
        equal_aspect: false,
        marks: vec![],
    });
    if log.column("x_hat").is_some() {
        plots.push(Plot {
            stem: "estimate_error".into(),
            title: format!("{scenario}: estimate minus truth, world frame"),
            x_label: "time t (s)".into(),
            y_label: "estimate error (mm; mrad for theta)".into(),
            series: vec![
                Series { name: "x_hat - x (mm)".into(), points: against(&t, &milli(&diff("x_hat", "x")?)), dashed: false, color: 0 },
                Series { name: "y_hat - y (mm)".into(), points: against(&t, &milli(&diff("y_hat", "y")?)), dashed: false, color: 1 },
                Series {
                    name: "theta_hat - theta (mrad)".into(),
                    points: against(&t, &milli(&diff("theta_hat", "theta")?)),
                    dashed: false,
                    color: 2,
                },
            ],
            equal_aspect: false,
            marks: vec![],
        });
        plots.push(Plot {
            stem: "slip_signal".into(),
            title: format!("{scenario}: odometry slip signal (least-squares residual)"),
            x_label: "time t (s)".into(),
            y_label: "residual |V_w - J J+ V_w| (m/s)".into(),
            series: vec![Series { name: "slip signal".into(), points: against(&t, &col(log, "slip_signal")?), dashed: false, color: 0 }],
            equal_aspect: false,
            marks: vec![],
        });
    }
    if log.column("slip1").is_some() {
        let per_wheel = |prefix: &str| -> Result<Vec<Series>> {
            (1..=wheels)
                .map(|i| {
                    Ok(Series {
                        name: format!("wheel {i}"),
                        points: against(&t, &col(log, &format!("{prefix}{i}"))?),
                        dashed: false,
                        color: i - 1,
                    })
                })
                .collect()
        };
        for (stem, title, label, prefix) in [
            ("wheel_slip", "longitudinal slip s = v_d - R w", "slip s (m/s)", "slip"),
            ("traction_use", "traction use |f| / (mu N)", "traction use (1 = at the friction limit)", "traction_use"),
            ("wheel_loads", "normal loads", "normal load N (N)", "load"),
        ] {
            plots.push(Plot {
                stem: stem.into(),
                title: format!("{scenario}: {title}"),
                x_label: "time t (s)".into(),
                y_label: label.into(),
                series: per_wheel(prefix)?,
                equal_aspect: false,
                marks: vec![],
            });
        }
    }
    // where a wheel first meets an obstacle, on every plot against time
    if let Some(t_hit) = omnitrack_sim::first_obstacle_contact(log, wheels) {
        for p in plots.iter_mut().filter(|p| p.x_label.starts_with("time")) {
            p.marks.push((t_hit, format!("a wheel meets the obstacle ({t_hit:.3} s)")));
        }
    }
    Ok(plots)
}

/// Several runs of one experiment side by side: x(t), y(t) and heading (cf. the paper's
/// Fig. 7), the desired values dashed.
pub fn comparison(runs: &[(String, &Log)], scenario: &str) -> Result<Vec<Plot>> {
    let mut plots = Vec::new();
    for (stem, what, col_name, desired, unit) in [
        ("x_t", "x position", "x", "x_d", "m"),
        ("y_t", "y position (lateral)", "y", "y_d", "m"),
        ("heading_t", "heading", "theta", "theta_d", "rad"),
    ] {
        let mut series = Vec::new();
        for (k, (label, log)) in runs.iter().enumerate() {
            let t = col(log, "t")?;
            series.push(Series { name: label.clone(), points: against(&t, &col(log, col_name)?), dashed: false, color: k });
        }
        if let Some((_, log)) = runs.first() {
            let t = col(log, "t")?;
            series.push(Series { name: "desired".into(), points: against(&t, &col(log, desired)?), dashed: true, color: 7 });
        }
        plots.push(Plot {
            stem: stem.into(),
            title: format!("{scenario}: {what}"),
            x_label: "time t (s)".into(),
            y_label: format!("{col_name} ({unit})"),
            series,
            equal_aspect: false,
            marks: vec![],
        });
    }
    Ok(plots)
}
