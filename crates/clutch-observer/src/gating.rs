//! Adaptation gating: the paper shuts adaptation down "whenever the position is not
//! changing", for lack of persistent excitation.

use clutch_model::Real;

use crate::error::{check_range, ConfigError};

/// Longest travel window, samples (the history is a fixed array: no allocation).
pub const MAX_WINDOW: usize = 64;

/// Resolution of the travel rule, m: positions are held as integer multiples of it.
pub const GATE_QUANTUM: f64 = 1e-6;

/// When the adaptation laws (19)-(20) run.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Gating<T> {
    /// Adaptation always on (the analysis of Proposition 1).
    #[cfg_attr(feature = "serde", serde(alias = "Always"))]
    Always,
    /// Adaptation off: a plain observer with fixed parameters.
    #[cfg_attr(feature = "serde", serde(alias = "Never"))]
    Never,
    /// On while the measured position travels: the mean of the newer half of the last
    /// `window` accepted samples differs from the mean of the older half by at least
    /// `min_travel`.
    ///
    /// Comparing half-window means rather than the raw range averages out sensor noise.
    /// The rule works on positions rounded to [`GATE_QUANTUM`] (1 um) in integers, so the
    /// decision is exact and the same in `f32` and `f64`: a single differing decision would
    /// otherwise move `theta_hat` by a whole sample's adaptation.
    /// Defaults: `window = 60` samples, `min_travel = 0.05 mm`. With 1 ms samples the half
    /// means are 30 ms apart: the slow slip ramp (about 3 mm/s) travels 0.09 mm between
    /// them and keeps adaptation on, while at standstill 0.02 mm noise leaves about
    /// 0.005 mm of spread and 30 Hz vibration, averaged over 30 ms, about 0.002 mm: off.
    #[cfg_attr(feature = "serde", serde(alias = "Travel"))]
    Travel {
        /// Window length in samples, even, 2..=64.
        window: u16,
        /// Travel threshold, m.
        min_travel: T,
    },
}

/// Default travel window, samples (see [`Gating::Travel`]).
pub const DEFAULT_TRAVEL_WINDOW: u16 = 60;

/// Default travel threshold between the half-window means, m (see [`Gating::Travel`]).
pub const DEFAULT_MIN_TRAVEL: f64 = 0.05e-3;

impl Default for Gating<f64> {
    /// The paper's choice: the travel rule (60 samples, 0.05 mm), adaptation shut down at
    /// standstill, which `Config::paper()` uses. The robust choice of `Config::default()` is
    /// [`Always`](Self::Always): its least squares update only while the piston slides, by
    /// themselves (docs/design.md §5.6 and §5.7).
    fn default() -> Self {
        Self::Travel { window: DEFAULT_TRAVEL_WINDOW, min_travel: DEFAULT_MIN_TRAVEL }
    }
}

impl<T: Real> Gating<T> {
    /// The names of the rules, as the command line and the Python binding spell them.
    pub const NAMES: [&'static str; 3] = ["always", "never", "travel"];

    /// This rule's name (one of [`NAMES`](Self::NAMES)).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Always => "always",
            Self::Never => "never",
            Self::Travel { .. } => "travel",
        }
    }

    /// The same gating in another float type.
    pub fn cast<U: Real>(&self) -> Gating<U> {
        match *self {
            Self::Always => Gating::Always,
            Self::Never => Gating::Never,
            Self::Travel { window, min_travel } => {
                Gating::Travel { window, min_travel: U::from_f64(min_travel.to_f64()) }
            }
        }
    }

    /// Whether the adaptation laws run for the sample just added to `history` (the
    /// accepted positions so far).
    #[inline]
    pub fn allows(&self, history: &History) -> bool {
        match *self {
            Self::Always => true,
            Self::Never => false,
            Self::Travel { window, min_travel } => history.travelled(window, min_travel),
        }
    }

    /// The travel window this gating keeps a position history for, samples (0: none).
    pub fn window(&self) -> u16 {
        match *self {
            Self::Travel { window, .. } => window,
            Self::Always | Self::Never => 0,
        }
    }

    /// Check the gating: an even window of 2 to [`MAX_WINDOW`] samples and a travel
    /// threshold in `[0, 1]` m.
    ///
    /// # Errors
    /// The first setting outside its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Self::Travel { window, min_travel } = *self {
            check_range("gating.window", T::from_f64(f64::from(window)), 2.0, MAX_WINDOW as f64)?;
            if window % 2 != 0 {
                return Err(ConfigError::OutOfRange {
                    field: "gating.window (must be even)",
                    value: f64::from(window),
                    min: 2.0,
                    max: MAX_WINDOW as f64,
                });
            }
            check_range("gating.min_travel", min_travel, 0.0, 1.0)?;
        }
        Ok(())
    }
}

