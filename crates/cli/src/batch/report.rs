//! A batch's pictures and its report: each figure's CDF and histogram, each figure against
//! each varied key, and `report.html` with the percentiles in words and units.

use std::fmt::Write as _;

use serde_json::Value;

use super::{PERCENTILES, Table, percentile};
use crate::plots::{Plot, Series, Stroke};

/// The figures plotted: tracking and effort, and the obstacle's when there is one.
const PLOTTED: [&str; 6] = [
    "rms_position_error_m",
    "max_position_error_m",
    "final_position_error_m",
    "peak_voltage_v",
    "saturated_fraction",
    "after_obstacle.peak_lateral_deviation_m",
];

/// A figure's values as the report shows them: its words and unit, and the values scaled
/// from SI (m to mm, fractions to %).
fn shown(name: &str, v: &[f64]) -> (String, Vec<f64>) {
    let (words, unit, factor) = crate::report::unit_of(name);
    let label = if unit.is_empty() { words } else { format!("{words} ({unit})") };
    (label, v.iter().map(|x| x * factor).collect())
}

/// Whether values spread over more than three decades, all positive: drawn on a log axis.
fn spans_decades(v: &[f64]) -> bool {
    let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    lo > 0.0 && hi / lo > 1e3
}

/// At most this many points of a scatter or a CDF are drawn (the SVG stays small).
const MAX_POINTS: usize = 2000;

/// For each plotted figure that varies: its empirical CDF, its histogram as bars and, for
/// each varied key, the figure against the key (each run a dot, the median a line).
pub fn plots(table: &Table, scenario: &str) -> Vec<Plot> {
    let mut out = Vec::new();
    for (i, name) in table.figures.iter().enumerate() {
        if !PLOTTED.contains(&name.as_str()) {
            continue;
        }
        let (label, mut v) = shown(name, &table.column(i));
        if v.is_empty() {
            continue;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        // a constant is a number in the table, not a plot
        if v[n - 1] - v[0] <= 1e-12 * v[0].abs().max(v[n - 1].abs()) {
            continue;
        }
        let log = spans_decades(&v);
        let stem = name.replace('.', "_");
        let (words, _, _) = crate::report::unit_of(name);
        let step = n.div_ceil(MAX_POINTS);
        let cdf: Vec<(f64, f64)> = v
            .iter()
            .enumerate()
            .filter(|(k, _)| k % step == 0 || *k == n - 1)
            .flat_map(|(k, &x)| [(x, k as f64 / n as f64), (x, (k + 1) as f64 / n as f64)])
            .collect();
        out.push(Plot {
            stem: format!("cdf_{stem}"),
            title: format!("{scenario}: {words}, {n} runs"),
            x_label: label.clone(),
            y_label: "fraction of runs at or below".into(),
            series: vec![Series::solid(String::new(), cdf, 0)],
            marks: vec![(percentile(&v, 50.0), "median".into()), (percentile(&v, 95.0), "95th percentile".into())],
            log_x: log,
            ..Default::default()
        });
        let bins = ((n as f64).sqrt().ceil() as usize).clamp(5, 50);
        // on a log axis the bins are equal in the logarithm
        type Map = fn(f64) -> f64;
        let (to, from): (Map, Map) = if log { (f64::log10, |x| 10f64.powf(x)) } else { (|x| x, |x| x) };
        let (lo, hi) = (to(v[0]), to(v[n - 1]));
        let width = (hi - lo) / bins as f64;
        let mut counts = vec![0usize; bins];
        for &x in &v {
            counts[(((to(x) - lo) / width) as usize).min(bins - 1)] += 1;
        }
        let bars = counts.iter().enumerate().map(|(b, &c)| (from(lo + (b as f64 + 0.5) * width), c as f64)).collect();
        out.push(Plot {
            stem: format!("hist_{stem}"),
            title: format!("{scenario}: {words}, {n} runs in {bins} bins"),
            x_label: label.clone(),
            y_label: "runs".into(),
            series: vec![Series { name: String::new(), points: bars, stroke: Stroke::Bars { width: 0.92 * width }, color: 0 }],
            log_x: log,
            ..Default::default()
        });
        for j in 0..table.keys.len() {
            out.push(against_key(table, i, j, scenario, &label, log));
        }
    }
    out
}

/// The distinct values of a column, sorted.
fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut xs: Vec<f64> = v.collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    xs
}

/// The median of `pts`' y over each x of a sweep (at most 20 values), or over 20 equal bins
/// of x.
fn median_line(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let median = |sel: &dyn Fn(f64) -> bool| {
        let mut ys: Vec<f64> = pts.iter().filter(|p| sel(p.0)).map(|p| p.1).collect();
        ys.sort_by(f64::total_cmp);
        (!ys.is_empty()).then(|| percentile(&ys, 50.0))
    };
    let xs = distinct(pts.iter().map(|p| p.0));
    if xs.len() <= 20 {
        return xs.iter().filter_map(|&x| median(&|k| k == x).map(|m| (x, m))).collect();
    }
    let (lo, hi) = (xs[0], xs[xs.len() - 1]);
    let w = (hi - lo) / 20.0;
    (0..20)
        .filter_map(|b| {
            let (a, z) = (lo + b as f64 * w, lo + (b + 1) as f64 * w);
            median(&|k| k >= a && (k < z || (b == 19 && k <= z))).map(|m| (0.5 * (a + z), m))
        })
        .collect()
}

