//! [`Rgb`]: one f64 per colour channel, with the arithmetic the estimators' equations need (per-channel sums,
//! products and scaling, `exp`, the largest channel, finite-or-zero), so that `T · σs · L` reads as it is written
//! instead of as a `std::array::from_fn(|k| …)` block.

use std::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, MulAssign, Neg, Sub};

/// Number of colour channels (R, G, B) everywhere in msnet.
pub const CHANNELS: usize = 3;
/// Channel names, in storage order.
pub const CHANNEL_NAMES: [&str; CHANNELS] = ["R", "G", "B"];

/// One value per colour channel (R, G, B), in f64. Serialised as a JSON array of three numbers.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct Rgb(pub [f64; CHANNELS]);

impl Rgb {
    pub const ZERO: Rgb = Rgb([0.0; CHANNELS]);
    pub const ONE: Rgb = Rgb([1.0; CHANNELS]);

    /// The same value in every channel.
    #[inline]
    pub const fn splat(v: f64) -> Rgb {
        Rgb([v; CHANNELS])
    }

    /// Channel c's value from `f(c)`.
    #[inline]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Rgb {
        Rgb(std::array::from_fn(f))
    }

    /// `f` applied to every channel.
    #[inline]
    pub fn map(self, f: impl FnMut(f64) -> f64) -> Rgb {
        Rgb(self.0.map(f))
    }

    /// e^x per channel.
    #[inline]
    pub fn exp(self) -> Rgb {
        self.map(f64::exp)
    }

    /// Transmittance e^{−σt·length} per channel of the extinction `self` over `length`.
    #[inline]
    pub fn transmittance(self, length: f64) -> Rgb {
        self.map(|s| (-s * length).exp())
    }

    /// The largest channel.
    #[inline]
    pub fn max_channel(self) -> f64 {
        self.0.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The sum of the channels.
    #[inline]
    pub fn sum(self) -> f64 {
        self.0.iter().sum()
    }

    /// The mean of the channels.
    #[inline]
    pub fn mean(self) -> f64 {
        self.sum() / CHANNELS as f64
    }

    /// Every channel zero.
    #[inline]
    pub fn is_zero(self) -> bool {
        self == Rgb::ZERO
    }

    /// Non-finite channels (NaN, ±∞) replaced by 0: what an estimator adds when one sample overflowed.
    #[inline]
    pub fn finite_or_zero(self) -> Rgb {
        self.map(|v| if v.is_finite() { v } else { 0.0 })
    }

    #[inline]
    pub fn iter(&self) -> std::slice::Iter<'_, f64> {
        self.0.iter()
    }

    #[inline]
    pub fn iter_mut(&mut self) -> std::slice::IterMut<'_, f64> {
        self.0.iter_mut()
    }
}

impl From<[f64; CHANNELS]> for Rgb {
    #[inline]
    fn from(v: [f64; CHANNELS]) -> Rgb {
        Rgb(v)
    }
}

impl From<Rgb> for [f64; CHANNELS] {
    #[inline]
    fn from(v: Rgb) -> [f64; CHANNELS] {
        v.0
    }
}

impl PartialEq<[f64; CHANNELS]> for Rgb {
    #[inline]
    fn eq(&self, o: &[f64; CHANNELS]) -> bool {
        self.0 == *o
    }
}

