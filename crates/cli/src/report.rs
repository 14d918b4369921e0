//! Writing a run's results into a folder: log, summary, plots and a one-page report.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use omnitrack_sim::{RunResult, Scenario, disturbance_response, first_obstacle_contact};
use serde_json::json;

use crate::plots;

/// The files a run was made from, (name, text), the scenario first: copied into the output's
/// `inputs/` folder and listed in `summary.json`, so every result says what produced it.
pub type Inputs = Vec<(String, String)>;

/// Writes `inputs` into `dir/inputs/` under their file names; returns the names (and paths).
fn write_inputs(dir: &Path, inputs: &Inputs) -> Result<Vec<PathBuf>> {
    let folder = dir.join("inputs");
    fs::create_dir_all(&folder).with_context(|| format!("creating {}", folder.display()))?;
    let mut out = Vec::new();
    for (name, text) in inputs {
        let base =
            Path::new(name.trim_start_matches("(shipped) ")).file_name().map_or("input.toml".into(), |n| n.to_string_lossy().into_owned());
        let path = folder.join(&base);
        fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        out.push(path);
    }
    Ok(out)
}

/// The summary as JSON: the run's figures plus what it was.
pub fn summary_json(scenario: &Scenario, result: &RunResult) -> serde_json::Value {
    let mut v = serde_json::to_value(result.summary).unwrap_or_default();
    if let Some(obj) = v.as_object_mut() {
        obj.insert("omnitrack_version".into(), json!(env!("CARGO_PKG_VERSION")));
        obj.insert("scenario".into(), json!(scenario.name));
        obj.insert("wheel_count".into(), json!(result.wheel_count));
        obj.insert("voltage_limit_v".into(), json!(if result.voltage_limit_v.is_finite() { Some(result.voltage_limit_v) } else { None }));
        obj.insert("controller".into(), json!(scenario.controller.label()));
        obj.insert("plant".into(), json!(scenario.plant.label()));
        obj.insert("sample_period_s".into(), json!(scenario.timing.sample_period_s()));
        obj.insert("preflight_peak_required_voltage_v".into(), json!(result.preflight.map(|p| p.peak_required_v)));
        obj.insert("warnings".into(), json!(result.warnings));
        if let Some(i) = &result.intercept {
            obj.insert("intercept".into(), json!(i));
        }
        if let Some(n) = result.replans {
            obj.insert("replans".into(), json!(n));
        }
        if let Some(t_hit) = first_obstacle_contact(&result.log, result.wheel_count)
            && let Some(r) = disturbance_response(&result.log, t_hit)
        {
            obj.insert("after_obstacle".into(), json!(r));
        }
    }
    v
}

