//! The contact kernel's SIMD vector: `N` contacts side by side, one `f64` of each, as a
//! plain array. Every operation is lane by lane and IEEE-exact (no fused multiply-add), so
//! the compiler turns each into one vector instruction of whatever width the function it
//! lands in is compiled for (crate::kernel): two 128-bit halves on the x86-64 baseline,
//! one 256-bit AVX2 vector for `N = 4`, one 512-bit AVX-512 vector for `N = 8`; and a
//! contact gives bitwise the same result in any of them.

/// `N` values, one per contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Lanes<const N: usize>(pub [f64; N]);

/// A yes or no per lane, from a comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Mask<const N: usize>([bool; N]);

impl<const N: usize> Lanes<N> {
    pub const ZERO: Self = Lanes([0.0; N]);
    pub const HALF: Self = Lanes([0.5; N]);
    pub const ONE: Self = Lanes([1.0; N]);

    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        Lanes([x; N])
    }

    #[inline(always)]
    pub fn from_array(values: [f64; N]) -> Self {
        Lanes(values)
    }

    #[inline(always)]
    pub fn to_array(self) -> [f64; N] {
        self.0
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Lanes(std::array::from_fn(|l| f(self.0[l])))
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Lanes(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// The larger of each pair of lanes (`o` where either is NaN, as `maxpd` gives).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }

    #[inline(always)]
    pub fn simd_gt(self, o: Self) -> Mask<N> {
        Mask(std::array::from_fn(|l| self.0[l] > o.0[l]))
    }
}

impl<const N: usize> Mask<N> {
    /// `t` in the lanes that say yes, `f` in the others.
    #[inline(always)]
    pub fn select(self, t: Lanes<N>, f: Lanes<N>) -> Lanes<N> {
        Lanes(std::array::from_fn(
            |l| if self.0[l] { t.0[l] } else { f.0[l] },
        ))
    }
}

macro_rules! lane_operator {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> std::ops::$trait for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}

lane_operator!(Add, add, +);
lane_operator!(Sub, sub, -);
lane_operator!(Mul, mul, *);
lane_operator!(Div, div, /);

impl<const N: usize> std::ops::Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}
