//! `omnitrack batch`: one scenario run many times with some of its keys drawn or swept, on
//! every core.
//!
//! The draws are made first, in run order, from one seeded generator, and each run's result
//! is stored at its index: a batch gives the same table for a seed whatever the thread count.
//! A run whose draw the files refuse (a normal draw of a negative mass) or that fails is a row
//! with its error; the figures are over the runs that finished.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use omnitrack_sim::{PlantSpec, Rng, RunOptions, SupplyCache};
use rayon::prelude::*;
use serde_json::{Map, Value, json};

use crate::config::overrides::{Override, ScenarioFiles};
use crate::output::{self, Staging};
use crate::plots;
use crate::progress::Progress;

mod report;
pub use report::plots;
use report::report_html;

/// How one key varies across a batch.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Drawn uniformly in `[lo, hi)`, each run.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Drawn from a normal distribution, each run.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation, ≥ 0.
        sd: f64,
    },
    /// Swept: each of these values.
    List(Vec<f64>),
    /// Swept: `n` values evenly from `lo` to `hi`, both included.
    Grid {
        /// First value.
        lo: f64,
        /// Last value.
        hi: f64,
        /// How many, ≥ 1.
        n: usize,
    },
}

impl Dist {
    /// The values of a sweep (None for a random draw).
    fn sweep(&self) -> Option<Vec<f64>> {
        match self {
            Dist::List(v) => Some(v.clone()),
            Dist::Grid { lo, hi, n } => {
                Some((0..*n).map(|i| if *n == 1 { *lo } else { lo + (hi - lo) * i as f64 / (*n - 1) as f64 }).collect())
            }
            _ => None,
        }
    }

    /// A value in the middle of the range, to check the key before the batch starts.
    fn typical(&self) -> f64 {
        match self {
            Dist::Uniform { lo, hi } => 0.5 * (lo + hi),
            Dist::Normal { mean, .. } => *mean,
            Dist::List(v) => v[0],
            Dist::Grid { lo, .. } => *lo,
        }
    }
}

/// `--vary KEY=DIST`: a dotted key of the scenario or robot file and how it varies.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The key, e.g. `body.mass_kg`.
    pub key: String,
    /// How it varies.
    pub dist: Dist,
}

const VARY_FORMS: &str = "KEY=uniform:LO:HI, KEY=normal:MEAN:SD, KEY=list:A,B,C or KEY=grid:FIRST:LAST:COUNT";

impl FromStr for Vary {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (key, dist) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected {VARY_FORMS}"))?;
        let key = key.trim();
        if key.is_empty() {
            return Err(format!("`{s}`: the key is empty; expected {VARY_FORMS}"));
        }
        let (kind, args) = dist.split_once(':').ok_or_else(|| format!("`{s}`: expected {VARY_FORMS}"))?;
        let num = |t: &str| -> Result<f64, String> {
            let v: f64 = t.trim().parse().map_err(|_| format!("`{s}`: `{t}` is not a number"))?;
            if v.is_finite() { Ok(v) } else { Err(format!("`{s}`: `{t}` is not finite")) }
        };
        let parts: Vec<&str> = args.split(':').collect();
        let need = |n: usize, form: &str| if parts.len() == n { Ok(()) } else { Err(format!("`{s}`: {kind} takes {form}")) };
        let dist = match kind.trim() {
            "uniform" => {
                need(2, "LO:HI")?;
                let (lo, hi) = (num(parts[0])?, num(parts[1])?);
                if hi <= lo {
                    return Err(format!("`{s}`: uniform:LO:HI needs LO < HI"));
                }
                Dist::Uniform { lo, hi }
            }
            "normal" => {
                need(2, "MEAN:SD")?;
                let (mean, sd) = (num(parts[0])?, num(parts[1])?);
                if sd < 0.0 {
                    return Err(format!("`{s}`: normal:MEAN:SD needs SD >= 0"));
                }
                Dist::Normal { mean, sd }
            }
            "list" => {
                need(1, "A,B,C (comma-separated values)")?;
                Dist::List(parts[0].split(',').map(num).collect::<Result<_, _>>()?)
            }
            "grid" => {
                need(3, "FIRST:LAST:COUNT")?;
                let n: usize = parts[2].trim().parse().map_err(|_| format!("`{s}`: COUNT `{}` is not a whole number", parts[2]))?;
                if n == 0 || n > 100_000 {
                    return Err(format!("`{s}`: COUNT must be in [1, 100000]"));
                }
                Dist::Grid { lo: num(parts[0])?, hi: num(parts[1])?, n }
            }
            other => return Err(format!("`{s}`: unknown distribution `{other}`; expected {VARY_FORMS}")),
        };
        Ok(Self { key: key.to_string(), dist })
    }
}