/// Writes the runs of one experiment under different controllers, each into its own
/// sub-folder, and a comparison page: `comparison.json`, x(t)/y(t)/heading plots of all
/// runs, and `report.html` saying which controller did better after the obstacle, as
/// measured.
pub fn write_comparison(
    dir: &Path,
    title: &str,
    runs: &[(String, Scenario, RunResult)],
    inputs: &Inputs,
    note: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).with_context(|| format!("creating the output folder {}", dir.display()))?;
    let mut files = Vec::new();
    let mut table = Vec::new();
    for (label, scenario, result) in runs {
        note(&format!("writing the `{label}` run"));
        files.extend(write_all(&dir.join(label), scenario, result, inputs, note)?);
        let response = first_obstacle_contact(&result.log, result.wheel_count).and_then(|t| disturbance_response(&result.log, t));
        table.push((label.clone(), scenario.controller.label(), result.summary, response));
    }
    let json = json!(table
        .iter()
        .map(|(label, controller, summary, response)| json!({"run": label, "controller": controller, "summary": summary, "after_obstacle": response}))
        .collect::<Vec<_>>());
    let logs: Vec<(String, &omnitrack_sim::Log)> = runs.iter().map(|(l, _, r)| (l.clone(), &r.log)).collect();
    let mut svgs = Vec::new();
    for p in plots::comparison(&logs, title)? {
        let (png, svg) = plots::write(&p, dir)?;
        svgs.push((p.title.clone(), fs::read_to_string(&svg)?));
        files.push(png);
        files.push(svg);
    }
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>omnitrack: {t}</title>\n<style>\
         body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:4px 10px;text-align:left}}\
         td.num{{text-align:right;font-family:monospace}}.verdict{{background:#e8f4ea;padding:8px;border:1px solid #8c8}}\
         figure{{margin:1.5em 0}}figure svg{{max-width:100%;height:auto}}</style></head><body>\n<h1>omnitrack: {t}</h1>",
        t = esc(title)
    );
    if let Some((_, s0, _)) = runs.first() {
        let _ = writeln!(
            h,
            "<p>{}</p><p>Plant: <b>{}</b>. The same plant, the same floor and obstacle, for every run; only the controller (its model, its law, what it is fed) differs.</p>",
            esc(&s0.description),
            esc(&s0.plant.label())
        );
    }
    h.push_str("<h2>After the obstacle</h2>\n<table><tr><th>run</th><th>controller</th><th>peak |y - y_d| (mm)</th><th>y - y_d at the end (mm)</th>\
                <th>peak heading error (rad)</th><th>settling time (s)</th><th>peak voltage (V)</th><th>saturated</th></tr>\n");
    for (label, controller, summary, response) in &table {
        let cell = |v: Option<f64>, k: f64, d: usize| v.map_or("-".into(), |x| fixed(x * k, d));
        let _ = writeln!(
            h,
            "<tr><td><a href=\"{l}/report.html\">{l}</a></td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{:.2}</td><td class=\"num\">{:.1}%</td></tr>",
            esc(controller),
            cell(response.map(|r| r.peak_lateral_deviation_m), 1e3, 2),
            cell(response.map(|r| r.final_lateral_deviation_m), 1e3, 2),
            cell(response.map(|r| r.peak_heading_error_rad), 1.0, 4),
            cell(response.map(|r| r.settling_time_s), 1.0, 3),
            summary.peak_voltage_v,
            100.0 * summary.saturated_fraction,
            l = esc(label)
        );
    }
    h.push_str("</table>\n");
    let truth_rows: Vec<Row> =
        table.iter().zip(runs).filter(|(_, (_, s, _))| s.feedback == omnitrack_sim::FeedbackSpec::Truth).map(|(r, _)| r.clone()).collect();
    let _ = writeln!(h, "<p class=\"verdict\">{}</p>", code_spans(&esc(&verdict(&truth_rows))));
    if runs.iter().any(|(_, s, _)| s.feedback != omnitrack_sim::FeedbackSpec::Truth) {
        let links: Vec<String> = runs.iter().map(|(l, _, _)| format!("{l}/report.html")).collect();
        let rows: Vec<(&str, &RunResult, Option<&str>)> =
            runs.iter().zip(&links).map(|((l, _, r), k)| (l.as_str(), r, Some(k.as_str()))).collect();
        h.push_str(&feedback_section(&rows));
    }
    for (t, svg) in &svgs {
        let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
        let _ = writeln!(h, "<figure>{body}<figcaption>{}</figcaption></figure>", esc(t));
    }
    h.push_str("<p><small>Data: comparison.json; each run's log, summary, plots and report in its folder.</small></p></body></html>\n");
    let html = dir.join("report.html");
    fs::write(&html, h)?;
    files.push(html);
    // last: a folder with a comparison.json is complete
    let cj = dir.join("comparison.json");
    fs::write(&cj, serde_json::to_string_pretty(&json)? + "\n")?;
    files.push(cj);
    Ok(files)
}

