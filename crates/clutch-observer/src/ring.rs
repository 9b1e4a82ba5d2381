//! A fixed-size ring of the last `N` values (no allocation), for the delay lines of the
//! least-squares adaptation; serialised as a sequence, newest first.

use clutch_model::Real;

/// The last `N` values pushed, newest first. Two rings are equal when they hold the same
/// values in the same order (where the storage starts does not matter: a ring read back
/// from its serialised form starts at index 0).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ring<T, const N: usize> {
    values: [T; N],
    /// Index of the newest value.
    head: usize,
}

impl<T: Real, const N: usize> Ring<T, N> {
    /// A ring holding `x` `N` times.
    pub(crate) fn filled(x: T) -> Self {
        Self { values: [x; N], head: 0 }
    }

    /// Push `x`, dropping the oldest value.
    #[inline]
    pub(crate) fn push(&mut self, x: T) {
        self.head = self.next_head();
        if let Some(slot) = self.values.get_mut(self.head) {
            *slot = x;
        }
    }

    /// The value pushed `age` pushes ago (0: the newest); the oldest for an age beyond it.
    #[inline]
    pub(crate) fn get(&self, age: usize) -> T {
        let age = age.min(N.saturating_sub(1));
        let i = (self.head + age) % N.max(1);
        self.values.get(i).copied().unwrap_or(T::ZERO)
    }

    /// What the next push overwrites: with [`Ring::rewind`], a push taken back without a
    /// copy of the whole ring (the rollback of a faulty update).
    #[inline]
    pub(crate) fn mark(&self) -> Mark<T> {
        let next = self.next_head();
        Mark { head: self.head, slot: self.values.get(next).copied().unwrap_or(T::ZERO) }
    }

    /// The ring as it was at `mark`, provided at most one push came after it.
    #[inline]
    pub(crate) fn rewind(&mut self, mark: Mark<T>) {
        self.head = mark.head;
        let next = self.next_head();
        if let Some(slot) = self.values.get_mut(next) {
            *slot = mark.slot;
        }
    }

    /// The index the next push writes.
    #[inline]
    fn next_head(&self) -> usize {
        if self.head == 0 {
            N.saturating_sub(1)
        } else {
            self.head - 1
        }
    }

    /// The values in storage order (for checks that do not depend on the order: cheaper
    /// than `iter`, which computes each index).
    pub(crate) fn stored(&self) -> &[T; N] {
        &self.values
    }

    /// The values newest first.
    #[cfg(any(test, feature = "serde"))]
    pub(crate) fn iter(&self) -> impl Iterator<Item = T> + '_ {
        (0..N).map(move |age| self.get(age))
    }
}

/// A ring's head and the value its next push overwrites ([`Ring::mark`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mark<T> {
    head: usize,
    slot: T,
}

impl<T: PartialEq, const N: usize> PartialEq for Ring<T, N> {
    fn eq(&self, other: &Self) -> bool {
        (0..N)
            .all(|age| self.values.get((self.head + age) % N.max(1)) == other.values.get((other.head + age) % N.max(1)))
    }
}

#[cfg(feature = "serde")]
impl<T: Real + serde::Serialize, const N: usize> serde::Serialize for Ring<T, N> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(N)?;
        for v in self.iter() {
            t.serialize_element(&v)?;
        }
        t.end()
    }
}

#[cfg(feature = "serde")]
impl<'de, T: Real + serde::Deserialize<'de>, const N: usize> serde::Deserialize<'de> for Ring<T, N> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit<T, const N: usize>(core::marker::PhantomData<T>);
        impl<'de, T: Real + serde::Deserialize<'de>, const N: usize> serde::de::Visitor<'de> for Visit<T, N> {
            type Value = Ring<T, N>;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(f, "a sequence of {N} numbers")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut values = [T::ZERO; N];
                for (i, slot) in values.iter_mut().enumerate() {
                    *slot = seq.next_element()?.ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(Ring { values, head: 0 })
            }
        }
        d.deserialize_tuple(N, Visit::<T, N>(core::marker::PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::Ring;

    #[test]
    fn the_newest_comes_first_and_the_oldest_drops_out() {
        let mut r = Ring::<f64, 3>::filled(0.0);
        for x in [1.0, 2.0, 3.0, 4.0] {
            r.push(x);
        }
        assert_eq!((r.get(0), r.get(1), r.get(2), r.get(9)), (4.0, 3.0, 2.0, 2.0));
        assert_eq!(r.iter().collect::<heapless_vec::Vec3>(), heapless_vec::Vec3([4.0, 3.0, 2.0]));
    }

    #[test]
    fn equality_is_by_the_values_in_order_not_by_storage() {
        let mut a = Ring::<f64, 3>::filled(0.0);
        for x in [1.0, 2.0, 3.0, 4.0] {
            a.push(x);
        }
        // The same values newest first, stored from index 0.
        let b = Ring::<f64, 3> { values: [4.0, 3.0, 2.0], head: 0 };
        assert_ne!(a.head, b.head);
        assert_eq!(a, b);
        let c = Ring::<f64, 3> { values: [4.0, 2.0, 3.0], head: 0 };
        assert_ne!(a, c);
    }

    #[test]
    fn a_push_after_a_mark_is_taken_back_to_the_storage() {
        let mut r = Ring::<f64, 3>::filled(0.0);
        for x in [1.0, 2.0, 3.0, 4.0, 5.0] {
            let before = r;
            let mark = r.mark();
            r.push(x);
            r.push(x + 0.5);
            let mut back = r;
            back.rewind(mark);
            // Two pushes are more than a mark covers: not the ring of before.
            assert!(back != before);
            r.rewind(r.mark());
            let mark = r.mark();
            let kept = r;
            r.push(-x);
            assert!(r != kept);
            r.rewind(mark);
            // Storage and head, not only the order of the values.
            assert_eq!((r.values, r.head), (kept.values, kept.head));
        }
        // A ring of one value.
        let mut one = Ring::<f64, 1>::filled(7.0);
        let mark = one.mark();
        one.push(8.0);
        one.rewind(mark);
        assert_eq!((one.values, one.head), ([7.0], 0));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn the_serialised_form_is_newest_first_and_a_wrong_one_is_named() {
        extern crate std;
        use std::string::ToString;
        let mut r = Ring::<f64, 3>::filled(0.0);
        for x in [1.0, 2.0, 3.0] {
            r.push(x);
        }
        let text = serde_json::to_string(&r).unwrap();
        assert_eq!(text, "[3.0,2.0,1.0]");
        assert_eq!(serde_json::from_str::<Ring<f64, 3>>(&text).unwrap(), r);
        let e = serde_json::from_str::<Ring<f64, 3>>("{}").unwrap_err().to_string();
        assert!(e.contains("a sequence of 3 numbers"), "{e}");
        let e = serde_json::from_str::<Ring<f64, 3>>("[1.0, 2.0]").unwrap_err().to_string();
        assert!(e.contains("invalid length 2") && e.contains("a sequence of 3 numbers"), "{e}");
    }

    mod heapless_vec {
        #[derive(Debug, PartialEq)]
        pub struct Vec3(pub [f64; 3]);
        impl FromIterator<f64> for Vec3 {
            fn from_iter<I: IntoIterator<Item = f64>>(it: I) -> Self {
                let mut v = [0.0; 3];
                for (s, x) in v.iter_mut().zip(it) {
                    *s = x;
                }
                Vec3(v)
            }
        }
    }
}