/// The runs of a batch: for each, the value of each varied key.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The varied keys, in `--vary` order.
    pub keys: Vec<String>,
    /// One row per run, one value per key.
    pub rows: Vec<Vec<f64>>,
}

/// The most runs one batch takes (each keeps its summary until the table is written: a
/// million take about 4 GB).
pub const MAX_RUNS: usize = 1_000_000;

/// The runs: every combination of the sweeps (the first `--vary` slowest), `runs_per_point`
/// times each, the random keys drawn in that order from one generator seeded with `seed`.
pub fn design(varies: &[Vary], runs_per_point: usize, seed: u64) -> Result<Design> {
    if runs_per_point == 0 {
        bail!("--runs 0: at least one run");
    }
    if let Some((_, v)) = varies.iter().enumerate().find(|(i, v)| varies[..*i].iter().any(|w| w.key == v.key)) {
        bail!("--vary {}: the key is given twice; give each key once", v.key);
    }
    let sweeps: Vec<Option<Vec<f64>>> = varies.iter().map(|v| v.dist.sweep()).collect();
    let points = sweeps.iter().flatten().try_fold(1usize, |acc, s| acc.checked_mul(s.len()));
    let total = points.and_then(|p| p.checked_mul(runs_per_point)).filter(|&t| t <= MAX_RUNS);
    let Some(total) = total else { bail!("the batch would have more than {MAX_RUNS} runs") };
    let mut rng = Rng::new(seed);
    let mut rows = Vec::with_capacity(total);
    for run in 0..total {
        // the sweep index of this run, the last sweep fastest
        let mut point = run / runs_per_point;
        let mut row = vec![0.0; varies.len()];
        for (i, s) in sweeps.iter().enumerate().rev() {
            if let Some(vals) = s {
                row[i] = vals[point % vals.len()];
                point /= vals.len();
            }
        }
        for (i, v) in varies.iter().enumerate() {
            match v.dist {
                Dist::Uniform { lo, hi } => row[i] = lo + (hi - lo) * rng.uniform(),
                Dist::Normal { mean, sd } => row[i] = mean + sd * rng.normal(),
                _ => {}
            }
        }
        rows.push(row);
    }
    Ok(Design { keys: varies.iter().map(|v| v.key.clone()).collect(), rows })
}

/// What one run of a batch gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Its `summary.json`.
    Done(Map<String, Value>),
    /// Why it did not run or did not finish.
    Failed(String),
    /// Not started: the batch was interrupted first.
    NotRun,
}

/// The numbers of a summary, nested objects flattened with dots (`after_obstacle.settling_time_s`).
pub fn figures(summary: &Map<String, Value>) -> Vec<(String, f64)> {
    fn walk(prefix: &str, m: &Map<String, Value>, out: &mut Vec<(String, f64)>) {
        for (k, v) in m {
            let name = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                Value::Number(n) => out.push((name, n.as_f64().unwrap_or(f64::NAN))),
                Value::Object(o) => walk(&name, o, out),
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    walk("", summary, &mut out);
    out
}

/// Runs `files` once per entry of `runs` (each a list of overrides) on `threads` threads
/// (None: every core), calling `done` after each run. Results in the order of `runs`.
pub fn run_all(files: &ScenarioFiles, runs: &[Vec<Override>], threads: Option<usize>, done: &(dyn Fn() + Sync)) -> Result<Vec<Outcome>> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().context("starting the batch's threads")?;
    // runs that vary only the plant share one supply check (a third of a Fig. 5 run's time)
    let checked = SupplyCache::new();
    Ok(pool.install(|| {
        runs.par_iter()
            .map(|o| {
                let out = run_one_checked(files, o, &checked);
                done();
                out
            })
            .collect()
    }))
}

/// Where an interrupted batch writing `out` keeps the rows it finished: `OUT.interrupted.csv`
/// beside the folder.
pub fn interrupted_rows_path(out: &Path) -> std::path::PathBuf {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "batch".into());
    out.with_file_name(format!("{name}.interrupted.csv"))
}

