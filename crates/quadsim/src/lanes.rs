//! Numbers computed one at a time or many side by side.
//!
//! The 3D model and the geometric controller are written once, generic over [`Real`]: with
//! `f64` they fly one vehicle ([`crate::model::Quad3d::deriv`],
//! [`crate::control::Geometric::command`]); with [`Lanes<N>`] they fly N vehicles at once, one
//! per lane, which the compiler turns into SIMD instructions ([`crate::sim::batch`]).
//!
//! Every operation acts on each lane exactly as the `f64` operation does (no fused
//! multiply-add, no reassociation, the same comparisons and selections), so a flight computed
//! in a lane is bitwise the flight computed alone.
//!
//! Hand-written because the standard library's portable SIMD (`std::simd`) is not stable and
//! the crates offering f64 vectors pick the instruction set when compiling, whereas the batch
//! runner picks it at run time (AVX-512, AVX2 or the x86-64 baseline) so that one binary uses
//! what the machine has. Plain arrays with element-wise loops are what LLVM vectorises.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number type the model and controller can be computed in.
///
/// `max` and `min` propagate a NaN in `self` (unlike `f64::max`), so a NaN never turns into a
/// finite clamped value.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The result of a comparison: `bool`, or one `bool` per lane.
    type Mask: Copy;
    /// `v` in every lane.
    fn splat(v: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// The larger of the two; `self` when either is NaN (`self` is NaN or `other` is not
    /// larger).
    fn max(self, other: Self) -> Self;
    /// The smaller of the two; `self` when either is NaN.
    fn min(self, other: Self) -> Self;
    /// `self > other`, per lane.
    fn gt(self, other: Self) -> Self::Mask;
    /// `self <= other`, per lane.
    fn le(self, other: Self) -> Self::Mask;
    /// Both masks, per lane.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether any lane of the mask is set.
    fn any(m: Self::Mask) -> bool;
    /// `a` where the mask is set, else `b`, per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, other: f64) -> f64 {
        if other > self {
            other
        } else {
            self
        }
    }
    #[inline(always)]
    fn min(self, other: f64) -> f64 {
        if other < self {
            other
        } else {
            self
        }
    }
    #[inline(always)]
    fn gt(self, other: f64) -> bool {
        self > other
    }
    #[inline(always)]
    fn le(self, other: f64) -> bool {
        self <= other
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
}

/// N values side by side, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const N: usize>(pub [f64; N]);

/// The values of `v` as one contiguous slice, lane by lane within each element (element-wise
/// loops over it vectorise as plain arrays do; a loop over the elements of `v` whose body acts
/// on whole lanes can end up in gathers and scatters).
#[inline(always)]
#[allow(unsafe_code)]
pub fn flat_mut<const N: usize>(v: &mut [Lanes<N>]) -> &mut [f64] {
    let len = v.len() * N;
    // SAFETY: `Lanes<N>` is `repr(transparent)` over `[f64; N]`, so a slice of them is
    // `len` contiguous, initialised f64 values, borrowed mutably for the same lifetime.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<f64>(), len) }
}

/// [`flat_mut`] for shared slices.
#[inline(always)]
#[allow(unsafe_code)]
pub fn flat<const N: usize>(v: &[Lanes<N>]) -> &[f64] {
    // SAFETY: as in `flat_mut`.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f64>(), v.len() * N) }
}

impl<const N: usize> Lanes<N> {
    /// The lanes `f(0), …, f(N − 1)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }
}

macro_rules! lanes_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                Lanes(r)
            }
        }
        impl<const N: usize> $tr<f64> for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                Lanes(self.0.map(|v| v $op o))
            }
        }
    };
}
lanes_op!(Add, add, +);
lanes_op!(Sub, sub, -);
lanes_op!(Mul, mul, *);
lanes_op!(Div, div, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(self.0.map(|v| -v))
    }
}

impl<const N: usize> Real for Lanes<N> {
    type Mask = [bool; N];
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; N])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Lanes(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Lanes::from_fn(|i| Real::max(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Lanes::from_fn(|i| Real::min(self.0[i], o.0[i]))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; N] {
        std::array::from_fn(|i| self.0[i] > o.0[i])
    }
    #[inline(always)]
    fn le(self, o: Self) -> [bool; N] {
        std::array::from_fn(|i| self.0[i] <= o.0[i])
    }
    #[inline(always)]
    fn and(a: [bool; N], b: [bool; N]) -> [bool; N] {
        std::array::from_fn(|i| a[i] & b[i])
    }
    #[inline(always)]
    fn any(m: [bool; N]) -> bool {
        m.iter().fold(false, |a, &b| a | b)
    }
    #[inline(always)]
    fn select(m: [bool; N], a: Self, b: Self) -> Self {
        Lanes::from_fn(|i| if m[i] { a.0[i] } else { b.0[i] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_act_as_f64_in_each_lane() {
        let a = Lanes([1.5, -2.0, f64::NAN, 0.0]);
        let b = Lanes([0.5, 3.0, 1.0, -0.0]);
        for i in 0..4 {
            let (x, y) = (a.0[i], b.0[i]);
            let same = |l: f64, s: f64| l.to_bits() == s.to_bits() || (l.is_nan() && s.is_nan());
            assert!(same((a + b).0[i], x + y));
            assert!(same((a - b).0[i], x - y));
            assert!(same((a * b).0[i], x * y));
            assert!(same((a / b).0[i], x / y));
            assert!(same((a * 2.0).0[i], x * 2.0));
            assert!(same(Real::max(a, b).0[i], Real::max(x, y)));
            assert!(same(Real::min(a, b).0[i], Real::min(x, y)));
            assert!(same(Real::sqrt(b).0[i], y.sqrt()));
            assert_eq!(Real::gt(a, b)[i], x > y);
            assert_eq!(Real::le(a, b)[i], x <= y);
        }
        // NaN in self propagates through max and min (a clamp keeps a NaN a NaN).
        assert!(Real::max(f64::NAN, 0.0).is_nan() && Real::min(f64::NAN, 1.0).is_nan());
        assert_eq!(Real::max(1.0, 2.0), 2.0);
        assert_eq!(Real::min(1.0, 2.0), 1.0);
        let m = Real::gt(a, b);
        assert_eq!(Real::select(m, a, b).0[..2], [1.5, 3.0]);
        assert!(<Lanes<4> as Real>::any(m));
        assert!(!<Lanes<4> as Real>::any([false; 4]));
    }
}
