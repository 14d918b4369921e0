//! Progress on stderr (`indicatif`): a bar for simulated time, a line per stage. Drawn only on
//! a terminal, so logs and pipes stay clean.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// One job's progress: stages (`running the controller on no-slip`), each with a bar over
/// its simulated time.
pub struct Progress {
    bar: ProgressBar,
    stage_start: Mutex<Instant>,
}

impl Default for Progress {
    fn default() -> Self {
        Self::new()
    }
}

impl Progress {
    /// A bar on stderr (hidden when stderr is not a terminal).
    pub fn new() -> Self {
        Self::with_target(ProgressDrawTarget::stderr())
    }

    /// A bar that draws nowhere (tests, batches).
    pub fn hidden() -> Self {
        Self::with_target(ProgressDrawTarget::hidden())
    }

    fn with_target(target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(Some(1000), target);
        bar.set_style(
            ProgressStyle::with_template("{msg:<40!} [{bar:30}] {percent:>3}%  {elapsed_precise} eta {eta}")
                .expect("the template is valid")
                .progress_chars("=> "),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        Self { bar, stage_start: Mutex::new(Instant::now()) }
    }

    /// The fraction of the current stage done, [0, 1].
    pub fn fraction(&self, f: f64) {
        self.bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
    }

    /// A new stage: the last one's line stays, the bar starts again.
    pub fn stage(&self, what: &str) {
        if !self.bar.message().is_empty() {
            let start = *self.stage_start.lock().unwrap_or_else(|p| p.into_inner());
            self.bar.println(format!("{} ({:.1} s)", self.bar.message(), start.elapsed().as_secs_f64()));
        }
        *self.stage_start.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
        self.bar.set_message(what.to_string());
        self.bar.set_position(0);
    }

    /// Done: the bar goes.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