/// One run of a batch: its summary, as `summary.json` has it.
pub fn run_one(files: &ScenarioFiles, overrides: &[Override]) -> Outcome {
    run_one_checked(files, overrides, &SupplyCache::new())
}

/// [`run_one`] with the supply checks of earlier runs at hand (a run whose check is in
/// `checked` skips it; one that is not adds its own).
pub fn run_one_checked(files: &ScenarioFiles, overrides: &[Override], checked: &SupplyCache) -> Outcome {
    if output::cancelled() {
        return Outcome::NotRun;
    }
    let s = match files.load(overrides) {
        Ok(s) => s,
        Err(e) => return Outcome::Failed(e.to_string()),
    };
    // the obstacle's figures are read from the log; other runs need none
    let obstacles = matches!(&s.plant, PlantSpec::Slipping { terrain, .. } if !terrain.obstacles.is_empty());
    let options = RunOptions { record_log: obstacles, cancel: Some(&output::CANCEL), supply_cache: Some(checked), ..Default::default() };
    match s.run(options) {
        Ok(r) => match crate::report::summary_json(&s, &r) {
            Value::Object(m) => Outcome::Done(m),
            _ => Outcome::Failed("the summary is not an object".into()),
        },
        // stopped part way by the interrupt: not a result
        Err(_) if output::cancelled() => Outcome::NotRun,
        Err(e) => Outcome::Failed(e.to_string()),
    }
}

/// The runs' table: one column per varied key, one per figure (`NaN` where a run has none),
/// and `error`.
pub struct Table {
    /// The varied keys.
    pub keys: Vec<String>,
    /// The figures' names, in the first finished run's order.
    pub figures: Vec<String>,
    /// Per run: the key values, the figures, the error ("" when it finished).
    pub rows: Vec<(Vec<f64>, Vec<f64>, String)>,
    /// Each row's run number in the design (runs that were never started have no row).
    pub run: Vec<usize>,
}

impl Table {
    /// The table of `design`'s runs and their `outcomes`.
    pub fn new(design: &Design, outcomes: &[Outcome]) -> Self {
        let mut names: Vec<String> = Vec::new();
        for o in outcomes {
            if let Outcome::Done(m) = o {
                for (n, _) in figures(m) {
                    // a varied key the summary also reports (duration_s) is its column already
                    if !names.contains(&n) && !design.keys.contains(&n) {
                        names.push(n);
                    }
                }
            }
        }
        let (run, rows) = design
            .rows
            .iter()
            .zip(outcomes)
            .enumerate()
            .filter_map(|(i, (draw, o))| match o {
                Outcome::Done(m) => {
                    let f = figures(m);
                    let vals = names.iter().map(|n| f.iter().find(|(k, _)| k == n).map_or(f64::NAN, |(_, v)| *v)).collect();
                    Some((i, (draw.clone(), vals, String::new())))
                }
                Outcome::Failed(e) => Some((i, (draw.clone(), vec![f64::NAN; names.len()], e.clone()))),
                Outcome::NotRun => None,
            })
            .unzip();
        Self { keys: design.keys.clone(), figures: names, rows, run }
    }