impl<T: Real> core::str::FromStr for Gating<T> {
    type Err = ConfigError;

    /// `always`, `never` or `travel` (with the default window and threshold).
    fn from_str(name: &str) -> Result<Self, ConfigError> {
        match name {
            "always" => Ok(Self::Always),
            "never" => Ok(Self::Never),
            "travel" => Ok(Gating::<f64>::default().cast()),
            _ => Err(ConfigError::UnknownName { kind: "gating", expected: "always, never, travel" }),
        }
    }
}

/// The last accepted positions in units of [`GATE_QUANTUM`], newest at `head - 1`, with
/// running sums of the newer and the older half of the travel window.
///
/// The sums are integers, so keeping them running is exact: the same as summing the window
/// anew at every sample, at a constant cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct History {
    buf: [i32; MAX_WINDOW],
    len: u16,
    head: u16,
    /// Half the travel window, samples (0: no running sums).
    half: u16,
    newer: i64,
    older: i64,
}

impl Default for History {
    fn default() -> Self {
        Self::new(0)
    }
}

/// `y` in units of [`GATE_QUANTUM`].
#[inline]
fn quantise<T: Real>(y: T) -> i32 {
    (y * T::from_f64(1.0 / GATE_QUANTUM)).round_i32()
}

impl History {
    /// An empty history for a travel window of `window` samples (even, at most
    /// [`MAX_WINDOW`]; other values keep no sums).
    pub fn new(window: u16) -> Self {
        let half = if window >= 2 && usize::from(window) <= MAX_WINDOW { window / 2 } else { 0 };
        Self { buf: [0; MAX_WINDOW], len: 0, head: 0, half, newer: 0, older: 0 }
    }

    /// Append an accepted position (m).
    pub fn push<T: Real>(&mut self, y: T) {
        let q = quantise(y);
        let half = usize::from(self.half);
        if half > 0 {
            // The sample entering the newer half pushes one from the newer into the older
            // half and one out of the window.
            let moving = if self.len() >= half { self.back(half - 1) } else { 0 };
            let leaving = if self.len() >= 2 * half { self.back(2 * half - 1) } else { 0 };
            self.newer += i64::from(q) - moving;
            self.older += moving - leaving;
        }
        if let Some(slot) = self.buf.get_mut(usize::from(self.head) % MAX_WINDOW) {
            *slot = q;
        }
        self.head = ((usize::from(self.head) + 1) % MAX_WINDOW) as u16;
        self.len = self.len.saturating_add(1).min(MAX_WINDOW as u16);
    }

    /// Forget everything (after a long dropout).
    pub fn clear(&mut self) {
        *self = Self::new(2 * self.half);
    }

    /// Number of positions held.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True if nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The `i`-th newest position (0 = newest), in quanta.
    fn back(&self, i: usize) -> i64 {
        let idx = (usize::from(self.head) + MAX_WINDOW - 1 - (i % MAX_WINDOW)) % MAX_WINDOW;
        i64::from(self.buf.get(idx).copied().unwrap_or(0))
    }

