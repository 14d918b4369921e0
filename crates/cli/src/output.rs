//! Output folders that are either complete or untouched.
//!
//! A run writes into a hidden sibling of its folder (`.NAME.partial-PID`), which replaces the
//! folder only once everything is written, `summary.json` last. A run that fails, is killed or
//! is interrupted (Ctrl-C) leaves the folder as it was; an old run's folder is replaced whole,
//! never mixed with the new files; a folder that is not an omnitrack run's is refused unless
//! `--force`.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};

/// Set by the Ctrl-C handler; runs stop at their next sample, and nothing is committed.
pub static CANCEL: AtomicBool = AtomicBool::new(false);

/// Installs the Ctrl-C handler: the first press stops the run cleanly (the output folder stays
/// as it was), a second one exits at once.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            eprintln!("\ninterrupted again: exiting now");
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: stopping (press Ctrl-C again to exit at once)");
    });
}

/// Whether Ctrl-C was pressed.
pub fn cancelled() -> bool {
    CANCEL.load(Ordering::SeqCst)
}

/// Files that mark a folder as an omnitrack run's output.
const MARKERS: [&str; 6] = ["summary.json", "comparison.json", "plan.json", "sysid.toml", "identification.json", "statistics.json"];

/// A folder being written; [`Staging::commit`] puts it in place.
pub struct Staging {
    target: PathBuf,
    dir: PathBuf,
    committed: bool,
}

impl Staging {
    /// Starts writing the output folder `target`. Refused at once (before any work) if
    /// `target` is a file, or a folder with files that are not an omnitrack run's, unless
    /// `force`.
    pub fn begin(target: &Path, force: bool) -> Result<Self> {
        let name = target
            .file_name()
            .ok_or_else(|| anyhow::anyhow!("--out {}: give a folder name (e.g. out/fig5)", target.display()))?
            .to_string_lossy()
            .into_owned();
        if target.exists() {
            if !target.is_dir() {
                bail!("--out {}: exists and is not a folder", target.display());
            }
            let mut entries = fs::read_dir(target).with_context(|| format!("reading {}", target.display()))?;
            let empty = entries.next().is_none();
            let ours = MARKERS.iter().any(|m| target.join(m).is_file());
            if !empty && !ours && !force {
                bail!(
                    "--out {}: the folder has files that are not an omnitrack run's; give --force to replace it, or another --out",
                    target.display()
                );
            }
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
        let dir = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if dir.exists() {
            fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        fs::create_dir(&dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(Self { target: target.to_path_buf(), dir, committed: false })
    }

    /// Where to write now.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Where the files will be once committed.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Puts the finished folder in place of the target (an old one is replaced whole).
    pub fn commit(mut self) -> Result<()> {
        if cancelled() {
            bail!("interrupted: {} left as it was", self.target.display());
        }
        if self.target.exists() {
            let old = self.dir.with_file_name(format!(
                ".{}.old-{}",
                self.target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                std::process::id()
            ));
            fs::rename(&self.target, &old).with_context(|| format!("moving the old {} aside", self.target.display()))?;
            fs::rename(&self.dir, &self.target).with_context(|| format!("putting {} in place", self.target.display()))?;
            fs::remove_dir_all(&old).with_context(|| format!("removing the old run in {}", old.display()))?;
        } else {
            fs::rename(&self.dir, &self.target).with_context(|| format!("putting {} in place", self.target.display()))?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
}
