//! A run as an MCAP file (the format of ROS 2 bags) with Foxglove's well-known schemas, so
//! Foxglove draws it without plugins: the robot in 3-D, its wheels' forces and slip as arrows,
//! the reference and actual paths, the obstacles and floor patches, and every column of the
//! log as a time series, all on the simulation clock (t = 0 at 0 ns).
//!
//! Channels (JSON-encoded, each with its JSON Schema):
//!
//! | topic | schema | rate |
//! | --- | --- | --- |
//! | `/tf` | `foxglove.FrameTransform`: `world` → `base_link` (the true pose) | every scene frame |
//! | `/scene/world` | `foxglove.SceneUpdate`: floor, patches (shaded by μ), obstacles, the reference path | once, at t = 0 |
//! | `/scene/robot` | `foxglove.SceneUpdate` in `base_link`: the body's outline, its heading, the wheels; per wheel the traction force (N) and the slip (m/s) as arrows along its drive direction | every scene frame |
//! | `/scene/trail` | `foxglove.SceneUpdate`: the actual path, one segment per frame (kept) | every scene frame |
//! | `/log` | `omnitrack.LogRow`: every number of log.csv under its column name | every logged sample |
//!
//! Scene frames go at [`SCENE_HZ`] (or the log's rate if slower); the log rows at the rate the
//! log was kept. The file is built from a run's log, so it can be written for any run after
//! the fact.

use std::collections::BTreeMap;
use std::fs;
use std::io::BufWriter;
use std::path::Path;

use anyhow::{Context, Result, bail};
use omnitrack_core::Trajectory;
use omnitrack_sim::{PlantSpec, RunResult, Scenario};
use serde_json::{Value, json};

/// Frames of the 3-D scene per simulated second.
pub const SCENE_HZ: f64 = 50.0;

/// Traction force drawn per metre of arrow, N.
pub const NEWTONS_PER_M: f64 = 100.0;

/// Slip drawn per metre of arrow, m/s.
pub const SLIP_M_S_PER_M: f64 = 1.0;

/// What a written file holds: messages per topic.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// (topic, schema name, messages), in channel order.
    pub channels: Vec<(String, String, usize)>,
}

fn ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

fn stamp(t_s: f64) -> Value {
    let n = ns(t_s);
    json!({"sec": n / 1_000_000_000, "nsec": n % 1_000_000_000})
}

fn quat_z(theta: f64) -> Value {
    let (s, c) = (0.5 * theta).sin_cos();
    json!({"x": 0.0, "y": 0.0, "z": s, "w": c})
}

fn pose(x: f64, y: f64, z: f64, theta: f64) -> Value {
    json!({"position": {"x": x, "y": y, "z": z}, "orientation": quat_z(theta)})
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn duration_zero() -> Value {
    json!({"sec": 0, "nsec": 0})
}

/// A scene entity with the given primitives (the others empty).
fn entity(t_s: f64, frame: &str, id: &str, frame_locked: bool, parts: &[(&str, Vec<Value>)]) -> Value {
    let mut e = json!({
        "timestamp": stamp(t_s),
        "frame_id": frame,
        "id": id,
        "lifetime": duration_zero(),
        "frame_locked": frame_locked,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
    });
    for (k, v) in parts {
        e[*k] = Value::Array(v.clone());
    }
    e
}

fn line(points: &[(f64, f64)], z: f64, thickness: f64, c: Value, kind: u8) -> Value {
    json!({
        "type": kind,
        "pose": pose(0.0, 0.0, 0.0, 0.0),
        "thickness": thickness,
        "scale_invariant": true,
        "points": points.iter().map(|(x, y)| json!({"x": x, "y": y, "z": z})).collect::<Vec<_>>(),
        "color": c,
        "colors": [],
        "indices": [],
    })
}

fn cube(x: f64, y: f64, z: f64, theta: f64, size: [f64; 3], c: Value) -> Value {
    json!({"pose": pose(x, y, z, theta), "size": {"x": size[0], "y": size[1], "z": size[2]}, "color": c})
}

fn arrow(x: f64, y: f64, z: f64, theta: f64, length: f64, c: Value) -> Value {
    // an arrow points along its pose's +x: a negative length turns it round
    let (theta, length) = if length < 0.0 { (theta + std::f64::consts::PI, -length) } else { (theta, length.abs()) };
    let head = (0.3 * length).min(0.04);
    json!({
        "pose": pose(x, y, z, theta),
        "shaft_length": (length - head).max(0.0),
        "shaft_diameter": 0.012,
        "head_length": head,
        "head_diameter": 0.03,
        "color": c,
    })
}

// --- JSON Schemas of the Foxglove messages used (field names as Foxglove's schemas have them)

fn schema_time() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}})
}

