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

/// `[f(0), …, f(M − 1)]`: `std::array::from_fn` written as a loop. In the batch kernel LLVM
/// leaves `from_fn` out of line (`core::array::try_from_fn`, a call per use and the values
/// through memory); this inlines. The values are the same, computed in the same order.
#[inline(always)]
pub fn array<T: Real, const M: usize>(mut f: impl FnMut(usize) -> T) -> [T; M] {
    let mut r = [T::splat(0.0); M];
    for (i, v) in r.iter_mut().enumerate() {
        *v = f(i);
    }
    r
}

/// N values side by side, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const N: usize>(pub [f64; N]);

/// The values of `v` as one contiguous slice, lane by lane within each element. With 8 lanes
/// (AVX-512) LLVM vectorises a loop over the elements of `v` whose body acts on whole lanes
/// with gathers and scatters, and an element-wise loop over this slice with plain vector
/// loads; with 4 lanes (AVX2) the loop over whole lanes is the better one (the flat loop of
/// 17·4 values ends in a scalar remainder).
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
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        // A plain loop rather than `std::array::from_fn`, which LLVM leaves out of line
        // (`core::array::try_from_fn`) in the batch kernel.
        let mut r = [0.0; N];
        for (i, v) in r.iter_mut().enumerate() {
            *v = f(i);
        }
        Lanes(r)
    }
}

/// A comparison's result per lane, as SIMD compares give it: every bit set where it holds, none
/// where it does not, so that a selection is one blend instruction, not a branch per lane (as
/// with a `[bool; N]` mask, which LLVM packs into bytes and unpacks again).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LaneMask<const N: usize>(pub [u64; N]);

impl<const N: usize> LaneMask<N> {
    /// The mask set where `b` is.
    #[inline(always)]
    pub fn from_bools(b: [bool; N]) -> Self {
        LaneMask(b.map(|b| if b { u64::MAX } else { 0 }))
    }

    /// Whether lane `i` is set.
    #[inline(always)]
    pub fn get(&self, i: usize) -> bool {
        self.0[i] != 0
    }

    #[inline(always)]
    fn compare(a: &[f64; N], b: &[f64; N], f: impl Fn(f64, f64) -> bool) -> Self {
        let mut m = [0u64; N];
        for (i, v) in m.iter_mut().enumerate() {
            *v = if f(a[i], b[i]) { u64::MAX } else { 0 };
        }
        LaneMask(m)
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
    type Mask = LaneMask<N>;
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
        // f64's rule lane by lane: `o` where `o > self`, else `self` (NaN in either: `self`).
        Real::select(o.gt(self), o, self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Real::select(self.gt(o), o, self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> LaneMask<N> {
        LaneMask::compare(&self.0, &o.0, |a, b| a > b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> LaneMask<N> {
        LaneMask::compare(&self.0, &o.0, |a, b| a <= b)
    }
    #[inline(always)]
    fn and(a: LaneMask<N>, b: LaneMask<N>) -> LaneMask<N> {
        let mut m = a.0;
        for (v, w) in m.iter_mut().zip(b.0) {
            *v &= w;
        }
        LaneMask(m)
    }
    #[inline(always)]
    fn any(m: LaneMask<N>) -> bool {
        m.0.iter().fold(0, |a, &b| a | b) != 0
    }
    #[inline(always)]
    fn select(m: LaneMask<N>, a: Self, b: Self) -> Self {
        // Written as a choice per lane, which LLVM turns into one blend on the compare's mask
        // (measured faster with AVX2 than the same blend spelt as bitwise and/or).
        let mut r = [0.0; N];
        for (i, v) in r.iter_mut().enumerate() {
            *v = if m.0[i] != 0 { a.0[i] } else { b.0[i] };
        }
        Lanes(r)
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
            assert_eq!(Real::gt(a, b).get(i), x > y);
            assert_eq!(Real::le(a, b).get(i), x <= y);
        }
        // NaN in self propagates through max and min (a clamp keeps a NaN a NaN).
        assert!(Real::max(f64::NAN, 0.0).is_nan() && Real::min(f64::NAN, 1.0).is_nan());
        assert_eq!(Real::max(1.0, 2.0), 2.0);
        assert_eq!(Real::min(1.0, 2.0), 1.0);
        let m = Real::gt(a, b);
        assert_eq!(Real::select(m, a, b).0[..2], [1.5, 3.0]);
        assert!(<Lanes<4> as Real>::any(m));
        assert!(!<Lanes<4> as Real>::any(LaneMask::from_bools([false; 4])));
        // Selection keeps every bit: −0, NaN payloads, subnormals.
        let odd = Lanes([-0.0, f64::from_bits(0x7ff8_0000_0000_1234), 5e-324, 1.0]);
        let other = Lanes([0.0; 4]);
        let all = LaneMask::from_bools([true; 4]);
        let none = LaneMask::from_bools([false; 4]);
        for i in 0..4 {
            assert_eq!(
                Real::select(all, odd, other).0[i].to_bits(),
                odd.0[i].to_bits()
            );
            assert_eq!(
                Real::select(none, other, odd).0[i].to_bits(),
                odd.0[i].to_bits()
            );
        }
        // max and min by f64's rule where the lanes hold signed zeros and NaN in `other`.
        let z = Lanes([0.0, -0.0, 1.0, 2.0]);
        let w = Lanes([-0.0, 0.0, f64::NAN, 3.0]);
        for i in 0..4 {
            let (x, y) = (z.0[i], w.0[i]);
            assert_eq!(Real::max(z, w).0[i].to_bits(), Real::max(x, y).to_bits());
            assert_eq!(Real::min(z, w).0[i].to_bits(), Real::min(x, y).to_bits());
        }
    }
}
