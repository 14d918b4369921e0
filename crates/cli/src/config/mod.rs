//! Reading robots and scenarios from TOML files, converting to SI at the edge.
//!
//! Every error names the file and the key (`body.mass_kg`), and, for a bad value, the
//! allowed range. Unknown keys are errors: a misspelt key never silently falls back to a
//! default.
//!
//! A scenario's tables are the simulator's: `[feedback]` is `FeedbackSpec`, `[controller]`
//! `spec::controller::ControllerTable`, `[plant]` `spec::plant::PlantTable`, `[trajectory]`
//! `spec::trajectory::TrajectoryTable`, `[contact]` `SlipParams`, `[[obstacle]]` `Obstacle`,
//! each with the rules about it; the simulator's refusals (`SpecError`) are said here with
//! the file's name. What stays here is loading: paths, `file:line:col`, the file's keys in
//! messages, alternative unit keys (`k3_v_per_rpm`), and the robot file.
//!
//! - [`robot`]: robot files, and [`robot::ROBOT_KEYS`], the table of their keys
//! - [`scenario`]: scenario files (the robot files they name, terrain, `[bridge]`)
//! - [`overrides`]: dotted keys set from outside (`--vary`, Python), checked as the files are

use std::path::PathBuf;

use omnitrack_core::ParamError;
use omnitrack_core::error::Domain;
use serde::de::DeserializeOwned;

pub mod overrides;
pub mod robot;
pub mod scenario;

pub use robot::load_robot;
pub use scenario::{BridgeFile, load_bridge, load_scenario, load_scenario_with_inputs, scenario_from_str};

/// A config that cannot be used, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {error}")]
    Read {
        /// The file.
        file: String,
        /// Why (said in the message, so not a `source`).
        error: std::io::Error,
    },
    /// Not TOML, or not the expected shape (unknown or missing key, wrong type).
    #[error("{file}{location}: {key}{message}")]
    Parse {
        /// The file.
        file: String,
        /// `:line:column`, when known.
        location: String,
        /// `key: `, when known.
        key: String,
        /// The parser's words.
        message: String,
    },
    /// A value outside its range.
    #[error("{file}: {key} = {}: must be {domain}{unit}", omnitrack_core::error::Short(*.value))]
    Range {
        /// The file.
        file: String,
        /// The key, dotted.
        key: String,
        /// The value as written.
        value: f64,
        /// " (unit)" or "".
        unit: String,
        /// The allowed range.
        domain: Domain,
    },
    /// Anything else wrong with the content.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

pub(crate) fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigError> {
    let to_err = |e: toml::de::Error, key: String| {
        let location = e
            .span()
            .map(|sp| {
                let before = &text[..sp.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(":{line}:{col}")
            })
            .unwrap_or_default();
        ConfigError::Parse { file: file.to_string(), location, key, message: e.message().to_string() }
    };
    let de = toml::Deserializer::parse(text).map_err(|e| to_err(e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let key = if path == "." || path.is_empty() { String::new() } else { format!("{path}: ") };
        let mut err = to_err(e.into_inner(), key);
        if let ConfigError::Parse { message, .. } = &mut err
            && message.starts_with("unknown field")
            && let Some(kind) = kind_at(text, &path)
        {
            message.push_str(&format!(" (with kind = \"{kind}\")"));
        }
        err
    })
}

/// The `kind` of the table at dotted `path` in `text`, if it has one: the keys a table may
/// have depend on it, so a message about an unknown key says which kind it was read as.
fn kind_at(text: &str, path: &str) -> Option<String> {
    let root = toml::Value::Table(text.parse().ok()?);
    let table = path.split('.').filter(|s| !s.is_empty()).try_fold(&root, |v, seg| v.get(seg))?;
    table.get("kind")?.as_str().map(str::to_string)
}

/// A core range error `e` said in the file's terms: its `key` and its unit (`factor` SI per
/// file unit).
pub(crate) fn range_err_key(file: &str, key: String, e: ParamError, factor: f64, unit: &str) -> ConfigError {
    ConfigError::Range {
        file: file.to_string(),
        key,
        value: e.value / factor,
        unit: if unit.is_empty() { String::new() } else { format!(" ({unit})") },
        domain: e.domain,
    }
}

/// [`range_err_key`] for a key `prefix.field`.
pub(crate) fn range_err(file: &str, prefix: &str, e: ParamError, factor: f64, unit: &str) -> ConfigError {
    let key = if prefix.is_empty() { e.field.to_string() } else { format!("{prefix}.{}", e.field) };
    range_err_key(file, key, e, factor, unit)
}

/// A simulator spec's refusal said in the file's terms.
pub(crate) fn spec_err(file: &str, e: omnitrack_sim::spec::error::SpecError) -> ConfigError {
    match e {
        omnitrack_sim::spec::error::SpecError::Range { key, error, unit } => range_err_key(file, key, error, 1.0, unit),
        omnitrack_sim::spec::error::SpecError::Invalid(m) => invalid(file, m),
    }
}

pub(crate) fn invalid(file: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { file: file.to_string(), message: message.into() }
}

/// Which kind of file `text` is, if it is plainly the other kind: a scenario has a
/// `[controller]` or `[trajectory]` table (or a `robot` key), a robot a `[motor]` table.
fn looks_like(text: &str) -> Option<&'static str> {
    let t: toml::Table = text.parse().ok()?;
    if t.contains_key("controller") || t.contains_key("trajectory") || t.get("robot").is_some_and(|v| v.is_str()) {
        Some("scenario")
    } else if t.contains_key("motor") && t.contains_key("wheels") {
        Some("robot")
    } else {
        None
    }
}