/// A report section comparing runs of one scenario under different feedback: tracking
/// error of the true state, and how far the estimate the controller was shown was from it.
pub fn feedback_section(runs: &[(&str, &RunResult, Option<&str>)]) -> String {
    let mut h = String::from(
        "<h2>Feedback like the real robot's</h2>\n<p>The same run with the controller shown the true state, and shown what the \
         robot's own sensors and estimator make of it. Tracking errors are of the true state in both.</p>\n<table><tr><th>feedback</th>\
         <th>max position error (mm)</th><th>rms (mm)</th><th>final (mm)</th><th>max estimate error (mm)</th><th>rms estimate error (mm)</th>\
         <th>slip flagged</th></tr>\n",
    );
    for (label, r, link) in runs {
        let s = &r.summary;
        let name = match link {
            Some(l) => format!("<a href=\"{}\">{}</a>", esc(l), esc(label)),
            None => esc(label),
        };
        let _ = writeln!(
            h,
            "<tr><td>{name}</td><td class=\"num\">{:.2}</td><td class=\"num\">{:.2}</td><td class=\"num\">{:.2}</td><td class=\"num\">{:.2}</td><td class=\"num\">{:.2}</td><td class=\"num\">{:.1}%</td></tr>",
            s.max_position_error_m * 1e3,
            s.rms_position_error_m * 1e3,
            s.final_position_error_m * 1e3,
            s.max_estimate_error_m * 1e3,
            s.rms_estimate_error_m * 1e3,
            100.0 * s.slip_flagged_fraction
        );
    }
    h.push_str("</table>\n");
    h
}

type Row = (String, String, omnitrack_sim::Summary, Option<omnitrack_sim::DisturbanceResponse>);

/// Which run deviated least sideways after the obstacle, in plain words, with the numbers.
pub fn verdict(table: &[Row]) -> String {
    let mut measured: Vec<(&str, f64, f64)> =
        table.iter().filter_map(|(l, _, _, r)| r.map(|r| (l.as_str(), r.peak_lateral_deviation_m, r.settling_time_s))).collect();
    if measured.len() < 2 {
        return "No obstacle was met in at least two runs, so there is nothing to compare.".into();
    }
    measured.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (best, worst) = (measured[0], measured[measured.len() - 1]);
    // a settling time of 0: the run never left the band
    let settle = |s: f64| if s > 0.0 { format!("settling in {s:.3} s") } else { "never leaving the band".to_string() };
    format!(
        "As measured, fed the true state: `{}` deviated least sideways after the obstacle, peak {:.2} mm against {:.2} mm for `{}` ({:.0}% less), {} against {}.",
        best.0,
        best.1 * 1e3,
        worst.1 * 1e3,
        worst.0,
        100.0 * (1.0 - best.1 / worst.1),
        settle(best.2),
        settle(worst.2).replace("settling in ", "")
    )
}

/// `x` with `d` decimals, never "-0.00": a value that rounds to zero is written as zero.
pub fn fixed(x: f64, d: usize) -> String {
    let t = format!("{x:.d$}");
    if t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.') { t[1..].to_string() } else { t }
}

/// `name` in backticks (text for a terminal) as `<code>name</code>` (already escaped HTML).
pub fn code_spans(html: &str) -> String {
    let mut out = String::with_capacity(html.len() + 16);
    for (i, part) in html.split('`').enumerate() {
        if i % 2 == 1 {
            out.push_str("<code>");
            out.push_str(part);
            out.push_str("</code>");
        } else {
            out.push_str(part);
        }
    }
    out
}

/// The Markdown omnitrack writes (paragraphs, `|` tables, backticks) as HTML: what a
/// study's `.md` says, for its `report.html`.
pub fn markdown_html(md: &str) -> String {
    let mut out = String::new();
    let mut table = false;
    for block in md.split("\n\n") {
        for line in block.lines().filter(|l| !l.trim().is_empty()) {
            let cells: Vec<&str> = line.trim().trim_matches('|').split('|').map(str::trim).collect();
            if line.trim_start().starts_with('|') {
                if cells.iter().all(|c| c.chars().all(|ch| ch == '-' || ch == ':')) {
                    continue;
                }
                let tag = if table { "td" } else { "th" };
                if !table {
                    out.push_str("<table>\n");
                    table = true;
                }
                out.push_str("<tr>");
                for c in cells {
                    let _ = write!(out, "<{tag}>{}</{tag}>", code_spans(&esc(c)));
                }
                out.push_str("</tr>\n");
            } else {
                if table {
                    out.push_str("</table>\n");
                    table = false;
                }
                let _ = writeln!(out, "<p>{}</p>", code_spans(&esc(line.trim())));
            }
        }
        if table {
            out.push_str("</table>\n");
            table = false;
        }
    }
    out
}