    /// `|sum(newer half) - sum(older half)|` over the last `window` positions, in quanta
    /// (divide by `window / 2` for the difference of the means), or `None` while fewer
    /// are held. Constant time for the window the history was made for.
    pub fn travel_sum(&self, window: u16) -> Option<i64> {
        let w = usize::from(window);
        if w < 2 || self.len() < w {
            return None;
        }
        if window == 2 * self.half {
            return Some((self.newer - self.older).abs());
        }
        let half = w / 2;
        let (mut newer, mut older) = (0i64, 0i64);
        for i in 0..half {
            newer += self.back(i);
            older += self.back(i + half);
        }
        Some((newer - older).abs())
    }

    /// The travel rule: the half-window means differ by at least `min_travel` (m).
    pub fn travelled<T: Real>(&self, window: u16, min_travel: T) -> bool {
        let half = i64::from(window / 2);
        // Threshold on the sum difference, in quanta.
        let threshold = i64::from(quantise(min_travel)) * half;
        self.travel_sum(window).is_some_and(|d| d >= threshold)
    }

    /// Recompute the running sums from the buffer (after deserialising).
    #[cfg_attr(not(feature = "serde"), allow(dead_code))]
    fn resum(&mut self) {
        let half = usize::from(self.half);
        let (mut newer, mut older) = (0i64, 0i64);
        for i in 0..half.min(self.len()) {
            newer += self.back(i);
        }
        for i in half..(2 * half).min(self.len()) {
            older += self.back(i);
        }
        self.newer = newer;
        self.older = older;
    }
}

