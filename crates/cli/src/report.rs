//! Writing a run's results into a folder: log, summary, plots and a one-page report.

use std::fmt::Write as _;
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use omnitrack_sim::{RunResult, Scenario};
use serde_json::json;

use crate::plots;

/// The summary as JSON: the run's figures plus what it was.
pub fn summary_json(scenario: &Scenario, result: &RunResult) -> serde_json::Value {
    let mut v = serde_json::to_value(result.summary).unwrap_or_default();
    if let Some(obj) = v.as_object_mut() {
        obj.insert("scenario".into(), json!(scenario.name));
        obj.insert("wheel_count".into(), json!(result.wheel_count));
        obj.insert("voltage_limit_v".into(), json!(if result.voltage_limit_v.is_finite() { Some(result.voltage_limit_v) } else { None }));
        obj.insert("controller".into(), json!(scenario.controller.label()));
        obj.insert("plant".into(), json!(scenario.plant.label()));
        obj.insert("sample_period_s".into(), json!(scenario.timing.sample_period_s()));
        obj.insert("preflight_peak_required_voltage_v".into(), json!(result.preflight.map(|p| p.peak_required_v)));
        obj.insert("warnings".into(), json!(result.warnings));
    }
    v
}

/// Writes `log.csv`, `summary.json`, the plots (PNG + SVG) and `report.html` into `dir`.
/// Returns the files written.
pub fn write_all(dir: &Path, scenario: &Scenario, result: &RunResult, note: &mut dyn FnMut(&str)) -> Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).with_context(|| format!("creating the output folder {}", dir.display()))?;
    let mut files = Vec::new();
    let csv = dir.join("log.csv");
    let f = fs::File::create(&csv).with_context(|| format!("creating {}", csv.display()))?;
    result.log.write_csv(BufWriter::new(f)).with_context(|| format!("writing {}", csv.display()))?;
    files.push(csv);
    let summary = summary_json(scenario, result);
    let sj = dir.join("summary.json");
    fs::write(&sj, serde_json::to_string_pretty(&summary)? + "\n").with_context(|| format!("writing {}", sj.display()))?;
    files.push(sj);
    note("drawing plots");
    let plots = plots::standard(&result.log, &scenario.name, result.wheel_count, result.voltage_limit_v)?;
    let mut svgs = Vec::new();
    for p in &plots {
        let (png, svg) = plots::write(p, dir)?;
        svgs.push((p.title.clone(), fs::read_to_string(&svg).with_context(|| format!("reading back {}", svg.display()))?));
        files.push(png);
        files.push(svg);
    }
    let html = dir.join("report.html");
    fs::write(&html, report_html(scenario, result, &summary, &svgs)).with_context(|| format!("writing {}", html.display()))?;
    files.push(html);
    Ok(files)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// One self-contained HTML page: the plots inline as SVG, the summary, the warnings.
fn report_html(scenario: &Scenario, result: &RunResult, summary: &serde_json::Value, svgs: &[(String, String)]) -> String {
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
        "<p>Robot <b>{}</b> ({} wheels); controller: <b>{}</b>; plant: <b>{}</b>; {:?}; {} s simulated.</p>",
        esc(&scenario.robot.name),
        result.wheel_count,
        esc(&scenario.controller.label()),
        esc(&scenario.plant.label()),
        scenario.timing,
        scenario.duration_s
    );
    for w in &result.warnings {
        let _ = writeln!(h, "<p class=\"warn\">{}</p>", esc(w));
    }
    h.push_str("<h2>Summary</h2>\n<table><tr><th>figure</th><th>value</th></tr>\n");
    if let Some(obj) = summary.as_object() {
        for (k, v) in obj {
            if k == "warnings" {
                continue;
            }
            let _ = writeln!(h, "<tr><td>{}</td><td class=\"num\">{}</td></tr>", esc(k), esc(&v.to_string()));
        }
    }
    h.push_str(
        "</table>\n<p>Data: <a href=\"log.csv\">log.csv</a> (one row per control period, SI units), \
                <a href=\"summary.json\">summary.json</a>.</p>\n<h2>Plots</h2>\n",
    );
    for (title, svg) in svgs {
        // drop the XML prolog so the SVG can sit inline in HTML
        let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
        let _ = writeln!(h, "<figure>{body}<figcaption>{}</figcaption></figure>", esc(title));
    }
    h.push_str("<p><small>Written by omnitrack. Model and controller: Huang, Cao &amp; Leng (2010) with the errata of MODEL.md.</small></p>\n</body></html>\n");
    h
}
