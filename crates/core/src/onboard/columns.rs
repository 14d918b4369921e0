//! The one schema of a row of measurements: which column holds the time, each wheel (spins
//! `w1..wN` in rad/s, or encoder counts `c1..cN`), the gyro, a pose measurement (`x y theta`)
//! and when it was taken (`pose_t`, default `t`), and, in a recording, each voltage
//! (`u1..uN`). The firmware's and the bridge's input lines and `measurements.csv` are all read
//! through it, so they agree on what a header means; the firmware and the bridge also take a
//! row's values through it ([`Columns::reading`]), so they agree on what a row holds. No
//! allocation.

use nalgebra::{SVector, Vector3};

use super::{Input, Wheels};
use crate::real::Real;

/// The most wheels a row may name.
pub const MAX_WHEELS: usize = 8;

/// The most columns a row may have: `t`, the wheels, the voltages, `gyro`, `pose_t`, `x`,
/// `y`, `theta`.
pub const MAX_COLUMNS: usize = 2 * MAX_WHEELS + 6;

/// Where each quantity is in a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Columns {
    /// The time's column.
    pub t: usize,
    wheels: [usize; MAX_WHEELS],
    wheel_count: usize,
    /// Whether the wheels are encoder counts (`c1..cN`) rather than spins (`w1..wN`).
    pub counts: bool,
    /// The gyro's column.
    pub gyro: Option<usize>,
    /// The pose measurement's columns: x, y, θ.
    pub pose: Option<[usize; 3]>,
    /// When the pose was taken (default: the row's `t`).
    pub pose_t: Option<usize>,
    voltages: Option<[usize; MAX_WHEELS]>,
    /// How many columns a row has.
    pub count: usize,
}

/// What is wrong with a header. Column indices are 0-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeaderError {
    /// More than [`MAX_COLUMNS`] columns.
    TooMany,
    /// A column of no known name (or a wheel beyond the robot's).
    Unknown(usize),
    /// A name given a second time, at this column.
    Twice(usize),
    /// No `t` column.
    NoTime,
    /// Neither `w1..wN` nor `c1..cN` complete, or both.
    Wheels,
    /// Some of `x`, `y`, `theta` without the others.
    Pose,
    /// A recording without the voltage `u{k}` (1-based).
    NoVoltage(usize),
}

impl HeaderError {
    /// In words (the firmware says this; the bridge and the files add the column's name).
    pub fn why(&self) -> &'static str {
        match self {
            HeaderError::TooMany => "too many columns",
            HeaderError::Unknown(_) => "unknown column",
            HeaderError::Twice(_) => "a column given twice",
            HeaderError::NoTime => "no `t` column",
            HeaderError::Wheels => "need w1..wN (rad/s) or c1..cN (counts), not both",
            HeaderError::Pose => "a pose needs all of x, y, theta",
            HeaderError::NoVoltage(_) => "no voltage column",
        }
    }
}

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The time, s.
    T,
    /// Wheel `k`'s spin (0-based), rad/s.
    Spin(usize),
    /// Wheel `k`'s encoder count (0-based).
    Count(usize),
    /// The yaw rate, rad/s.
    Gyro,
    /// When the pose was taken, s.
    PoseT,
    /// The pose's x, m.
    X,
    /// The pose's y, m.
    Y,
    /// The pose's θ, rad.
    Theta,
    /// Wheel `k`'s voltage (0-based), V.
    Voltage(usize),
}

impl core::fmt::Display for Column {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Column::T => f.write_str("t"),
            Column::Spin(k) => write!(f, "w{}", k + 1),
            Column::Count(k) => write!(f, "c{}", k + 1),
            Column::Gyro => f.write_str("gyro"),
            Column::PoseT => f.write_str("pose_t"),
            Column::X => f.write_str("x"),
            Column::Y => f.write_str("y"),
            Column::Theta => f.write_str("theta"),
            Column::Voltage(k) => write!(f, "u{}", k + 1),
        }
    }
}

impl Column {
    /// The column a name means (`w3` is wheel 2, 0-based), if any.
    pub fn from_name(name: &str) -> Option<Column> {
        let wheel =
            |p: &str| name.strip_prefix(p).filter(|k| !k.starts_with('0')).and_then(|k| k.parse::<usize>().ok()).filter(|k| *k >= 1);
        Some(match name {
            "t" => Column::T,
            "gyro" => Column::Gyro,
            "pose_t" => Column::PoseT,
            "x" => Column::X,
            "y" => Column::Y,
            "theta" => Column::Theta,
            _ => match (wheel("w"), wheel("c"), wheel("u")) {
                (Some(k), _, _) => Column::Spin(k - 1),
                (_, Some(k), _) => Column::Count(k - 1),
                (_, _, Some(k)) => Column::Voltage(k - 1),
                _ => return None,
            },
        })
    }
}