/// Refuses `text` when it is plainly the other kind of file than `expected` ("robot" or
/// "scenario"), saying so and naming an example of the right one.
pub(crate) fn expect_kind(text: &str, file: &str, expected: &str) -> Result<(), ConfigError> {
    let (other, has, example) = match expected {
        "robot" => ("scenario", "a [controller], [trajectory] or `robot` entry", "configs/robots/paper.toml"),
        _ => ("robot", "[motor] and [wheels] tables", "configs/scenarios/fig5.toml"),
    };
    if looks_like(text) == Some(other) {
        return Err(invalid(file, format!("this is a {other} file (it has {has}); a {expected} file is expected here (e.g. {example})")));
    }
    Ok(())
}

/// Where a scenario's robot files come from: the file system, or (for the shipped
/// scenarios) text compiled into the program.
pub trait Source {
    /// The text of `path` (relative paths are relative to the scenario's folder), and the
    /// name to use for it in messages.
    fn read(&self, path: &str) -> Result<(String, String), ConfigError>;

    /// The scenario's folder, where relative paths start (an external controller runs there).
    fn dir(&self) -> PathBuf {
        PathBuf::from(".")
    }
}

/// The largest config file read, bytes: far beyond any real one, and a guard against
/// `robot = "/dev/zero"`.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// A config file's text, refused past [`MAX_CONFIG_BYTES`]; `name` names it in errors.
pub(crate) fn read_text(path: &std::path::Path, name: &str) -> Result<String, ConfigError> {
    use std::io::Read as _;
    let read_err = |error| ConfigError::Read { file: name.to_string(), error };
    let f = std::fs::File::open(path).map_err(read_err)?;
    let mut bytes = Vec::new();
    f.take(MAX_CONFIG_BYTES + 1).read_to_end(&mut bytes).map_err(read_err)?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        return Err(invalid(name, format!("larger than {} KiB: not a config file", MAX_CONFIG_BYTES / 1024)));
    }
    String::from_utf8(bytes).map_err(|e| invalid(name, format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))
}

/// The longest `name` (it titles every plot) and `description`, characters.
pub const MAX_NAME_CHARS: usize = 200;

/// Refuses a `name` or `description` longer than [`MAX_NAME_CHARS`] (×10 for a description).
pub(crate) fn check_name(file: &str, key: &str, v: Option<&str>) -> Result<(), ConfigError> {
    let max = if key == "description" { 10 * MAX_NAME_CHARS } else { MAX_NAME_CHARS };
    match v {
        Some(t) if t.chars().count() > max => Err(invalid(file, format!("{key}: {} characters; at most {max}", t.chars().count()))),
        _ => Ok(()),
    }
}

/// A source that keeps every file it gives (name and text), so a run's output can carry
/// the files it was made from.
pub struct Recording<S> {
    inner: S,
    files: std::cell::RefCell<Vec<(String, String)>>,
}

impl<S: Source> Recording<S> {
    /// Records what `inner` gives.
    pub fn new(inner: S) -> Self {
        Self { inner, files: Default::default() }
    }

    /// Every file read, in order, each once: (name, text).
    pub fn into_files(self) -> Vec<(String, String)> {
        self.files.into_inner()
    }
}

impl<S: Source> Source for Recording<S> {
    fn read(&self, path: &str) -> Result<(String, String), ConfigError> {
        let got = self.inner.read(path)?;
        let mut files = self.files.borrow_mut();
        if !files.iter().any(|(n, _)| *n == got.1) {
            files.push((got.1.clone(), got.0.clone()));
        }
        Ok(got)
    }

    fn dir(&self) -> PathBuf {
        self.inner.dir()
    }
}

/// Files relative to a folder.
pub struct Folder(pub PathBuf);

impl Source for Folder {
    fn read(&self, path: &str) -> Result<(String, String), ConfigError> {
        let p = self.0.join(path);
        let name = p.display().to_string();
        let text = read_text(&p, &name)?;
        Ok((text, name))
    }

    fn dir(&self) -> PathBuf {
        if self.0.as_os_str().is_empty() { PathBuf::from(".") } else { self.0.clone() }
    }
}