/// Figure `i` against varied key `j`: each run a dot (at most [`MAX_POINTS`] of them) and
/// the median as a line; when another key is swept over a few values (at most 8), one colour
/// per value, so that a sweep does not read as scatter.
fn against_key(table: &Table, i: usize, j: usize, scenario: &str, label: &str, log_y: bool) -> Plot {
    let (words, _, factor) = crate::report::unit_of(&table.figures[i]);
    let key = &table.keys[j];
    let done: Vec<&(Vec<f64>, Vec<f64>, String)> = table.rows.iter().filter(|r| r.2.is_empty() && r.1[i].is_finite()).collect();
    let group = (0..table.keys.len()).find(|&g| g != j && (2..=8).contains(&distinct(done.iter().map(|r| r.0[g])).len()));
    let groups: Vec<Option<f64>> = match group {
        Some(g) => distinct(done.iter().map(|r| r.0[g])).into_iter().map(Some).collect(),
        None => vec![None],
    };
    let step = done.len().div_ceil(MAX_POINTS).max(1);
    let mut series = Vec::new();
    for (c, value) in groups.iter().enumerate() {
        let pts: Vec<(f64, f64)> = done
            .iter()
            .filter(|r| match (group, value) {
                (Some(g), Some(v)) => r.0[g] == *v,
                _ => true,
            })
            .map(|r| (r.0[j], r.1[i] * factor))
            .collect();
        let name = match (group, value) {
            (Some(g), Some(v)) => format!("{} = {}", table.keys[g], crate::report::sig4(*v)),
            _ => "each run".into(),
        };
        series.push(Series { name, points: pts.iter().copied().step_by(step).collect(), stroke: Stroke::Markers, color: c });
        let median = if group.is_some() { String::new() } else { "median".into() };
        series.push(Series {
            name: median,
            points: median_line(&pts),
            stroke: Stroke::SolidMarkers,
            color: if group.is_some() { c } else { 1 },
        });
    }
    let shown = if step > 1 { format!(" (every {step}th of {} runs drawn)", done.len()) } else { String::new() };
    let by = group.map(|g| format!(", by {}; lines: medians", table.keys[g])).unwrap_or_default();
    Plot {
        stem: format!("{}_vs_{}", table.figures[i].replace('.', "_"), key.replace(['.', '[', ']'], "_")),
        title: format!("{scenario}: {words} against {key}{by}{shown}"),
        x_label: key.clone(),
        y_label: label.to_string(),
        series,
        log_y,
        ..Default::default()
    }
}

pub(super) fn report_html(name: &str, table: &Table, stats: &Value, pictures: &[(String, String)]) -> String {
    use crate::report::{sig4, unit_of};
    let esc = |t: &str| t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let failed = stats["failed"].as_u64().unwrap_or(0);
    let mut h = format!(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{name}: batch</title>\
         <style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse}}td,th{{padding:3px 10px;text-align:right;border-bottom:1px solid #ddd}}\
         td:first-child,th:first-child{{text-align:left}}img{{max-width:100%;height:auto}}</style></head><body>\
         <h1>{name}: {} runs</h1><p>Varied: {}. {failed} failed{}. All figures in <a href=\"statistics.json\">statistics.json</a>, \
         each run in <a href=\"runs.csv\">runs.csv</a>.</p>\n<table><tr><th>figure</th>",
        table.rows.len(),
        table.keys.iter().map(|k| format!("<code>{}</code>", esc(k))).collect::<Vec<_>>().join(", "),
        if failed > 0 { " (the <code>error</code> column of runs.csv says why)" } else { "" }
    );
    for (k, _) in PERCENTILES {
        let _ = write!(
            h,
            "<th>{}</th>",
            match k {
                "min" => "min".to_string(),
                "max" => "max".to_string(),
                p => format!("{}th pct", &p[1..]),
            }
        );
    }
    h.push_str("</tr>\n");
    let mut constants = Vec::new();
    for f in &table.figures {
        let s = &stats["figures"][f];
        let (words, unit, factor) = unit_of(f);
        let label = if unit.is_empty() { esc(&words) } else { format!("{} ({unit})", esc(&words)) };
        // below a nanometre, a nanoradian: round-off, shown as 0 (as in a run's report)
        let at = |k: &str| {
            let x = s[k].as_f64().unwrap_or(f64::NAN);
            if x.abs() < 1e-9 { 0.0 } else { x * factor }
        };
        let (lo, hi) = (at("min"), at("max"));
        if lo.is_finite() && hi - lo <= 1e-12 * lo.abs().max(hi.abs()) {
            constants.push(format!("{label}: {}", sig4(lo)));
            continue;
        }
        let _ = write!(h, "<tr><td>{label}</td>");
        for (k, _) in PERCENTILES {
            let _ = write!(h, "<td>{}</td>", sig4(at(k)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    if !constants.is_empty() {
        let _ = writeln!(h, "<p>The same in every run: {}.</p>", constants.join("; "));
    }
    h.push_str(&crate::report::figures_html(pictures));
    h.push_str("</body></html>\n");
    h
}