#[cfg(feature = "serde")]
mod serde_impl {
    use super::{History, MAX_WINDOW};
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    impl Serialize for History {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let mut t = s.serialize_tuple(3 + MAX_WINDOW)?;
            t.serialize_element(&self.len)?;
            t.serialize_element(&self.head)?;
            t.serialize_element(&self.half)?;
            for v in &self.buf {
                t.serialize_element(v)?;
            }
            t.end()
        }
    }

    struct V;

    impl<'de> Visitor<'de> for V {
        type Value = History;
        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            write!(f, "a tuple of {} values", 3 + MAX_WINDOW)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<History, A::Error> {
            let len: u16 = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(0, &self))?;
            let head: u16 = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(1, &self))?;
            let half: u16 = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(2, &self))?;
            let mut h = History::new(2 * half.min(MAX_WINDOW as u16 / 2));
            h.len = len.min(MAX_WINDOW as u16);
            h.head = head % MAX_WINDOW as u16;
            for (i, slot) in h.buf.iter_mut().enumerate() {
                *slot = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(i + 3, &self))?;
            }
            h.resum();
            Ok(h)
        }
    }

    impl<'de> Deserialize<'de> for History {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            d.deserialize_tuple(3 + MAX_WINDOW, V)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn travel_of_a_ramp_and_of_a_constant() {
        let mut h = History::new(60);
        for i in 0..59 {
            h.push(1e-3 + f64::from(i) * 1e-5);
        }
        assert_eq!(h.travel_sum(60), None);
        h.push(1e-3 + 59.0 * 1e-5);
        // Half means 30 samples apart on a 10 um/sample ramp: 300 um, 30 * 300 quanta.
        assert_eq!(h.travel_sum(60), Some(9000));
        assert!(h.travelled(60, 0.3e-3) && !h.travelled(60, 0.31e-3));
        for _ in 0..100 {
            h.push(2e-3f32);
        }
        assert_eq!(h.travel_sum(60), Some(0));
        // At standstill the sums are equal: a zero threshold is met, any positive one is not.
        assert!(h.travelled(60, 0.0f64) && !h.travelled(60, 1e-6f64));
        h.clear();
        assert!(h.is_empty() && h.travel_sum(2).is_none());
    }

    #[test]
    fn the_smallest_window_opens_with_its_second_position() {
        // A window of 2 compares the last position with the one before: open as soon as
        // two are held, by the running sums and by summing anew alike.
        for window in [2u16, 0] {
            let mut h = History::new(window);
            h.push(0.0f64);
            assert_eq!(h.travel_sum(2), None, "history for {window}");
            h.push(7.0 * GATE_QUANTUM);
            assert_eq!(h.travel_sum(2), Some(7), "history for {window}");
            assert!(h.travelled(2, 7.0 * GATE_QUANTUM) && !h.travelled(2, 8.0 * GATE_QUANTUM));
        }
        // A window of 0 or 1 has no halves to compare.
        let mut h = History::new(2);
        h.push(0.0f64);
        h.push(1e-3f64);
        assert_eq!((h.travel_sum(0), h.travel_sum(1)), (None, None));
    }

    #[test]
    fn each_rule_allows_what_it_says_and_keeps_its_window() {
        let mut h = History::new(4);
        for y in [0.0, 0.0, 1e-3, 1e-3] {
            h.push(y);
        }
        // Half means 1 mm apart: a travel of 1 mm, over a 0.5 mm threshold, under 2 mm.
        let travel = |min_travel: f64| Gating::Travel { window: 4, min_travel };
        assert!(Gating::<f64>::Always.allows(&h) && !Gating::<f64>::Never.allows(&h));
        assert!(travel(0.5e-3).allows(&h) && !travel(2e-3).allows(&h));
        assert!(!travel(0.0).allows(&History::new(4)), "nothing held: no travel to judge");
        assert_eq!((travel(0.0).window(), Gating::<f64>::Always.window(), Gating::<f64>::Never.window()), (4, 0, 0));
        assert_eq!(Gating::<f64>::default().window(), DEFAULT_TRAVEL_WINDOW);
    }

    #[test]
    fn the_travel_rule_needs_an_even_window_in_range_and_a_threshold_in_range() {
        let travel = |window, min_travel: f64| Gating::Travel { window, min_travel };
        assert_eq!(travel(2, 0.0).validate(), Ok(()));
        assert_eq!(travel(MAX_WINDOW as u16, 1.0).validate(), Ok(()));
        assert_eq!(Gating::<f64>::default().validate(), Ok(()));
        for (g, field) in [
            (travel(0, 1e-4), "gating.window"),
            (travel(MAX_WINDOW as u16 + 2, 1e-4), "gating.window"),
            (travel(7, 1e-4), "gating.window (must be even)"),
            (travel(61, 1e-4), "gating.window (must be even)"),
            (travel(60, -1e-4), "gating.min_travel"),
            (travel(60, 1.5), "gating.min_travel"),
        ] {
            match g.validate() {
                Err(ConfigError::OutOfRange { field: f, .. }) => assert_eq!(f, field, "{g:?}"),
                other => panic!("{g:?}: {other:?}"),
            }
        }
        assert_eq!(Gating::<f64>::Always.validate(), Ok(()));
        assert_eq!(Gating::<f64>::Never.validate(), Ok(()));
    }

    #[test]
    fn the_ring_stays_in_its_buffer_and_a_cleared_history_is_a_new_one() {
        let mut h = History::new(60);
        assert!(h.is_empty());
        h.push(1e-3f64);
        assert!(!h.is_empty() && h.len() == 1);
        for k in 0..1000 {
            h.push(f64::from(k) * 1e-6);
            assert!(usize::from(h.head) < MAX_WINDOW, "head {} after {k}", h.head);
        }
        assert_eq!(usize::from(h.head), 1001 % MAX_WINDOW);
        assert_eq!(h.len(), MAX_WINDOW);
        h.clear();
        assert_eq!(h, History::new(60));
    }

    #[test]
    fn the_running_sums_never_read_a_slot_not_yet_written() {
        // A history restored from foreign data may hold anything in the slots beyond its
        // length: the sums must come from the pushed positions alone.
        let mut junk = History::new(6);
        junk.buf = [7_000; MAX_WINDOW];
        let mut plain = History::new(0);
        for k in 0..10 {
            let y = 1e-4 * f64::from(k * k);
            junk.push(y);
            plain.push(y);
            assert_eq!(junk.travel_sum(6), plain.travel_sum(6), "sample {k}");
        }
    }

    #[test]
    fn running_sums_equal_summing_anew() {
        // Brute force over random positions and every window the rule allows.
        let mut rng = clutch_model::Rng::new(5, 0);
        for window in (2..=64).step_by(2) {
            let mut running = History::new(window);
            let mut plain = History::new(0);
            for k in 0..300 {
                let y = 1e-3 * rng.normal();
                running.push(y);
                plain.push(y);
                assert_eq!(running.travel_sum(window), plain.travel_sum(window), "window {window}, sample {k}");
                if k == 150 {
                    running.clear();
                    plain.clear();
                }
            }
        }
    }
}

