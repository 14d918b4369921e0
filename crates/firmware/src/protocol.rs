//! The bridge's line protocol without `std` or the heap (the same protocol as
//! `omnitrack control --stdio`, `omnitrack_sim::bridge`): a measurement line in, an
//! answer line (`t u1 … uN`) out; anything else the firmware says starts with `#`.

use core::fmt::Write;

use omnitrack_core::Real;
use omnitrack_core::nalgebra::{SVector, Vector3};
use omnitrack_core::onboard::Wheels;

use crate::config::WHEELS;

/// At most this many columns (t, N wheels, gyro, pose_t, x, y, theta).
pub const MAX_COLUMNS: usize = 1 + WHEELS + 5;

/// Which column holds what: the core's one schema of a measurement row, so the firmware
/// reads a header as the bridge and the measurement files do.
pub use omnitrack_core::onboard::columns::Columns;
use omnitrack_core::onboard::columns::Expect;

/// Why a line was not used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    /// A header the firmware does not understand.
    Header(&'static str),
    /// Wrong number of columns: got, want.
    Count(usize, usize),
    /// Column (1-based) is not a number, or not finite where it must be.
    Number(usize),
}

fn fields(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty())
}

/// The layout a header gives (`# t w1 … gyro pose_t x y theta`, any order); a layout without
/// a header is `Columns::speeds(WHEELS)`, `t w1 … wN`.
pub fn header(line: &str) -> Result<Columns, Refusal> {
    Columns::from_names(fields(line.trim_start_matches('#')), Expect { wheels: Some(WHEELS), voltages: false })
        .map_err(|e| Refusal::Header(e.why()))
}

/// One line read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line<'a, T: Real> {
    /// The time as written (echoed in the answer).
    pub t_text: &'a str,
    /// The time, s.
    pub t_s: T,
    /// The wheels.
    pub wheels: Wheels<T, WHEELS>,
    /// The gyro, rad/s.
    pub gyro_rad_s: Option<T>,
    /// A pose measurement (taken at, pose), if the line has one.
    pub pose: Option<(T, Vector3<T>)>,
}

/// Reads a measurement line.
pub fn parse<'a, T: Real>(c: &Columns, line: &'a str) -> Result<Line<'a, T>, Refusal> {
    let mut text = [""; MAX_COLUMNS];
    let mut n = 0;
    for f in fields(line) {
        if n == MAX_COLUMNS {
            return Err(Refusal::Count(n + 1, c.count));
        }
        text[n] = f;
        n += 1;
    }
    if n != c.count {
        return Err(Refusal::Count(n, c.count));
    }
    let mut v = [T::zero(); MAX_COLUMNS];
    for i in 0..n {
        let f = text[i];
        let none = c.is_pose(i) && (f == "-" || f.eq_ignore_ascii_case("nan"));
        v[i] = if none { T::lit(f64::NAN) } else { number::<T>(f).ok_or(Refusal::Number(i + 1))? };
    }
    // the row's measurements by the core's schema; counts are integers, read exactly from the
    // text, not through the float
    let r = c.reading::<T, WHEELS>(|i| v[i], |i| text[i].parse::<i64>().ok()).map_err(|col| Refusal::Number(col + 1))?;
    Ok(Line { t_text: text[c.t], t_s: r.t_s, wheels: r.wheels, gyro_rad_s: r.gyro_rad_s, pose: r.pose })
}