/// Writes the plots (PNG + SVG), `report.html`, `inputs/` and, last, `summary.json` into `dir`
/// (where the run streamed `log.csv`). Returns the files written.
pub fn write_all(dir: &Path, scenario: &Scenario, result: &RunResult, inputs: &Inputs, note: &mut dyn FnMut(&str)) -> Result<Vec<PathBuf>> {
    write_all_with(dir, scenario, result, "", inputs, note)
}

/// [`write_all`] with an HTML section added to the report before the plots.
pub fn write_all_with(
    dir: &Path,
    scenario: &Scenario,
    result: &RunResult,
    extra_html: &str,
    inputs: &Inputs,
    note: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).with_context(|| format!("creating the output folder {}", dir.display()))?;
    let mut files = vec![dir.join("log.csv")];
    let mut summary = summary_json(scenario, result);
    note("drawing plots");
    let follows = !matches!(scenario.controller.law, omnitrack_sim::ControlLaw::OpenLoop { .. });
    let plots = plots::standard(&result.log, &scenario.name, result.wheel_count, result.voltage_limit_v, follows)?;
    let mut svgs = Vec::new();
    for p in &plots {
        let (png, svg) = plots::write(p, dir)?;
        svgs.push((p.title.clone(), fs::read_to_string(&svg).with_context(|| format!("reading back {}", svg.display()))?));
        files.push(png);
        files.push(svg);
    }
    let html = dir.join("report.html");
    fs::write(&html, report_html(scenario, result, &summary, &svgs, extra_html)).with_context(|| format!("writing {}", html.display()))?;
    files.push(html);
    let copied = write_inputs(dir, inputs)?;
    if let Some(obj) = summary.as_object_mut() {
        let mut names: Vec<String> = Vec::new();
        for p in &copied {
            let n = format!("inputs/{}", p.file_name().unwrap_or_default().to_string_lossy());
            if !names.contains(&n) {
                names.push(n);
            }
        }
        obj.insert("inputs".into(), json!(names));
    }
    files.extend(copied);
    // last: a folder with a summary.json is complete
    let sj = dir.join("summary.json");
    fs::write(&sj, serde_json::to_string_pretty(&summary)? + "\n").with_context(|| format!("writing {}", sj.display()))?;
    files.push(sj);
    Ok(files)
}

/// `s` as HTML text.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A whole HTML page in the reports' style: `title` as its heading, `body` (HTML) below.
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>omnitrack: {t}</title>\n<style>\
         body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:4px 10px;text-align:left}}\
         td.num{{text-align:right;font-family:monospace}}.warn{{background:#fff3cd;padding:8px;border:1px solid #e0c060}}\
         figure{{margin:1.5em 0}}figure img,figure svg{{max-width:100%;height:auto}}</style></head><body>\n\
         <h1>{t}</h1>\n{body}\n<p><small>Written by omnitrack {v}.</small></p>\n</body></html>\n",
        t = esc(title),
        v = env!("CARGO_PKG_VERSION"),
    )
}

/// Rows of (label, value) as a two-column table, the values right-aligned.
pub fn table_html(rows: &[(String, String)]) -> String {
    let mut h = String::from("<table>\n");
    for (k, v) in rows {
        let _ = writeln!(h, "<tr><td>{}</td><td class=\"num\">{}</td></tr>", esc(k), esc(v));
    }
    h.push_str("</table>\n");
    h
}

/// The figures written beside a page, each by its SVG file and its title as caption.
pub fn figures_html(figures: &[(String, String)]) -> String {
    let mut h = String::new();
    for (stem, title) in figures {
        let _ = writeln!(h, "<figure><img src=\"{stem}.svg\" alt=\"{t}\"><figcaption>{t}</figcaption></figure>", t = esc(title));
    }
    h
}