    /// `runs.csv`: `run`, the keys, the figures, `error`.
    pub fn csv(&self) -> String {
        let mut out = String::from("run");
        for k in self.keys.iter().chain(&self.figures) {
            out.push(',');
            out.push_str(k);
        }
        out.push_str(",error\n");
        for (i, (draw, figs, err)) in self.run.iter().zip(&self.rows) {
            let _ = write!(out, "{i}");
            for v in draw.iter().chain(figs) {
                out.push(',');
                omnitrack_sim::record::log::push_number(&mut out, *v);
            }
            out.push(',');
            if !err.is_empty() {
                let _ = write!(out, "\"{}\"", err.replace('"', "\"\""));
            }
            out.push('\n');
        }
        out
    }

    /// Each figure's column over the runs that finished.
    pub fn column(&self, figure: usize) -> Vec<f64> {
        self.rows.iter().filter(|r| r.2.is_empty()).map(|r| r.1[figure]).filter(|v| v.is_finite()).collect()
    }
}

/// The `p`-th percentile (0..=100) of sorted `v`, linear between order statistics (as numpy's
/// default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p / 100.0;
    let (i, frac) = (h.floor() as usize, h - h.floor());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + frac * (next - sorted[i])
}

const PERCENTILES: [(&str, f64); 7] =
    [("min", 0.0), ("p5", 5.0), ("p25", 25.0), ("p50", 50.0), ("p75", 75.0), ("p95", 95.0), ("max", 100.0)];

/// `statistics.json`: for each figure its mean, standard deviation and percentiles over the
/// runs that finished.
pub fn statistics(table: &Table, seed: u64, varies: &[Vary]) -> Value {
    let mut figs = Map::new();
    for (i, name) in table.figures.iter().enumerate() {
        let mut v = table.column(i);
        v.sort_by(f64::total_cmp);
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = if v.len() > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
        let mut m = Map::new();
        m.insert("count".into(), json!(v.len()));
        m.insert("mean".into(), json!(mean));
        m.insert("std".into(), json!(sd));
        for (k, p) in PERCENTILES {
            m.insert(k.into(), json!(percentile(&v, p)));
        }
        figs.insert(name.clone(), Value::Object(m));
    }
    let failed = table.rows.iter().filter(|r| !r.2.is_empty()).count();
    json!({
        "omnitrack_version": env!("CARGO_PKG_VERSION"),
        "runs": table.rows.len(),
        "failed": failed,
        "seed": seed,
        "vary": varies.iter().map(|v| json!({"key": v.key, "dist": format!("{:?}", v.dist)})).collect::<Vec<_>>(),
        "figures": figs,
    })
}

