//! A scenario file with some of its keys (and its robot's) set from outside: `--vary` draws,
//! Python's `Scenario.with_overrides({"body.mass_kg": 22.0})`.
//!
//! An override is a dotted key of the scenario file (`initial.pose`, `controller.kp`,
//! `obstacle[0].height_m`) or of its robot file (`body.mass_kg`, `contact.floor_mu`), and a
//! TOML value. It is written into the file's table and the result is read by the same loader
//! as the file itself, so an override is checked exactly as the file would be: an unknown key
//! is refused as unknown, a negative mass by the mass's range, and the message names the key.
//!
//! Robot keys change the **plant's** robot. A controller whose table has no `robot` key would
//! otherwise be built from the plant's robot and so be told every draw; it keeps the robot the
//! file gave it instead (its `robot` key is set to the unchanged file), which is what a study
//! of how a controller holds up across robots and floors needs.
//!
//! [`ScenarioFiles`] holds a scenario's text and every file it reads, so a batch parses from
//! memory, and a scenario can be sent to another process or machine whole (the Python
//! bindings pickle it).

use std::path::Path;

use omnitrack_sim::Scenario;
use serde::{Deserialize, Serialize};

use super::{ConfigError, Folder, Source, invalid, parse, read_text};

/// The top-level keys of a scenario file; any other first segment is a robot file's key.
pub const SCENARIO_SECTIONS: [&str; 14] = [
    "name",
    "description",
    "robot",
    "duration_s",
    "initial",
    "trajectory",
    "controller",
    "plant",
    "preflight",
    "feedback",
    "bridge",
    "obstacle",
    "patch",
    "push",
];

/// The top-level keys of a robot file.
pub const ROBOT_SECTIONS: [&str; 7] = ["name", "description", "body", "wheels", "motor", "friction", "contact"];

/// Controller kinds that take a `robot` key (the others, the open loop, have no model).
const MODEL_CONTROLLERS: [&str; 2] = ["ctlc", "slip-aware"];

/// Appended to the robot path to mark the copy the robot overrides go into.
const MARK: &str = "#with-overrides";

/// One key set from outside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Override {
    /// Dotted key, e.g. `body.mass_kg` or `obstacle[0].height_m`.
    pub key: String,
    /// Its value, in the file's units (the key names them).
    pub value: toml::Value,
}

impl Override {
    /// `key = value` for a number.
    pub fn number(key: &str, value: f64) -> Self {
        Self { key: key.to_string(), value: toml::Value::Float(value) }
    }

    /// Whether the key is a robot file's (else the scenario's).
    fn is_robot(&self) -> bool {
        !SCENARIO_SECTIONS.contains(&first_segment(&self.key))
    }
}

fn first_segment(key: &str) -> &str {
    let head = key.split('.').next().unwrap_or(key);
    head.split('[').next().unwrap_or(head)
}

/// One step of a dotted key: a table key, or a table key and an index into its array.
enum Step<'a> {
    Key(&'a str),
    Index(&'a str, usize),
}

fn steps(key: &str) -> Result<Vec<Step<'_>>, String> {
    // a file's deepest key has 4 parts; a 60,000-deep key once overflowed the stack
    if key.len() > 200 || key.split('.').count() > 16 {
        return Err(format!(
            "a key of {} characters and {} dotted parts: at most 200 and 16 (e.g. body.mass_kg)",
            key.len(),
            key.split('.').count()
        ));
    }
    key.split('.')
        .map(|seg| {
            if seg.is_empty() {
                return Err(format!("`{key}`: an empty part between dots"));
            }
            match seg.split_once('[') {
                None => Ok(Step::Key(seg)),
                Some((name, rest)) => {
                    let i = rest.strip_suffix(']').and_then(|d| d.parse::<usize>().ok());
                    match i {
                        Some(i) if !name.is_empty() => Ok(Step::Index(name, i)),
                        _ => Err(format!("`{key}`: `{seg}` is not `name[index]`")),
                    }
                }
            }
        })
        .collect()
}

/// Sets `key` in `table` to `value`, creating tables on the way (the loader refuses any that
/// the file cannot have).
fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let steps = steps(key)?;
    let (last, path) = steps.split_last().ok_or_else(|| "an empty key".to_string())?;
    let mut t = table;
    for (k, step) in path.iter().enumerate() {
        let here = || key.split('.').take(k + 1).collect::<Vec<_>>().join(".");
        let v = match step {
            Step::Key(name) => t.entry(name.to_string()).or_insert_with(|| toml::Value::Table(Default::default())),
            Step::Index(name, i) => {
                let arr = t.get_mut(*name).and_then(|v| v.as_array_mut()).ok_or_else(|| format!("`{}`: no array `{name}` here", here()))?;
                let n = arr.len();
                arr.get_mut(*i).ok_or_else(|| format!("`{}`: index {i} past the {n} entries", here()))?
            }
        };
        t = v.as_table_mut().ok_or_else(|| format!("`{}` is a value, not a table", here()))?;
    }
    match last {
        Step::Key(name) => {
            if t.get(*name).is_some_and(|v| v.is_table()) && !value.is_table() {
                return Err(format!("`{key}` is a table: set one of its keys"));
            }
            t.insert(name.to_string(), value);
        }
        Step::Index(name, i) => {
            let arr = t.get_mut(*name).and_then(|v| v.as_array_mut()).ok_or_else(|| format!("`{key}`: no array `{name}` here"))?;
            let n = arr.len();
            *arr.get_mut(*i).ok_or_else(|| format!("`{key}`: index {i} past the {n} entries"))? = value;
        }
    }
    Ok(())
}

