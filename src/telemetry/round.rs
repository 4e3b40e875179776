//! How `summary.json` prints its figures: to what they mean, not to the last bit of a sum.
//! Times come from tick counts (a multiple of dt: 6 decimals show any rate up to 1 MHz exactly),
//! energies to the µWh, lengths to the mm, shares to a thousandth of a per cent.

use serde::Serializer;

fn to(x: f64, decimals: i32) -> f64 {
    if !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(decimals);
    let r = (x * scale).round() / scale;
    // No "-0.0".
    if r == 0.0 { 0.0 } else { r }
}

/// Seconds, to the µs.
pub fn seconds<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(to(*x, 6))
}

/// Seconds or null, to the µs.
pub fn seconds_or_null<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match x {
        Some(v) => s.serialize_some(&to(*v, 6)),
        None => s.serialize_none(),
    }
}

/// mWh, to the µWh.
pub fn mwh<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(to(*x, 3))
}

/// Per cent, to a thousandth.
pub fn pct<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(to(*x, 3))
}

/// Metres, to the mm.
pub fn metres<S: Serializer>(x: &f32, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(to(f64::from(*x), 3))
}

/// Metres or null, to the mm.
pub fn metres_or_null<S: Serializer>(x: &Option<f32>, s: S) -> Result<S::Ok, S::Error> {
    match x {
        Some(v) => s.serialize_some(&to(f64::from(*v), 3)),
        None => s.serialize_none(),
    }
}

#[cfg(test)]
mod tests {
    use super::to;

    #[test]
    fn sums_print_as_the_figure_they_stand_for() {
        assert_eq!(to(104.59999999999833, 6).to_string(), "104.6");
        assert_eq!(to(1278.4444444444443, 3).to_string(), "1278.444");
        assert_eq!(to(-0.0000001, 3).to_string(), "0");
        assert!(to(f64::INFINITY, 3).is_infinite());
    }
}