/// What one row holds: the period's measurements, as [`Columns::reading`] takes them out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading<T: Real, const N: usize> {
    /// The time, s.
    pub t_s: T,
    /// The wheels: spins, or encoder counts.
    pub wheels: Wheels<T, N>,
    /// The yaw rate, rad/s, if the row has a gyro column.
    pub gyro_rad_s: Option<T>,
    /// A pose measurement `(taken at s, (x m, y m, θ rad))`, if the row has one.
    pub pose: Option<(T, Vector3<T>)>,
}

impl<T: Real, const N: usize> Reading<T, N> {
    /// The onboard period's input for this row.
    pub fn input(&self) -> Input<'_, T, N> {
        Input { t_s: self.t_s, wheels: self.wheels, gyro_rad_s: self.gyro_rad_s, poses: self.pose.as_slice(), state: None }
    }
}

/// What a header is read for: how many wheels, and whether the row carries the voltages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expect {
    /// The robot's wheel count; `None`: as many as the header names (1 to [`MAX_WHEELS`]).
    pub wheels: Option<usize>,
    /// A recording's `u1..uN` (required); otherwise a `u` column is unknown.
    pub voltages: bool,
}

const NONE: usize = usize::MAX;

impl Columns {
    /// `t w1..wN`: the input lines' layout without a header.
    pub fn speeds(n: usize) -> Self {
        let n = n.min(MAX_WHEELS);
        let mut wheels = [NONE; MAX_WHEELS];
        for (k, w) in wheels.iter_mut().enumerate().take(n) {
            *w = k + 1;
        }
        Columns { t: 0, wheels, wheel_count: n, counts: false, gyro: None, pose: None, pose_t: None, voltages: None, count: n + 1 }
    }

    /// The layout the simulator writes its rows in: `t w1..wN [gyro] pose_t x y theta
    /// [u1..uN]` (the external controller's input lines without the voltages, a recording's
    /// `measurements.csv` with them).
    pub fn written(n: usize, gyro: bool, voltages: bool) -> Self {
        let n = n.min(MAX_WHEELS);
        let mut c = Columns::speeds(n);
        let mut i = n + 1;
        if gyro {
            c.gyro = Some(i);
            i += 1;
        }
        c.pose_t = Some(i);
        c.pose = Some([i + 1, i + 2, i + 3]);
        i += 4;
        if voltages {
            let mut v = [NONE; MAX_WHEELS];
            for (k, slot) in v.iter_mut().enumerate().take(n) {
                *slot = i + k;
            }
            c.voltages = Some(v);
            i += n;
        }
        c.count = i;
        c
    }

    /// Writes `r` into `out` by column, with `voltages` in a recording's `u1..uN`: NaN where the
    /// row has nothing (no gyro, no pose this period, no voltages given). `out` has
    /// [`Columns::count`] values (more are left alone).
    pub fn write<T: Real, const N: usize>(&self, r: &Reading<T, N>, voltages: Option<&SVector<T, N>>, out: &mut [T]) {
        let nan = T::lit(f64::NAN);
        let mut put = |i: usize, x: T| {
            if let Some(slot) = out.get_mut(i) {
                *slot = x;
            }
        };
        put(self.t, r.t_s);
        for (j, &col) in self.wheels().iter().enumerate() {
            let w = match &r.wheels {
                Wheels::Speeds(w) => w.get(j).copied().unwrap_or(nan),
                Wheels::Counts(k) => k.get(j).map_or(nan, |&k| T::lit(k as f64)),
            };
            put(col, w);
        }
        if let Some(g) = self.gyro {
            put(g, r.gyro_rad_s.unwrap_or(nan));
        }
        if let Some([x, y, th]) = self.pose {
            let (taken, z) = r.pose.unwrap_or((nan, Vector3::from_element(nan)));
            put(x, z.x);
            put(y, z.y);
            put(th, z.z);
            if let Some(i) = self.pose_t {
                put(i, taken);
            }
        }
        if let Some(cols) = self.voltages() {
            for (k, &col) in cols.iter().enumerate() {
                put(col, voltages.and_then(|u| u.get(k).copied()).unwrap_or(nan));
            }
        }
    }