/// A file a scenario read: the path as the scenario wrote it, its text, its name in messages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceFile {
    /// The path as written in the scenario (`../robots/paper.toml`).
    pub path: String,
    /// Its text.
    pub text: String,
    /// Its name in messages and in a run's `inputs/`.
    pub name: String,
}

/// A scenario's text and every file it reads: loaded once, then parsed from memory with any
/// overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioFiles {
    /// The scenario's name in messages (its path).
    pub name: String,
    /// The folder its relative paths start from (for a file not read yet, e.g. after the
    /// `robot` key was overridden).
    pub dir: String,
    /// Its text.
    pub text: String,
    /// The files it read.
    pub files: Vec<SourceFile>,
}

/// Serves [`ScenarioFiles::files`], then the folder; records what it serves from the folder.
struct Memory<'a> {
    files: &'a [SourceFile],
    folder: Folder,
    read: std::cell::RefCell<Vec<SourceFile>>,
    robot_overrides: &'a [&'a Override],
}

impl Memory<'_> {
    fn plain(&self, path: &str) -> Result<(String, String), ConfigError> {
        if let Some(f) = self.files.iter().find(|f| f.path == path) {
            return Ok((f.text.clone(), f.name.clone()));
        }
        let (text, name) = self.folder.read(path)?;
        self.read.borrow_mut().push(SourceFile { path: path.to_string(), text: text.clone(), name: name.clone() });
        Ok((text, name))
    }
}

impl Source for Memory<'_> {
    fn read(&self, path: &str) -> Result<(String, String), ConfigError> {
        let Some(base) = path.strip_suffix(MARK) else { return self.plain(path) };
        let (text, name) = self.plain(base)?;
        let mut table: toml::Table = parse(&text, &name)?;
        for o in self.robot_overrides {
            set(&mut table, &o.key, o.value.clone()).map_err(|m| invalid(&name, format!("override {m}")))?;
        }
        let text = toml::to_string(&table).map_err(|e| invalid(&name, format!("with overrides: {e}")))?;
        Ok((text, format!("{name} (with overrides)")))
    }

    fn dir(&self) -> std::path::PathBuf {
        self.folder.dir()
    }
}

impl ScenarioFiles {
    /// Reads the scenario at `path` and every file it names (checking them all).
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let name = path.display().to_string();
        let text = read_text(path, &name)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut me = Self { name, dir: dir.display().to_string(), text, files: Vec::new() };
        let (_, read) = me.load_recording(&[])?;
        me.files = read;
        Ok(me)
    }

    /// The scenario with `overrides` applied, checked as a file would be.
    pub fn load(&self, overrides: &[Override]) -> Result<Scenario, ConfigError> {
        Ok(self.load_recording(overrides)?.0)
    }

    /// [`Self::load`], and every file it was made from, the scenario first: (name, text), the
    /// overridden ones as changed.
    pub fn load_with_inputs(&self, overrides: &[Override]) -> Result<(Scenario, Vec<(String, String)>), ConfigError> {
        let robot: Vec<&Override> = overrides.iter().filter(|o| o.is_robot()).collect();
        let (text, name) = self.overridden_text(overrides)?;
        let rec = super::Recording::new(self.memory(&robot));
        let s = super::scenario_from_str(&text, &name, &rec)?;
        let mut files = vec![(name, text)];
        files.extend(rec.into_files());
        Ok((s, files))
    }

    fn memory<'a>(&'a self, robot_overrides: &'a [&'a Override]) -> Memory<'a> {
        Memory { files: &self.files, folder: Folder(self.dir.clone().into()), read: Default::default(), robot_overrides }
    }

    fn load_recording(&self, overrides: &[Override]) -> Result<(Scenario, Vec<SourceFile>), ConfigError> {
        let robot: Vec<&Override> = overrides.iter().filter(|o| o.is_robot()).collect();
        let (text, name) = self.overridden_text(overrides)?;
        let memory = self.memory(&robot);
        let s = super::scenario_from_str(&text, &name, &memory)?;
        Ok((s, memory.read.into_inner()))
    }

    /// The scenario's text with its own overrides set and, if there are robot overrides, its
    /// `robot` key pointing at the overridden copy (the controller keeping the original).
    fn overridden_text(&self, overrides: &[Override]) -> Result<(String, String), ConfigError> {
        if overrides.is_empty() {
            return Ok((self.text.clone(), self.name.clone()));
        }
        let name = format!("{} (with overrides)", self.name);
        let mut table: toml::Table = parse(&self.text, &self.name)?;
        let mut robot = false;
        for o in overrides {
            if o.is_robot() {
                if !ROBOT_SECTIONS.contains(&first_segment(&o.key)) {
                    return Err(invalid(
                        &name,
                        format!(
                            "override `{}`: not a key of a scenario file ({}) or of a robot file ({})",
                            o.key,
                            SCENARIO_SECTIONS.join(", "),
                            ROBOT_SECTIONS[2..].join(", ")
                        ),
                    ));
                }
                robot = true;
            } else {
                set(&mut table, &o.key, o.value.clone()).map_err(|m| invalid(&name, format!("override {m}")))?;
            }
        }
        if robot {
            let path = table.get("robot").and_then(|v| v.as_str()).map(str::to_string).ok_or_else(|| invalid(&name, "robot: missing"))?;
            if let Some(c) = table.get_mut("controller").and_then(|v| v.as_table_mut()) {
                let kind = c.get("kind").and_then(|k| k.as_str()).unwrap_or("ctlc");
                if MODEL_CONTROLLERS.contains(&kind) && !c.contains_key("robot") {
                    c.insert("robot".into(), toml::Value::String(path.clone()));
                }
            }
            table.insert("robot".into(), toml::Value::String(format!("{path}{MARK}")));
        }
        let text = toml::to_string(&table).map_err(|e| invalid(&name, format!("{e}")))?;
        Ok((text, name))
    }
}