// Two attributes: cargo-mutants recognises `#[cfg(test)]` alone as test code.
#[cfg(test)]
#[cfg(feature = "serde")]
mod serde_tests {
    extern crate std;
    use super::*;
    use serde_json::{json, Value};
    use std::format;
    use std::string::ToString;
    use std::vec::Vec;

    /// A history for `window` with `n` positions pushed, each different.
    fn filled(window: u16, n: u32) -> History {
        let mut h = History::new(window);
        for k in 0..n {
            h.push(1e-6 * f64::from(k * k % 997));
        }
        h
    }

    #[test]
    fn a_history_round_trips_through_its_tuple_with_its_sums() {
        for (window, n) in [(0, 0), (0, 5), (2, 1), (60, 0), (60, 17), (60, 59), (60, 60), (60, 1000), (64, 200)] {
            let h = filled(window, n);
            let v = serde_json::to_value(h).unwrap();
            let t = v.as_array().expect("a tuple");
            assert_eq!(t.len(), 3 + MAX_WINDOW);
            assert_eq!((&t[0], &t[1], &t[2]), (&json!(h.len), &json!(h.head), &json!(h.half)));
            // The running sums are not stored: they are recomputed from the positions.
            let back: History = serde_json::from_value(v).unwrap();
            assert_eq!(back, h, "window {window}, {n} positions");
        }
    }

    #[test]
    fn a_foreign_history_is_read_into_range() {
        // A half beyond the buffer's, a head beyond it, a length beyond it: each brought
        // into range, and the sums are those of the positions read.
        let mut t: Vec<Value> = [200, 1000, 500].iter().map(|v| json!(v)).collect();
        t.extend((0..MAX_WINDOW).map(|i| json!(i * i)));
        let h: History = serde_json::from_value(Value::Array(t)).unwrap();
        assert_eq!(
            (h.len(), usize::from(h.head), usize::from(h.half)),
            (MAX_WINDOW, 1000 % MAX_WINDOW, MAX_WINDOW / 2)
        );
        let mut plain = h;
        plain.half = 0;
        assert_eq!(h.travel_sum(MAX_WINDOW as u16), plain.travel_sum(MAX_WINDOW as u16));
        assert!(h.travel_sum(MAX_WINDOW as u16).is_some_and(|d| d > 0));
    }

    #[test]
    fn a_short_history_names_its_length() {
        let good = serde_json::to_value(filled(60, 100)).unwrap();
        let t = good.as_array().unwrap().clone();
        for cut in [0, 1, 2, 3, 10, 3 + MAX_WINDOW - 1] {
            let e = serde_json::from_value::<History>(Value::Array(t[..cut].to_vec())).unwrap_err().to_string();
            assert!(e.contains(&format!("invalid length {cut}")), "cut at {cut}: {e}");
            assert!(e.contains(&format!("a tuple of {} values", 3 + MAX_WINDOW)), "{e}");
        }
    }
}