/// One self-contained HTML page: the plots inline as SVG, the summary, the warnings.
fn report_html(
    scenario: &Scenario,
    result: &RunResult,
    summary: &serde_json::Value,
    svgs: &[(String, String)],
    extra_html: &str,
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>omnitrack: {name}</title>\n<style>\
         body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:4px 10px;text-align:left}}\
         td.num{{text-align:right;font-family:monospace}}.warn{{background:#fff3cd;padding:8px;border:1px solid #e0c060}}\
         figure{{margin:1.5em 0}}figure svg{{max-width:100%;height:auto}}</style></head><body>\n\
         <h1>omnitrack run: {name}</h1>\n<p>{desc}</p>\n",
        name = esc(&scenario.name),
        desc = esc(&scenario.description)
    );
    let _ = writeln!(
        h,
        "<p>Robot <b>{}</b> ({} wheels); controller: <b>{}</b>; plant: <b>{}</b>; {}; {} s simulated.</p>",
        esc(&scenario.robot.name),
        result.wheel_count,
        esc(&scenario.controller.label()),
        esc(&scenario.plant.label()),
        esc(&scenario.timing.label()),
        scenario.duration_s
    );
    for w in &result.warnings {
        let _ = writeln!(h, "<p class=\"warn\">{}</p>", esc(w));
    }
    h.push_str("<h2>Summary</h2>\n<table><tr><th>figure</th><th>value</th></tr>\n");
    for (label, value) in summary_rows(summary) {
        // numbers right-aligned in figures, words as words
        let class = if value.parse::<f64>().is_ok() { " class=\"num\"" } else { "" };
        let _ = writeln!(h, "<tr><td>{}</td><td{class}>{}</td></tr>", esc(&label), esc(&value));
    }
    h.push_str(
        "</table>\n<p>Data: <a href=\"log.csv\">log.csv</a> (one row per control period, SI units), \
                <a href=\"summary.json\">summary.json</a>.</p>\n",
    );
    h.push_str(extra_html);
    h.push_str("<h2>Plots</h2>\n");
    for (title, svg) in svgs {
        // drop the XML prolog so the SVG can sit inline in HTML
        let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
        let _ = writeln!(h, "<figure>{body}<figcaption>{}</figcaption></figure>", esc(title));
    }
    h.push_str("<p><small>Written by omnitrack. Model and controller: Huang, Cao &amp; Leng (2010) with the errata of MODEL.md.</small></p>\n</body></html>\n");
    h
}

/// `x` to four significant figures, as a person writes it: `5.032`, `0.0519`, `10001`,
/// `3.14e-16` past six decades, never `-0`.
pub fn sig4(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "—".into()
        } else if x > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    let text = if (-4..6).contains(&e) {
        let d = (3 - e).max(0) as usize;
        let t = format!("{x:.d$}");
        if d > 0 { t.trim_end_matches('0').trim_end_matches('.').to_string() } else { t }
    } else {
        format!("{x:.3e}")
    };
    if text.parse::<f64>().is_ok_and(|v| v == 0.0) { "0".into() } else { text }
}

/// (suffix, unit shown, factor from SI): the longest suffix first.
const UNITS: [(&str, &str, f64); 15] = [
    ("_ohm", "Ω", 1.0),
    ("_v_s_per_rad", "V s/rad", 1.0),
    ("_nm_per_a", "N m/A", 1.0),
    ("_m_s2", "m/s²", 1.0),
    ("_rad_s2", "rad/s²", 1.0),
    ("_m_s", "m/s", 1.0),
    ("_rad_s", "rad/s", 1.0),
    ("_m", "mm", 1e3),
    ("_rad", "rad", 1.0),
    ("_v", "V", 1.0),
    ("_s", "s", 1.0),
    ("_fraction", "%", 100.0),
    ("_hz", "Hz", 1.0),
    ("_kg", "kg", 1.0),
    ("_kg_m2", "kg m²", 1.0),
];

