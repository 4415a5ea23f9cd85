//! Numbers in messages: the shortest form that reads back as the same double, in exponent form
//! where that is shorter to read (1e300, not three hundred digits).

use std::fmt;

/// A number as messages print it ([`num`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

/// `v` as messages print it: `0.03`, `2500`, `1e300`, `2.5e-9`, `NaN`, `inf`.
pub fn num(v: &f64) -> Num {
    Num(*v)
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && a != 0.0 && !(1e-4..1e15).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_forms_that_read_back() {
        for (v, s) in [
            (0.03, "0.03"),
            (2500.0, "2500"),
            (-1.0, "-1"),
            (0.0, "0"),
            (1e300, "1e300"),
            (-1.797e308, "-1.797e308"),
            (2.5e-9, "2.5e-9"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(num(&v).to_string(), s);
            if v.is_finite() {
                assert_eq!(s.parse::<f64>().unwrap(), v);
            }
        }
    }
}