/// `omnitrack batch`: the design run into `out` (runs.csv, statistics.json, plots,
/// report.html, and `mcap/run-K.mcap` for each run of `mcap_runs`).
#[allow(clippy::too_many_arguments)]
pub fn batch_and_write(
    files: &ScenarioFiles,
    varies: &[Vary],
    runs: usize,
    seed: u64,
    threads: Option<usize>,
    out: &Path,
    force: bool,
    mcap_runs: &[usize],
) -> Result<()> {
    let design = design(varies, runs, seed)?;
    if let Some(k) = mcap_runs.iter().find(|&&k| k >= design.rows.len()) {
        bail!("--mcap-runs {k}: the batch has runs 0 to {}", design.rows.len() - 1);
    }
    // each key checked once before the batch: a misspelt key fails now, not in every row
    let typical: Vec<Override> = varies.iter().map(|v| Override::number(&v.key, v.dist.typical())).collect();
    let base = files.load(&typical).with_context(|| format!("--vary {}", design.keys.join(", ")))?;
    // every value a list names, and a grid's ends, checked now: a bad one refuses the batch
    // whichever place it has in the list (it once did only when first)
    for (i, v) in varies.iter().enumerate() {
        let values: Vec<f64> = match &v.dist {
            Dist::List(vals) => vals.clone(),
            Dist::Grid { lo, hi, .. } => vec![*lo, *hi],
            _ => continue,
        };
        for x in values {
            let mut o = typical.clone();
            o[i] = Override::number(&v.key, x);
            files.load(&o).with_context(|| format!("--vary {}: the value {x}", v.key))?;
        }
    }
    let staging = Staging::begin(out, force)?;
    let progress = Progress::new();
    progress.stage(&format!("{} runs of `{}`", design.rows.len(), base.name));
    let overrides: Vec<Vec<Override>> =
        design.rows.iter().map(|row| design.keys.iter().zip(row).map(|(k, v)| Override::number(k, *v)).collect()).collect();
    let count = AtomicUsize::new(0);
    let total = overrides.len() as f64;
    let started = std::time::Instant::now();
    let outcomes = run_all(files, &overrides, threads, &|| {
        let k = count.fetch_add(1, Ordering::Relaxed) + 1;
        progress.fraction(k as f64 / total);
    })?;
    let wall = started.elapsed().as_secs_f64();
    if output::cancelled() {
        // the runs that finished are kept beside the folder, which stays as it was
        let table = Table::new(&design, &outcomes);
        let kept = interrupted_rows_path(out);
        fs::write(&kept, table.csv()).with_context(|| format!("writing {}", kept.display()))?;
        bail!("interrupted: {} left as it was; the {} runs that finished are in {}", out.display(), table.rows.len(), kept.display());
    }
    progress.stage("writing results");
    let table = Table::new(&design, &outcomes);
    let dir = staging.path();
    fs::write(dir.join("runs.csv"), table.csv()).context("writing runs.csv")?;
    let mut pictures = Vec::new();
    for p in plots(&table, &base.name) {
        plots::write(&p, dir)?;
        pictures.push((p.stem.clone(), p.title.clone()));
    }
    let mut stats = statistics(&table, seed, varies);
    stats["wall_time_s"] = json!(wall);
    stats["threads"] = json!(threads.unwrap_or_else(rayon::current_num_threads));
    fs::write(dir.join("report.html"), report_html(&base.name, &table, &stats, &pictures)).context("writing report.html")?;
    // the chosen runs again, with their log, as MCAP files
    if !mcap_runs.is_empty() {
        fs::create_dir_all(dir.join("mcap")).context("creating mcap/")?;
    }
    for &k in mcap_runs {
        // a run that failed (its row says why) has no log to write: said beside the others,
        // and the finished batch is kept
        let mcap = || -> Result<()> {
            let s = files.load(&overrides[k])?;
            let r = s.run(RunOptions { record_log: true, cancel: Some(&output::CANCEL), ..Default::default() })?;
            crate::view::write(&dir.join(format!("mcap/run-{k}.mcap")), &s, &r).context("writing its MCAP file").map(drop)
        };
        if let Err(e) = mcap() {
            if output::cancelled() {
                return Err(e.context(format!("run {k}")));
            }
            eprintln!("warning: --mcap-runs {k}: the run failed, so it has no MCAP file ({e:#}); mcap/run-{k}.txt says so");
            fs::write(dir.join(format!("mcap/run-{k}.txt")), format!("run {k} failed: {e:#}\n")).context("writing mcap/run-K.txt")?;
        }
    }
    // last: a folder with statistics.json is complete
    fs::write(dir.join("statistics.json"), serde_json::to_string_pretty(&stats)?).context("writing statistics.json")?;
    progress.finish();
    staging.commit()?;
    let failed = stats["failed"].as_u64().unwrap_or(0);
    println!("{}: {} runs ({failed} failed) in {wall:.2} s", base.name, table.rows.len());
    if let Some(i) = table.figures.iter().position(|f| f == "rms_position_error_m") {
        let mut v = table.column(i);
        v.sort_by(f64::total_cmp);
        println!(
            "rms position error: median {:.3} mm, 95th percentile {:.3} mm, worst {:.3} mm",
            percentile(&v, 50.0) * 1e3,
            percentile(&v, 95.0) * 1e3,
            percentile(&v, 100.0) * 1e3
        );
    }
    println!("wrote runs.csv, statistics.json, {} plots and report.html to {}", pictures.len(), out.display());
    Ok(())
}