/// A summary key as words, the unit it is shown in and the factor from its SI value:
/// `max_position_error_m` is ("max position error", "mm", 1000); a dotted key's parts are
/// joined by ": " (`after_obstacle.peak_lateral_deviation_m`).
pub fn unit_of(key: &str) -> (String, &'static str, f64) {
    let last = key.rsplit('.').next().unwrap_or(key);
    let (base, unit, factor) = UNITS
        .iter()
        .filter_map(|(suf, unit, f)| last.strip_suffix(suf).map(|b| (b, *unit, *f, suf.len())))
        .max_by_key(|c| c.3)
        .map_or((last, "", 1.0), |(b, u, f, _)| (b, u, f));
    let mut words: Vec<String> = key.split('.').map(|p| p.replace('_', " ")).collect();
    if let Some(w) = words.last_mut() {
        *w = base.replace('_', " ");
    }
    (words.join(": "), unit, factor)
}

/// The summary's figures for the report's table: each key as words with its unit (errors and
/// distances in mm, fractions in %), each number to four significant figures, text as text;
/// round-off residue (a heading error of 5e-16 rad) shown as 0.
pub fn summary_rows(summary: &serde_json::Value) -> Vec<(String, String)> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
        let Some(obj) = v.as_object() else { return };
        for (k, v) in obj {
            if k == "warnings" || k == "omnitrack_version" {
                continue;
            }
            let (words, unit, factor) = unit_of(k);
            let words = format!("{prefix}{words}");
            let label = if unit.is_empty() { words } else { format!("{words} ({unit})") };
            let value = match v {
                serde_json::Value::Object(_) => {
                    walk(&format!("{prefix}{}: ", k.replace('_', " ")), v, out);
                    continue;
                }
                serde_json::Value::Number(n) if n.is_u64() || n.is_i64() => n.to_string(),
                serde_json::Value::Number(n) => {
                    let x = n.as_f64().unwrap_or(f64::NAN) * factor;
                    // below a nanometre, a nanoradian, a nanovolt: round-off
                    sig4(if x.abs() < 1e-9 * factor.max(1.0) && factor != 100.0 { 0.0 } else { x })
                }
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Bool(b) => if *b { "yes" } else { "no" }.into(),
                serde_json::Value::Null => "—".into(),
                serde_json::Value::Array(a) => {
                    let mut seen: Vec<String> = Vec::new();
                    for x in a {
                        let t = x.as_str().map_or_else(|| x.to_string(), String::from);
                        if !seen.contains(&t) {
                            seen.push(t);
                        }
                    }
                    seen.join(", ")
                }
            };
            out.push((label, value));
        }
    }
    let mut out = Vec::new();
    walk("", summary, &mut out);
    out
}

/// A matrix's rows.
pub type Rows = Vec<Vec<f64>>;

/// A matrix as rows, with round-off residue (below 1e-12 of the largest entry) shown as 0.
fn rows<const R: usize, const C: usize>(m: &omnitrack_core::nalgebra::SMatrix<f64, R, C>) -> Rows {
    let tiny = 1e-12 * m.amax();
    (0..R).map(|r| (0..C).map(|c| if m[(r, c)].abs() < tiny { 0.0 } else { m[(r, c)] }).collect()).collect()
}

/// The model's G, E and H' (SI units) of `robot` under `variant`, as rows: what `omnitrack
/// model` prints and Python's `omnitrack.model` returns.
pub fn model_rows(robot: &omnitrack_sim::RobotSpec, variant: omnitrack_core::ModelVariant) -> Result<(Rows, Rows, Rows)> {
    fn n<const N: usize>(robot: &omnitrack_sim::RobotSpec, variant: omnitrack_core::ModelVariant) -> Result<(Rows, Rows, Rows)> {
        let m = robot.model::<N>(variant)?;
        Ok((rows(m.g()), rows(m.e()), rows(m.h_prime())))
    }
    omnitrack_sim::with_wheel_count!(robot.wheel_count(), n(robot, variant), k => anyhow::bail!("{k} wheels: omnitrack runs robots with 3 to 8 wheels"))
}