fn schema_vec3() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

fn schema_quat() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}})
}

fn schema_pose() -> Value {
    json!({"type": "object", "properties": {"position": schema_vec3(), "orientation": schema_quat()}})
}

fn schema_color() -> Value {
    json!({"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}})
}

fn schema_frame_transform() -> Value {
    json!({
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": schema_time(),
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": schema_vec3(),
            "rotation": schema_quat(),
        }
    })
}

fn schema_scene_update() -> Value {
    let arr = |items: Value| json!({"type": "array", "items": items});
    let arrow = json!({"type": "object", "properties": {
        "pose": schema_pose(), "shaft_length": {"type": "number"}, "shaft_diameter": {"type": "number"},
        "head_length": {"type": "number"}, "head_diameter": {"type": "number"}, "color": schema_color()}});
    let cube = json!({"type": "object", "properties": {"pose": schema_pose(), "size": schema_vec3(), "color": schema_color()}});
    let sphere = cube.clone();
    let cylinder = json!({"type": "object", "properties": {"pose": schema_pose(), "size": schema_vec3(),
        "bottom_scale": {"type": "number"}, "top_scale": {"type": "number"}, "color": schema_color()}});
    let line = json!({"type": "object", "properties": {
        "type": {"type": "integer", "oneOf": [{"title": "LINE_STRIP", "const": 0}, {"title": "LINE_LOOP", "const": 1}, {"title": "LINE_LIST", "const": 2}]},
        "pose": schema_pose(), "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
        "points": arr(schema_vec3()), "color": schema_color(), "colors": arr(schema_color()), "indices": arr(json!({"type": "integer"}))}});
    let triangle = json!({"type": "object", "properties": {"pose": schema_pose(), "points": arr(schema_vec3()),
        "color": schema_color(), "colors": arr(schema_color()), "indices": arr(json!({"type": "integer"}))}});
    let text = json!({"type": "object", "properties": {"pose": schema_pose(), "billboard": {"type": "boolean"},
        "font_size": {"type": "number"}, "scale_invariant": {"type": "boolean"}, "color": schema_color(), "text": {"type": "string"}}});
    let model = json!({"type": "object", "properties": {"pose": schema_pose(), "scale": schema_vec3(), "color": schema_color(),
        "override_color": {"type": "boolean"}, "url": {"type": "string"}, "media_type": {"type": "string"},
        "data": {"type": "string", "contentEncoding": "base64"}}});
    let kv = json!({"type": "object", "properties": {"key": {"type": "string"}, "value": {"type": "string"}}});
    let entity = json!({"type": "object", "properties": {
        "timestamp": schema_time(), "frame_id": {"type": "string"}, "id": {"type": "string"}, "lifetime": schema_time(),
        "frame_locked": {"type": "boolean"}, "metadata": arr(kv), "arrows": arr(arrow), "cubes": arr(cube), "spheres": arr(sphere),
        "cylinders": arr(cylinder), "lines": arr(line), "triangles": arr(triangle), "texts": arr(text), "models": arr(model)}});
    let deletion = json!({"type": "object", "properties": {"timestamp": schema_time(),
        "type": {"type": "integer", "oneOf": [{"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]}, "id": {"type": "string"}}});
    json!({
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {"deletions": arr(deletion), "entities": arr(entity)}
    })
}

fn schema_log_row(columns: &[String]) -> Value {
    let props: serde_json::Map<String, Value> = columns.iter().map(|c| (c.clone(), json!({"type": "number"}))).collect();
    json!({"title": "omnitrack.LogRow", "description": "One sample of an omnitrack run's log.csv (SI units)", "type": "object", "properties": props})
}

struct Out<W: std::io::Write + std::io::Seek> {
    w: ::mcap::Writer<W>,
    counts: Vec<(u16, String, String, usize)>,
}

impl<W: std::io::Write + std::io::Seek> Out<W> {
    fn channel(&mut self, topic: &str, schema: &Value) -> Result<u16> {
        let name = schema["title"].as_str().unwrap_or("").to_string();
        let sid = self.w.add_schema(&name, "jsonschema", serde_json::to_string(schema)?.as_bytes())?;
        let cid = self.w.add_channel(sid, topic, "json", &BTreeMap::new())?;
        self.counts.push((cid, topic.to_string(), name, 0));
        Ok(cid)
    }

    fn write(&mut self, channel: u16, t_s: f64, msg: &Value) -> Result<()> {
        let entry = self.counts.iter_mut().find(|c| c.0 == channel).context("a channel added before")?;
        let header =
            ::mcap::records::MessageHeader { channel_id: channel, sequence: entry.3 as u32, log_time: ns(t_s), publish_time: ns(t_s) };
        entry.3 += 1;
        self.w.write_to_known_channel(&header, serde_json::to_string(msg)?.as_bytes())?;
        Ok(())
    }
}

/// Writes `result`'s run of `s` to `path` as MCAP (see the [module](self)).
pub fn write(path: &Path, s: &Scenario, result: &RunResult) -> Result<Written> {
    let log = &result.log;
    if log.is_empty() {
        bail!("--mcap: the run kept no log to draw");
    }
    let file = fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut out = Out { w: ::mcap::Writer::new(BufWriter::new(file))?, counts: Vec::new() };
    let col = |name: &str| log.column(name).with_context(|| format!("the log has no `{name}` column"));
    let (t, x, y, th) = (col("t")?, col("x")?, col("y")?, col("theta")?);
    let n = result.wheel_count;
    let wheel_cols = |name: &str| (1..=n).map(|i| log.column(&format!("{name}{i}"))).collect::<Option<Vec<_>>>();
    let (slip, force) = (wheel_cols("slip"), wheel_cols("f"));

    let tf = out.channel("/tf", &schema_frame_transform())?;
    let world = out.channel("/scene/world", &schema_scene_update())?;
    let robot = out.channel("/scene/robot", &schema_scene_update())?;
    let trail = out.channel("/scene/trail", &schema_scene_update())?;
    let rows = out.channel("/log", &schema_log_row(log.columns()))?;
    out.write(world, 0.0, &json!({"deletions": [], "entities": world_entities(s, &x, &y)}))?;
    let drawing = RobotDrawing::of(&s.robot);

    // scene frames at SCENE_HZ: the log's rows nearest each frame time
    let step_s = 1.0 / SCENE_HZ;
    let mut next = 0.0;
    let mut last_trail: Option<(f64, f64)> = None;
    for i in 0..t.len() {
        let last = i + 1 == t.len();
        if t[i] + 1e-12 < next && !last {
            continue;
        }
        next = t[i] + step_s;
        out.write(
            tf,
            t[i],
            &json!({
                "timestamp": stamp(t[i]), "parent_frame_id": "world", "child_frame_id": "base_link",
                "translation": {"x": x[i], "y": y[i], "z": 0.0}, "rotation": quat_z(th[i]),
            }),
        )?;
        let e = drawing.entity(t[i], slip.as_deref().zip(force.as_deref()).map(|(sl, f)| (sl, f, i)));
        out.write(robot, t[i], &json!({"deletions": [], "entities": [e]}))?;
        let here = (x[i], y[i]);
        if let Some(prev) = last_trail {
            let seg = entity(
                t[i],
                "world",
                &format!("trail-{i}"),
                false,
                &[("lines", vec![line(&[prev, here], 0.004, 3.0, color(0.85, 0.1, 0.1, 1.0), 0)])],
            );
            out.write(trail, t[i], &json!({"deletions": [], "entities": [seg]}))?;
        }
        last_trail = Some(here);
    }

    // every logged sample, every column
    let columns = log.columns();
    for i in 0..log.len() {
        let row = log.row(i);
        let m: serde_json::Map<String, Value> =
            columns.iter().zip(row).map(|(c, v)| (c.clone(), json!(if v.is_finite() { Some(*v) } else { None }))).collect();
        out.write(rows, row[0], &Value::Object(m))?;
    }
    let counts = out.counts.iter().map(|(_, t, s, n)| (t.clone(), s.clone(), *n)).collect();
    out.w.finish()?;
    Ok(Written { channels: counts })
}

/// The world's entities: the floor (sized to the path and the reference with a margin), its
/// patches and obstacles, the reference path over the whole run.
fn world_entities(s: &Scenario, x: &[f64], y: &[f64]) -> Vec<Value> {
    let floor_mu = match &s.plant {
        PlantSpec::Slipping { slip, .. } => Some(slip.contact.floor_mu),
        _ => None,
    };
    // the world: floor, patches, obstacles, the reference path over the whole run
    let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
    let samples = 400usize;
    let reference: Vec<(f64, f64)> = (0..=samples)
        .map(|k| {
            let p = s.trajectory.sample(s.duration_s * k as f64 / samples as f64).pose_world;
            (p.x, p.y)
        })
        .collect();
    for &(px, py) in reference.iter().chain(x.iter().zip(y).map(|(a, b)| (*a, *b)).collect::<Vec<_>>().iter()) {
        lo = (lo.0.min(px), lo.1.min(py));
        hi = (hi.0.max(px), hi.1.max(py));
    }
    let margin = 0.5;
    let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
    let floor = [hi.0 - lo.0 + 2.0 * margin, hi.1 - lo.1 + 2.0 * margin, 0.002];
    let mut cubes = vec![cube(cx, cy, -0.001, 0.0, floor, color(0.85, 0.85, 0.82, 1.0))];
    let mut texts = Vec::new();
    if let PlantSpec::Slipping { terrain, .. } = &s.plant {
        for p in &terrain.patches {
            // darker for less grip: μ 0 black-blue, the floor's μ the floor's grey
            let shade = (p.mu / floor_mu.unwrap_or(1.0).max(1e-9)).clamp(0.0, 1.0);
            cubes.push(cube(
                p.center_m[0],
                p.center_m[1],
                0.0005,
                0.0,
                [p.size_m[0], p.size_m[1], 0.001],
                color(0.3 + 0.5 * shade, 0.4 + 0.4 * shade, 0.9, 0.9),
            ));
            texts.push(json!({"pose": pose(p.center_m[0], p.center_m[1], 0.05, 0.0), "billboard": true, "font_size": 14.0,
                "scale_invariant": true, "color": color(0.1, 0.1, 0.4, 1.0), "text": format!("mu {}", p.mu)}));
        }
        for o in &terrain.obstacles {
            cubes.push(cube(
                o.center_m[0],
                o.center_m[1],
                0.5 * o.height_m,
                0.0,
                [o.size_m[0], o.size_m[1], o.height_m],
                color(0.55, 0.35, 0.2, 1.0),
            ));
        }
    }
    vec![
        entity(0.0, "world", "floor", false, &[("cubes", cubes), ("texts", texts)]),
        entity(0.0, "world", "reference", false, &[("lines", vec![line(&reference, 0.003, 3.0, color(0.1, 0.4, 0.9, 0.9), 0)])]),
    ]
}

/// The log's per-wheel slip and hub-force columns (wheel, then row) and the row to draw.
type WheelLogs<'a> = (&'a [Vec<f64>], &'a [Vec<f64>], usize);

/// The robot as drawn in its own frame: a ring through the wheels, a plate, the wheels and,
/// where the log has them, each wheel's hub force and slip.
struct RobotDrawing<'a> {
    robot: &'a omnitrack_sim::RobotSpec,
    radius: f64,
    reach: f64,
    body_z: f64,
    outline: Vec<(f64, f64)>,
}

impl<'a> RobotDrawing<'a> {
    fn of(r: &'a omnitrack_sim::RobotSpec) -> Self {
        let radius = r.params.wheel_radius;
        let reach = r.wheel_positions_m.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
        let outline: Vec<(f64, f64)> = (0..48)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 48.0;
                (reach * a.cos(), reach * a.sin())
            })
            .collect();
        Self { robot: r, radius, reach, body_z: 2.0 * radius, outline }
    }

    /// The robot's entity at `t`; `wheel_logs`: the log's slip and force columns and the row.
    fn entity(&self, t: f64, wheel_logs: Option<WheelLogs<'_>>) -> Value {
        let (r, radius, reach, body_z) = (self.robot, self.radius, self.reach, self.body_z);
        let mut wheels = Vec::new();
        let mut arrows = vec![arrow(0.0, 0.0, body_z + 0.01, 0.0, reach * 1.2, color(0.9, 0.2, 0.1, 1.0))];
        for (k, (p, d)) in r.wheel_positions_m.iter().zip(&r.drive_directions).enumerate() {
            let a = d[1].atan2(d[0]);
            wheels.push(cube(p[0], p[1], radius, a, [2.0 * radius, 0.03, 2.0 * radius], color(0.15, 0.15, 0.15, 1.0)));
            if let Some((sl, f, i)) = wheel_logs {
                // the plant's hub force (log column f_i) and slip, along the drive direction
                arrows.push(arrow(p[0], p[1], 0.01, a, f[k][i] / NEWTONS_PER_M, color(0.1, 0.7, 0.2, 1.0)));
                arrows.push(arrow(p[0], p[1], 2.0 * radius + 0.02, a, sl[k][i] / SLIP_M_S_PER_M, color(0.95, 0.6, 0.0, 1.0)));
            }
        }
        let plate = cube(0.0, 0.0, body_z, 0.0, [1.6 * reach, 1.6 * reach, 0.01], color(0.3, 0.5, 0.8, 0.35));
        entity(
            t,
            "base_link",
            "robot",
            true,
            &[
                ("cubes", std::iter::once(plate).chain(wheels).collect()),
                ("lines", vec![line(&self.outline, body_z, 2.0, color(0.1, 0.2, 0.5, 1.0), 1)]),
                ("arrows", arrows),
            ],
        )
    }
}

/// The summary of an MCAP file: (topic, schema name, messages) per channel, and the first and
/// last message time, ns. For tests and for checking a file.
pub fn read_back(path: &Path) -> Result<(Written, u64, u64)> {
    let bytes = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let mut per: Vec<(String, String, usize)> = Vec::new();
    let (mut first, mut last) = (u64::MAX, 0u64);
    for m in ::mcap::MessageStream::new(&bytes)? {
        let m = m?;
        let schema = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        match per.iter_mut().find(|p| p.0 == m.channel.topic) {
            Some(p) => p.2 += 1,
            None => per.push((m.channel.topic.clone(), schema, 1)),
        }
        first = first.min(m.log_time);
        last = last.max(m.log_time);
    }
    Ok((Written { channels: per }, first, last))
}