/// A decimal number (`-12.5`, `3e-4`, `.5`, `7.`) in `T`, without the core library's
/// parser (10 KiB of tables): the digits as an integer (the first 19), then one correctly
/// rounded division or multiplication by an exact power of ten per ten decades, so within a
/// unit or two in the last place of `T`. `None` for anything else, or past ±1e30.
pub fn number<T: Real>(text: &str) -> Option<T> {
    let b = text.as_bytes();
    let (neg, mut i) = match b.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    let (mut m, mut exp, mut digits, mut kept) = (0u64, 0i32, 0, 0);
    let mut dot = false;
    while i < b.len() {
        match b[i] {
            c @ b'0'..=b'9' => {
                digits += 1;
                if kept < 19 {
                    if m != 0 || c != b'0' {
                        kept += 1;
                    }
                    m = m * 10 + u64::from(c - b'0');
                    if dot {
                        exp -= 1;
                    }
                } else if !dot {
                    exp += 1;
                }
            }
            b'.' if !dot => dot = true,
            b'e' | b'E' => break,
            _ => return None,
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    if i < b.len() {
        let e: i32 = core::str::from_utf8(&b[i + 1..]).ok()?.parse().ok()?;
        exp = exp.checked_add(e)?;
    }
    let mut v = T::lit(m as f64);
    let ten = T::lit(1e10);
    while exp >= 10 {
        v *= ten;
        exp -= 10;
    }
    while exp <= -10 {
        v /= ten;
        exp += 10;
    }
    let p = T::lit([1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9][exp.unsigned_abs() as usize]);
    v = if exp < 0 { v / p } else { v * p };
    if !v.is_finite() || v.abs() > T::lit(1e30) {
        return None;
    }
    Some(if neg { -v } else { v })
}

/// Writes `v` to the microvolt (6 decimals, trailing zeros dropped: `-3.21`, `0`); beyond
/// ±4000 or not finite, `0` (voltages past any supply never leave the firmware).
pub fn micro<W: Write, T: Real>(out: &mut W, v: T) -> core::fmt::Result {
    let x = v.as_f64();
    if x.is_nan() || x.abs() >= 4000.0 {
        return out.write_str("0");
    }
    let n = (x.abs() * 1e6 + 0.5) as u64 as u32;
    if n == 0 {
        return out.write_str("0");
    }
    let (int, mut frac) = (n / 1_000_000, n % 1_000_000);
    let mut places = 6;
    while frac != 0 && frac % 10 == 0 {
        frac /= 10;
        places -= 1;
    }
    if x < 0.0 {
        out.write_str("-")?;
    }
    if frac == 0 { write!(out, "{int}") } else { write!(out, "{int}.{frac:0places$}") }
}

/// Writes the answer `t u1 … uN` (each voltage to the microvolt).
pub fn answer<W: Write, T: Real>(out: &mut W, t_text: &str, u: &SVector<T, WHEELS>) -> core::fmt::Result {
    out.write_str(t_text)?;
    for x in u.iter() {
        out.write_str(" ")?;
        micro(out, *x)?;
    }
    out.write_str("\n")
}

/// A number for a `#` message, to the thousandth (`1000.5`, `-0.002`; `±huge` past 1e9),
/// without the core library's float formatting (14 KiB).
#[derive(Debug, Clone, Copy)]
pub struct Approx<T>(pub T);

impl<T: Real> core::fmt::Display for Approx<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let x = self.0.as_f64();
        if x.is_nan() {
            return f.write_str("nan");
        }
        let sign = if x < 0.0 { "-" } else { "" };
        if x.abs() >= 1e9 {
            return write!(f, "{sign}huge");
        }
        let n = (x.abs() * 1e3 + 0.5) as u64;
        write!(f, "{sign}{}.{:03}", n / 1000, n % 1000)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::string::String;

    use super::*;

    #[test]
    fn numbers_read_as_the_core_parser_reads_them_to_a_unit_in_the_last_place() {
        for text in ["0", "0.017", "-3.5", "1e-6", "4.946590012143622e-6", "0.0019034293928588007", "123456.789", ".5", "7.", "+2", "1E3"] {
            let want: f64 = text.parse().unwrap();
            let got = number::<f64>(text).unwrap();
            assert!((got - want).abs() <= 2.0 * f64::EPSILON * want.abs(), "{text}: {got} vs {want}");
            let got32 = number::<f32>(text).unwrap();
            assert!((got32 - want as f32).abs() <= 2.0 * f32::EPSILON * (want as f32).abs(), "{text}: {got32}");
        }
        for bad in ["", "-", ".", "abc", "1e", "1e40", "nan", "inf", "1.2.3", "--1", "1e9999999999"] {
            assert_eq!(number::<f32>(bad), None, "{bad}");
        }
    }

    #[test]
    fn voltages_are_written_to_the_microvolt() {
        let w = |v: f32| {
            let mut s = String::new();
            micro(&mut s, v).unwrap();
            s
        };
        assert_eq!(w(-3.21), "-3.21");
        assert_eq!(w(0.0), "0");
        assert_eq!(w(-0.0), "0");
        assert_eq!(w(24.0), "24");
        assert_eq!(w(0.000_001), "0.000001");
        assert_eq!(w(1e9), "0");
        assert_eq!(w(f32::NAN), "0");
        assert_eq!(std::format!("{}", Approx(1000.5f32)), "1000.500");
        assert_eq!(std::format!("{}", Approx(-1e12f32)), "-huge");
    }

    #[test]
    fn headers_name_the_columns_in_any_order_and_bad_ones_are_refused() {
        let c = header("# theta x y pose_t gyro w4 w3 w2 w1 t").unwrap();
        let l = parse::<f32>(&c, "0 1 2 0.5 0.25 4 3 2 1 0.75").unwrap();
        assert_eq!((l.t_text, l.t_s, l.gyro_rad_s), ("0.75", 0.75, Some(0.25)));
        assert_eq!(l.wheels, Wheels::Speeds(SVector::from([1.0, 2.0, 3.0, 4.0])));
        assert_eq!(l.pose, Some((0.5, Vector3::new(1.0, 2.0, 0.0))));
        let c = header("# t c1 c2 c3 c4").unwrap();
        assert_eq!(parse::<f32>(&c, "1 10 -20 30 -40").unwrap().wheels, Wheels::Counts([10, -20, 30, -40]));
        for (h, why) in [
            ("# t w1 w2 w3", "need w1..wN (rad/s) or c1..cN (counts), not both"),
            ("# t w1 w2 w3 w4 c1", "need w1..wN (rad/s) or c1..cN (counts), not both"),
            ("# w1 w2 w3 w4", "no `t` column"),
            ("# t t w1 w2 w3 w4", "a column given twice"),
            ("# t w1 w2 w3 w4 x y", "a pose needs all of x, y, theta"),
            ("# t w1 w2 w3 w4 speed", "unknown column"),
        ] {
            assert_eq!(header(h), Err(Refusal::Header(why)), "{h}");
        }
        let c = Columns::speeds(WHEELS);
        assert_eq!(parse::<f32>(&c, "0 1 2"), Err(Refusal::Count(3, 5)));
        assert_eq!(parse::<f32>(&c, "0 1 2 x 4"), Err(Refusal::Number(4)));
    }
}