    /// The layout a header's `names` give (any order), read as `expect` says.
    pub fn from_names<'a>(names: impl Iterator<Item = &'a str>, expect: Expect) -> Result<Self, HeaderError> {
        let mut c = Columns {
            t: NONE,
            wheels: [NONE; MAX_WHEELS],
            wheel_count: 0,
            counts: false,
            gyro: None,
            pose: None,
            pose_t: None,
            voltages: None,
            count: 0,
        };
        let max_wheels = expect.wheels.unwrap_or(MAX_WHEELS).min(MAX_WHEELS);
        let (mut pose, mut volts) = ([NONE; 3], [NONE; MAX_WHEELS]);
        let (mut gyro, mut pose_t) = (NONE, NONE);
        let (mut spins, mut counts) = (false, false);
        for (i, name) in names.enumerate() {
            if i >= MAX_COLUMNS {
                return Err(HeaderError::TooMany);
            }
            c.count = i + 1;
            let slot = match Column::from_name(name) {
                Some(Column::T) => &mut c.t,
                Some(Column::Gyro) => &mut gyro,
                Some(Column::PoseT) => &mut pose_t,
                Some(Column::X) => &mut pose[0],
                Some(Column::Y) => &mut pose[1],
                Some(Column::Theta) => &mut pose[2],
                Some(Column::Spin(k)) if k < max_wheels => {
                    spins = true;
                    &mut c.wheels[k]
                }
                Some(Column::Count(k)) if k < max_wheels => {
                    counts = true;
                    &mut c.wheels[k]
                }
                Some(Column::Voltage(k)) if expect.voltages && k < max_wheels => &mut volts[k],
                _ => return Err(HeaderError::Unknown(i)),
            };
            if spins && counts {
                return Err(HeaderError::Wheels);
            }
            if *slot != NONE {
                return Err(HeaderError::Twice(i));
            }
            *slot = i;
        }
        if c.t == NONE {
            return Err(HeaderError::NoTime);
        }
        let n = expect.wheels.unwrap_or_else(|| c.wheels.iter().rposition(|&w| w != NONE).map_or(0, |k| k + 1));
        if n == 0 || n > MAX_WHEELS || c.wheels[..n].contains(&NONE) {
            return Err(HeaderError::Wheels);
        }
        c.wheel_count = n;
        c.counts = counts;
        if let Some(&beyond) = volts[n..].iter().find(|&&u| u != NONE) {
            return Err(HeaderError::Unknown(beyond));
        }
        if expect.voltages {
            if let Some(k) = volts[..n].iter().position(|&u| u == NONE) {
                return Err(HeaderError::NoVoltage(k + 1));
            }
            c.voltages = Some(volts);
        }
        match pose.iter().filter(|&&p| p != NONE).count() {
            0 => {}
            3 => c.pose = Some(pose),
            _ => return Err(HeaderError::Pose),
        }
        c.gyro = (gyro != NONE).then_some(gyro);
        c.pose_t = (pose_t != NONE).then_some(pose_t);
        Ok(c)
    }

    /// The number of wheels.
    pub fn wheel_count(&self) -> usize {
        self.wheel_count
    }

    /// Each wheel's column, in wheel order.
    pub fn wheels(&self) -> &[usize] {
        &self.wheels[..self.wheel_count]
    }

    /// Each wheel's voltage column, in wheel order (a recording's).
    pub fn voltages(&self) -> Option<&[usize]> {
        self.voltages.as_ref().map(|v| &v[..self.wheel_count])
    }

    /// What column `i` holds (`None` past the row's end).
    pub fn column(&self, i: usize) -> Option<Column> {
        if i >= self.count {
            return None;
        }
        let wheel = |cols: &[usize]| cols.iter().position(|&c| c == i);
        Some(if i == self.t {
            Column::T
        } else if let Some(k) = wheel(self.wheels()) {
            if self.counts { Column::Count(k) } else { Column::Spin(k) }
        } else if let Some(k) = self.voltages().and_then(wheel) {
            Column::Voltage(k)
        } else if Some(i) == self.gyro {
            Column::Gyro
        } else if Some(i) == self.pose_t {
            Column::PoseT
        } else {
            match self.pose.and_then(|p| p.iter().position(|&c| c == i)) {
                Some(0) => Column::X,
                Some(1) => Column::Y,
                _ => Column::Theta,
            }
        })
    }

    /// The measurements of a row whose column `i` holds `value(i)` (`count(i)`: an encoder
    /// column's count, read exactly; `None` if it is not an integer): the wheels (spins, or
    /// counts), the gyro, and the pose with when it was taken (none this row when any of its
    /// values is not finite: `nan` or `-` there). `Err(i)`: column `i` is a count that is not an
    /// integer. The layout's wheels are `N` (read with `Expect { wheels: Some(N), .. }`); a wheel
    /// it lacks reads NaN.
    pub fn reading<T: Real, const N: usize>(
        &self,
        value: impl Fn(usize) -> T,
        count: impl Fn(usize) -> Option<i64>,
    ) -> Result<Reading<T, N>, usize> {
        let wheel = |j: usize| self.wheels().get(j).copied();
        let wheels = if self.counts {
            let mut k = [0i64; N];
            for (j, slot) in k.iter_mut().enumerate() {
                let col = wheel(j).ok_or(self.count)?;
                *slot = count(col).ok_or(col)?;
            }
            Wheels::Counts(k)
        } else {
            Wheels::Speeds(SVector::from_fn(|j, _| wheel(j).map_or(T::lit(f64::NAN), &value)))
        };
        let t = value(self.t);
        let pose = self.pose.and_then(|[x, y, th]| {
            let z = Vector3::new(value(x), value(y), value(th));
            let taken = self.pose_t.map_or(t, &value);
            (z.iter().all(|a| a.is_finite()) && taken.is_finite()).then_some((taken, z))
        });
        Ok(Reading { t_s: t, wheels, gyro_rad_s: self.gyro.map(&value), pose })
    }

    /// Whether column `i` belongs to the pose measurement (`nan` or `-` there: none this row).
    pub fn is_pose(&self, i: usize) -> bool {
        self.pose.is_some_and(|p| p.contains(&i)) || self.pose_t == Some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(header: &str, wheels: Option<usize>, voltages: bool) -> Result<Columns, HeaderError> {
        Columns::from_names(header.split(' '), Expect { wheels, voltages })
    }

    #[test]
    fn a_header_names_its_columns_in_any_order_and_each_is_named_back() {
        let c = read("theta x y pose_t gyro w4 w3 w2 w1 t", Some(4), false).unwrap();
        assert_eq!((c.t, c.wheels(), c.gyro, c.pose, c.pose_t, c.count), (9, &[8, 7, 6, 5][..], Some(4), Some([1, 2, 0]), Some(3), 10));
        let names = ["theta", "x", "y", "pose_t", "gyro", "w4", "w3", "w2", "w1", "t"];
        for (i, n) in names.iter().enumerate() {
            assert_eq!(std::format!("{}", c.column(i).unwrap()), *n);
        }
        assert_eq!(c.column(10), None);
        // a recording: wheels counted from the header, voltages required
        let c = read("t c1 c2 c3 u1 u2 u3", None, true).unwrap();
        assert_eq!((c.wheel_count(), c.counts, c.voltages()), (3, true, Some(&[4, 5, 6][..])));
        assert_eq!(c.column(5), Some(Column::Voltage(1)));
        assert_eq!(Columns::speeds(4), read("t w1 w2 w3 w4", Some(4), false).unwrap());
    }

    #[test]
    fn a_row_is_read_by_its_layout() {
        let c = read("theta x y pose_t gyro w4 w3 w2 w1 t", Some(4), false).unwrap();
        let v = [0.3, 1.0, 2.0, 0.5, -0.25, 4.0, 3.0, 2.0, 1.0, 0.75];
        let r = c.reading::<f64, 4>(|i| v[i], |_| None).unwrap();
        assert_eq!((r.t_s, r.gyro_rad_s, r.pose), (0.75, Some(-0.25), Some((0.5, Vector3::new(1.0, 2.0, 0.3)))));
        assert_eq!(r.wheels, Wheels::Speeds(SVector::<f64, 4>::new(1.0, 2.0, 3.0, 4.0)));
        assert_eq!(r.input().poses, &[(0.5, Vector3::new(1.0, 2.0, 0.3))][..]);
        // a pose with a nan is none this row; without pose_t it is taken at t
        let mut v2 = v;
        v2[1] = f64::NAN;
        assert_eq!(c.reading::<f64, 4>(|i| v2[i], |_| None).unwrap().pose, None);
        let c = read("t c1 c2 c3 c4 x y theta", Some(4), false).unwrap();
        let v = [0.1, 10.0, 20.0, 30.0, 40.0, 1.0, 2.0, 3.0];
        let r = c.reading::<f64, 4>(|i| v[i], |i| Some(100 * i as i64)).unwrap();
        assert_eq!(
            (r.wheels, r.gyro_rad_s, r.pose),
            (Wheels::Counts([100, 200, 300, 400]), None, Some((0.1, Vector3::new(1.0, 2.0, 3.0))))
        );
        // a count that is not an integer is refused by its column
        assert_eq!(c.reading::<f64, 4>(|i| v[i], |i| (i != 3).then_some(0)), Err(3));
    }

    #[test]
    fn a_written_row_reads_back_the_same() {
        let c = Columns::written(3, true, true);
        let names: std::vec::Vec<std::string::String> = (0..c.count).map(|i| std::format!("{}", c.column(i).unwrap())).collect();
        assert_eq!(names.join(" "), "t w1 w2 w3 gyro pose_t x y theta u1 u2 u3");
        assert_eq!(read(&names.join(" "), None, true), Ok(c));
        let r = Reading::<f64, 3> {
            t_s: 0.25,
            wheels: Wheels::Speeds(SVector::<f64, 3>::new(1.0, -2.0, 3.5)),
            gyro_rad_s: Some(0.125),
            pose: Some((0.2, Vector3::new(1.0, 2.0, -0.5))),
        };
        let mut out = [0.0; 12];
        c.write(&r, Some(&SVector::<f64, 3>::new(9.0, 8.0, 7.0)), &mut out);
        assert_eq!(out, [0.25, 1.0, -2.0, 3.5, 0.125, 0.2, 1.0, 2.0, -0.5, 9.0, 8.0, 7.0]);
        assert_eq!(c.reading::<f64, 3>(|i| out[i], |_| None), Ok(r));
        // nothing this period: NaN, read back as none
        let none = Reading { gyro_rad_s: None, pose: None, ..r };
        c.write(&none, None, &mut out);
        assert!(out[4..].iter().all(|x| x.is_nan()));
        let back = c.reading::<f64, 3>(|i| out[i], |_| None).unwrap();
        assert_eq!((back.pose, back.wheels), (None, r.wheels));
        // the external controller's lines: no voltages, and no gyro column without a gyro
        assert_eq!(Columns::written(4, false, false), read("t w1 w2 w3 w4 pose_t x y theta", Some(4), false).unwrap());
    }

    #[test]
    fn a_bad_header_is_refused_with_what_is_wrong_and_where() {
        for (h, wheels, voltages, why) in [
            ("t w1 w2 w3", Some(4), false, HeaderError::Wheels),
            ("t w1 w2 w3 w4 c1", Some(4), false, HeaderError::Wheels),
            ("t w1 w3", None, false, HeaderError::Wheels),
            ("t", None, false, HeaderError::Wheels),
            ("w1 w2 w3 w4", Some(4), false, HeaderError::NoTime),
            ("t t w1 w2 w3 w4", Some(4), false, HeaderError::Twice(1)),
            ("t w1 w2 w3 w4 x y", Some(4), false, HeaderError::Pose),
            ("t w1 w2 w3 w4 speed", Some(4), false, HeaderError::Unknown(5)),
            ("t w1 w2 w3 w4 w5", Some(4), false, HeaderError::Unknown(5)),
            ("t w01 w2 w3 w4", Some(4), false, HeaderError::Unknown(1)),
            ("t w1 w2 w3 w4 u1 u2 u3 u4", Some(4), false, HeaderError::Unknown(5)),
            ("t w1 w2 w3 w4 u1 u2 u4", Some(4), true, HeaderError::NoVoltage(3)),
            ("t w1 w2 w3 w4", None, true, HeaderError::NoVoltage(1)),
            ("t w1 w2 w3 u1 u2 u3 u4", None, true, HeaderError::Unknown(7)),
            ("t w1 w2 w3 w4 u1 u2 u3 u4 gyro gyro2 x y theta pose_t u5 u6 u7 u8 w5 w6 w7", None, true, HeaderError::Unknown(10)),
        ] {
            assert_eq!(read(h, wheels, voltages), Err(why), "{h}");
        }
        let long = "t w1 w2 w3 w4 w5 w6 w7 w8 u1 u2 u3 u4 u5 u6 u7 u8 gyro pose_t x y theta";
        assert_eq!(read(long, None, true).unwrap().count, MAX_COLUMNS);
        assert_eq!(read(&std::format!("{long} t"), None, true), Err(HeaderError::TooMany));
    }
}
