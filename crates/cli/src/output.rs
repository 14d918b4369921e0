//! Output folders that are either complete or untouched.
//!
//! A run writes into a hidden sibling of its folder (`.NAME.partial-PID`), which replaces the
//! folder only once everything is written, `summary.json` last. A run that fails, is killed or
//! is interrupted (Ctrl-C, SIGTERM, SIGHUP) leaves the folder as it was; an old run's folder is
//! replaced whole, never mixed with the new files. A folder is taken for an omnitrack run's only
//! if it holds the mark the program writes into every folder it makes ([`MARK`]); any other
//! folder with files in it is refused unless `--force`. A staging folder left by a run that was
//! killed (kill -9, a crash, a power cut) is removed by the next run into the same place.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, bail};

/// Set by the interrupt handler; runs stop at their next sample, and nothing is committed.
pub static CANCEL: AtomicBool = AtomicBool::new(false);

/// How long a command has after an interrupt to stop by itself before the handler removes
/// its staging folders and exits (130): whatever stage it is in, it is gone within this.
pub const GRACE: Duration = Duration::from_millis(400);

/// The staging folders now being written, removed by the handler if the grace runs out; the
/// lock is also held while a folder is put in place, so an exit never comes between the two
/// renames of [`Staging::commit`].
static STAGED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The file that marks a folder as written by omnitrack (its content says by which command).
pub const MARK: &str = ".omnitrack-run";

/// Installs the interrupt handler (Ctrl-C, SIGTERM and SIGHUP alike): the first signal stops
/// the command cleanly (the output folder stays as it was); if it has not stopped within
/// [`GRACE`], or at a second signal, its staging folders are removed and it exits at once.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            eprintln!("\ninterrupted again: exiting now");
            exit_now();
        }
        eprintln!("\ninterrupted: stopping");
        std::thread::spawn(|| {
            std::thread::sleep(GRACE);
            exit_now();
        });
    });
}

/// Removes the staging folders and exits 130; waits for a commit under way to finish.
fn exit_now() -> ! {
    let staged = STAGED.lock().unwrap_or_else(|e| e.into_inner());
    for d in staged.iter() {
        let _ = fs::remove_dir_all(d);
    }
    std::process::exit(130);
}

/// Whether the command was interrupted.
pub fn cancelled() -> bool {
    CANCEL.load(Ordering::SeqCst)
}

/// A folder being written; [`Staging::commit`] puts it in place.
pub struct Staging {
    target: PathBuf,
    dir: PathBuf,
    committed: bool,
}

/// Whether the process `pid` is alive (Linux: `/proc`; elsewhere it is taken to be, so a
/// staging folder is never removed from under a run).
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// Removes `parent/.NAME.partial-PID` and `.NAME.old-PID` folders whose process is gone.
fn clean_dead(parent: &Path, name: &str) {
    let Ok(entries) = fs::read_dir(parent) else { return };
    for e in entries.flatten() {
        let file = e.file_name();
        let file = file.to_string_lossy();
        let Some(rest) = file.strip_prefix(&format!(".{name}.")) else { continue };
        let pid = rest.strip_prefix("partial-").or_else(|| rest.strip_prefix("old-"));
        if let Some(pid) = pid.and_then(|p| p.parse::<u32>().ok())
            && pid != std::process::id()
            && !alive(pid)
        {
            let _ = fs::remove_dir_all(e.path());
        }
    }
}

impl Staging {
    /// Starts writing the output folder `target`. Refused at once (before any work) if
    /// `target` is a file, or a folder with files that omnitrack did not mark as its own,
    /// unless `force`. Staging folders left by dead runs into `target` are removed.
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
            let ours = target.join(MARK).is_file();
            if !empty && !ours && !force {
                bail!(
                    "--out {}: the folder has files and was not written by omnitrack (no {MARK} in it); give --force to replace it, or another --out",
                    target.display()
                );
            }
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
        clean_dead(&parent, &name);
        let dir = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if dir.exists() {
            fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        {
            let mut staged = STAGED.lock().unwrap_or_else(|e| e.into_inner());
            fs::create_dir(&dir).with_context(|| format!("creating {}", dir.display()))?;
            staged.push(dir.clone());
        }
        let command: Vec<String> = std::env::args().skip(1).collect();
        fs::write(dir.join(MARK), format!("written by omnitrack {}: {}\n", env!("CARGO_PKG_VERSION"), command.join(" ")))
            .with_context(|| format!("writing {}", dir.join(MARK).display()))?;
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
        let old = self.dir.with_file_name(format!(
            ".{}.old-{}",
            self.target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            std::process::id()
        ));
        let replaced = {
            // an interrupt's exit waits for this: the target is never left missing
            let mut staged = STAGED.lock().unwrap_or_else(|e| e.into_inner());
            if cancelled() {
                bail!("interrupted: {} left as it was", self.target.display());
            }
            let replaced = self.target.exists();
            if replaced {
                fs::rename(&self.target, &old).with_context(|| format!("moving the old {} aside", self.target.display()))?;
            }
            fs::rename(&self.dir, &self.target).with_context(|| format!("putting {} in place", self.target.display()))?;
            staged.retain(|d| d != &self.dir);
            if replaced {
                staged.push(old.clone());
            }
            replaced
        };
        self.committed = true;
        if replaced {
            fs::remove_dir_all(&old).with_context(|| format!("removing the old run in {}", old.display()))?;
            STAGED.lock().unwrap_or_else(|e| e.into_inner()).retain(|d| d != &old);
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let mut staged = STAGED.lock().unwrap_or_else(|e| e.into_inner());
            let _ = fs::remove_dir_all(&self.dir);
            staged.retain(|d| d != &self.dir);
        }
    }
}