impl IntoIterator for Rgb {
    type Item = f64;
    type IntoIter = std::array::IntoIter<f64, CHANNELS>;
    #[inline]
    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

impl<'a> IntoIterator for &'a Rgb {
    type Item = &'a f64;
    type IntoIter = std::slice::Iter<'a, f64>;
    #[inline]
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

impl Index<usize> for Rgb {
    type Output = f64;
    #[inline]
    fn index(&self, c: usize) -> &f64 {
        &self.0[c]
    }
}

impl IndexMut<usize> for Rgb {
    #[inline]
    fn index_mut(&mut self, c: usize) -> &mut f64 {
        &mut self.0[c]
    }
}

impl Add for Rgb {
    type Output = Rgb;
    #[inline]
    fn add(self, o: Rgb) -> Rgb {
        Rgb::from_fn(|c| self.0[c] + o.0[c])
    }
}

impl AddAssign for Rgb {
    #[inline]
    fn add_assign(&mut self, o: Rgb) {
        for c in 0..CHANNELS {
            self.0[c] += o.0[c];
        }
    }
}

impl Sub for Rgb {
    type Output = Rgb;
    #[inline]
    fn sub(self, o: Rgb) -> Rgb {
        Rgb::from_fn(|c| self.0[c] - o.0[c])
    }
}

impl Neg for Rgb {
    type Output = Rgb;
    #[inline]
    fn neg(self) -> Rgb {
        self.map(|v| -v)
    }
}

/// Per-channel product.
impl Mul for Rgb {
    type Output = Rgb;
    #[inline]
    fn mul(self, o: Rgb) -> Rgb {
        Rgb::from_fn(|c| self.0[c] * o.0[c])
    }
}

impl Mul<f64> for Rgb {
    type Output = Rgb;
    #[inline]
    fn mul(self, s: f64) -> Rgb {
        self.map(|v| v * s)
    }
}

impl Mul<Rgb> for f64 {
    type Output = Rgb;
    #[inline]
    fn mul(self, v: Rgb) -> Rgb {
        v.map(|x| self * x)
    }
}

impl MulAssign<f64> for Rgb {
    #[inline]
    fn mul_assign(&mut self, s: f64) {
        self.0.iter_mut().for_each(|v| *v *= s);
    }
}

impl MulAssign for Rgb {
    #[inline]
    fn mul_assign(&mut self, o: Rgb) {
        for c in 0..CHANNELS {
            self.0[c] *= o.0[c];
        }
    }
}

impl Div<f64> for Rgb {
    type Output = Rgb;
    #[inline]
    fn div(self, s: f64) -> Rgb {
        self.map(|v| v / s)
    }
}

/// Per-channel quotient.
impl Div for Rgb {
    type Output = Rgb;
    #[inline]
    fn div(self, o: Rgb) -> Rgb {
        Rgb::from_fn(|c| self.0[c] / o.0[c])
    }
}

impl std::iter::Sum for Rgb {
    #[inline]
    fn sum<I: Iterator<Item = Rgb>>(iter: I) -> Rgb {
        iter.fold(Rgb::ZERO, |a, b| a + b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_is_per_channel_and_exact() {
        let a = Rgb([1.0, 2.0, 4.0]);
        let b = Rgb([0.5, 0.25, 2.0]);
        assert_eq!(a + b, Rgb([1.5, 2.25, 6.0]));
        assert_eq!(a - b, Rgb([0.5, 1.75, 2.0]));
        assert_eq!(a * b, Rgb([0.5, 0.5, 8.0]));
        assert_eq!(a / b, Rgb([2.0, 8.0, 2.0]));
        assert_eq!(a * 2.0, 2.0 * a);
        assert_eq!(a / 2.0, Rgb([0.5, 1.0, 2.0]));
        assert_eq!(-a, Rgb([-1.0, -2.0, -4.0]));
        let mut c = a;
        c += b;
        c *= 2.0;
        c *= b;
        assert_eq!(c, Rgb([1.5, 1.125, 24.0]));
        assert_eq!([a, b].into_iter().sum::<Rgb>(), a + b);
        assert_eq!((a.sum(), a.mean(), a.max_channel()), (7.0, 7.0 / 3.0, 4.0));
        assert_eq!(a[2], 4.0);
    }

    #[test]
    fn exp_transmittance_and_finite_or_zero() {
        let s = Rgb([0.0, 1.0, 1e6]);
        assert_eq!(s.transmittance(2.0), Rgb([1.0, (-2.0f64).exp(), 0.0]));
        assert_eq!(
            Rgb([0.0, 1.0, -1.0]).exp(),
            Rgb([1.0, 1f64.exp(), (-1f64).exp()])
        );
        let bad = Rgb([f64::NAN, f64::INFINITY, 3.0]);
        assert_eq!(bad.finite_or_zero(), Rgb([0.0, 0.0, 3.0]));
        assert!(Rgb::ZERO.is_zero() && !Rgb::splat(1e-300).is_zero());
        assert_eq!(
            serde_json::to_string(&Rgb([1.0, 2.0, 3.5])).unwrap(),
            "[1.0,2.0,3.5]"
        );
        let back: Rgb = serde_json::from_str("[1, 2, 3.5]").unwrap();
        assert_eq!(back, Rgb([1.0, 2.0, 3.5]));
    }
}
