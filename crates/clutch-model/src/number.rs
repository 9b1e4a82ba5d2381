//! Numbers in messages: the shortest form that reads back as the same `f64`.

use core::fmt;

/// Displays an `f64` in the shortest form that parses back to the same value: plain decimal
/// (`0.001`, `2000`, `1.5`) unless scientific notation is clearly shorter (`1e300` rather
/// than a 301-digit integer, `1.48e-8` rather than `0.0000000148`). `NaN`, `inf` and `-inf`
/// as Rust spells them. Every error message of the workspace prints its numbers with it.
///
/// Both forms Rust offers are the shortest round-trip digits; `{}` never uses an exponent
/// and `{:e}` always does. The decimal wins unless it is more than three characters longer.
/// No allocation: the lengths are counted, so it works without `std`.
///
/// ```
/// use clutch_model::Shortest;
/// assert_eq!(Shortest(1e300).to_string(), "1e300");
/// assert_eq!(Shortest(2000.0).to_string(), "2000");
/// assert_eq!(Shortest(1.48e-8).to_string(), "1.48e-8");
/// assert_eq!(Shortest(0.001).to_string(), "0.001");
/// assert_eq!(Shortest(-1e7).to_string(), "-1e7");
/// assert_eq!(Shortest(f64::NAN).to_string(), "NaN");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortest(pub f64);

/// A `fmt::Write` that only counts the bytes written to it.
struct Count(usize);

impl fmt::Write for Count {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.0 += s.len();
        Ok(())
    }
}

/// Characters by which the decimal form may exceed the scientific one and still be chosen:
/// `15000` reads better than `1.5e4`, `10000000` does not read better than `1e7`.
const DECIMAL_SLACK: usize = 3;

impl fmt::Display for Shortest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if !x.is_finite() {
            return write!(f, "{x}");
        }
        let (mut decimal, mut scientific) = (Count(0), Count(0));
        fmt::write(&mut decimal, format_args!("{x}"))?;
        fmt::write(&mut scientific, format_args!("{x:e}"))?;
        if decimal.0 <= scientific.0 + DECIMAL_SLACK {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;

    #[test]
    fn shortest_forms_round_trip() {
        for (x, want) in [
            (0.0, "0"),
            (-0.0, "-0"),
            (1.0, "1"),
            (0.1, "0.1"),
            (1e-5, "0.00001"),
            (1e12, "1e12"),
            (123456.0, "123456"),
            (1.5e4, "15000"),
            (5e-324, "5e-324"),
            (f64::MAX, "1.7976931348623157e308"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Shortest(x).to_string(), want);
        }
        // Whatever the form, it parses back to the same bits.
        let mut rng = crate::Rng::new(8, 0);
        for _ in 0..10_000 {
            let x = f64::from_bits(rng.next_u64());
            if x.is_finite() {
                assert_eq!(Shortest(x).to_string().parse::<f64>().unwrap().to_bits(), x.to_bits());
            }
        }
    }
}
