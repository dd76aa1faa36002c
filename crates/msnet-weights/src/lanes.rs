//! The kernels' arithmetic on a group of queries, written once ([`Simd`]) for four number types: one `f32` (the
//! scalar [`crate::tanh::fast_tanh`]), [`Lanes`] (eight `f32` in an array: baseline x86-64 and every other
//! target, multiply then add) and, on x86-64, [`Avx2`] (one 256-bit register, fused multiply-add) and
//! [`Avx512`] (one 512-bit register, sixteen queries), whose methods are only ever inlined into a function
//! compiled for those features after the CPU was checked.
//! Explicit registers rather than the auto-vectoriser: with plain arrays LLVM split the second layer's tanh
//! into 128-bit halves spilled to the stack.

/// Queries evaluated together by the portable and AVX2 kernels.
pub const LANES: usize = 8;

/// What the network kernels need of a group of `N` f32 values.
pub(crate) trait Simd: Copy {
    /// Values per group.
    const N: usize;
    fn splat(v: f32) -> Self;
    /// The first `N` values of `a`.
    fn load(a: &[f32]) -> Self;
    /// Into the first `N` values of `out`.
    fn store(self, out: &mut [f32]);
    /// `self · b + c`: fused (one rounding) for [`Avx2`], a multiply then an add otherwise.
    fn madd(self, b: Self, c: Self) -> Self;
    fn add(self, b: Self) -> Self;
    fn mul(self, b: Self) -> Self;
    fn div(self, b: Self) -> Self;
    /// `f32::clamp` (NaN stays NaN).
    fn clamp(self, lo: f32, hi: f32) -> Self;
    /// `floor`, for |x| < 2³¹.
    fn floor(self) -> Self;
    /// 2ᵏ for integral k in [−126, 127].
    fn pow2i(self) -> Self;
}

#[inline(always)]
fn floor_small(x: f32) -> f32 {
    let t = (x as i32) as f32;
    if t > x { t - 1.0 } else { t }
}

#[inline(always)]
fn pow2i_scalar(k: f32) -> f32 {
    f32::from_bits(((k as i32 + 127) as u32) << 23)
}

impl Simd for f32 {
    const N: usize = 1;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn load(a: &[f32]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        out[0] = self;
    }
    #[inline(always)]
    fn madd(self, b: Self, c: Self) -> Self {
        self * b + c
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self + b
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self * b
    }
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        self / b
    }
    #[inline(always)]
    fn clamp(self, lo: f32, hi: f32) -> Self {
        f32::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        floor_small(self)
    }
    #[inline(always)]
    fn pow2i(self) -> Self {
        pow2i_scalar(self)
    }
}

/// Eight values in an array; each operation is a loop over the lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Lanes(pub [f32; LANES]);

impl Lanes {
    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> Self {
        Lanes(self.0.map(f))
    }
    #[inline(always)]
    fn zip(self, b: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        Lanes(std::array::from_fn(|i| f(self.0[i], b.0[i])))
    }
}

impl Simd for Lanes {
    const N: usize = LANES;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Lanes([v; LANES])
    }
    #[inline(always)]
    fn load(a: &[f32]) -> Self {
        Lanes(a[..LANES].try_into().expect("LANES values"))
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        out[..LANES].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn madd(self, b: Self, c: Self) -> Self {
        Lanes(std::array::from_fn(|i| self.0[i] * b.0[i] + c.0[i]))
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self.zip(b, |x, y| x + y)
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self.zip(b, |x, y| x * y)
    }
    #[inline(always)]
    fn div(self, b: Self) -> Self {
        self.zip(b, |x, y| x / y)
    }
    #[inline(always)]
    fn clamp(self, lo: f32, hi: f32) -> Self {
        self.map(|x| x.clamp(lo, hi))
    }
    #[inline(always)]
    fn floor(self) -> Self {
        self.map(floor_small)
    }
    #[inline(always)]
    fn pow2i(self) -> Self {
        self.map(pow2i_scalar)
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::Avx2;
#[cfg(target_arch = "x86_64")]
pub(crate) use avx512::Avx512;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Simd;
    use std::arch::x86_64::*;

    /// One 256-bit register. Only for code compiled with `avx2,fma` enabled and run after the CPU was checked:
    /// the methods call the intrinsics without a check of their own.
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct Avx2(__m256);

    // SAFETY (every `unsafe` block below): the methods are inlined only into `#[target_feature(enable =
    // "avx2,fma")]` kernels, which are called only after `is_x86_feature_detected!` found both features; loads
    // and stores go through slices whose length is asserted first.
    impl Simd for Avx2 {
        const N: usize = 8;
        #[inline(always)]
        fn splat(v: f32) -> Self {
            Avx2(unsafe { _mm256_set1_ps(v) })
        }
        #[inline(always)]
        fn load(a: &[f32]) -> Self {
            let a = &a[..8];
            Avx2(unsafe { _mm256_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32]) {
            let out = &mut out[..8];
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn madd(self, b: Self, c: Self) -> Self {
            Avx2(unsafe { _mm256_fmadd_ps(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn add(self, b: Self) -> Self {
            Avx2(unsafe { _mm256_add_ps(self.0, b.0) })
        }
        #[inline(always)]
        fn mul(self, b: Self) -> Self {
            Avx2(unsafe { _mm256_mul_ps(self.0, b.0) })
        }
        #[inline(always)]
        fn div(self, b: Self) -> Self {
            Avx2(unsafe { _mm256_div_ps(self.0, b.0) })
        }
        #[inline(always)]
        fn clamp(self, lo: f32, hi: f32) -> Self {
            // max(lo, x) then min(hi, ·) with x as the second operand: NaN passes through, as f32::clamp.
            unsafe {
                let x = _mm256_max_ps(_mm256_set1_ps(lo), self.0);
                Avx2(_mm256_min_ps(_mm256_set1_ps(hi), x))
            }
        }
        #[inline(always)]
        fn floor(self) -> Self {
            Avx2(unsafe { _mm256_floor_ps(self.0) })
        }
        #[inline(always)]
        fn pow2i(self) -> Self {
            unsafe {
                let k = _mm256_cvtps_epi32(self.0);
                let bits = _mm256_slli_epi32::<23>(_mm256_add_epi32(k, _mm256_set1_epi32(127)));
                Avx2(_mm256_castsi256_ps(bits))
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::Simd;
    use std::arch::x86_64::*;

    /// One 512-bit register (sixteen queries). As [`super::Avx2`]: only for code compiled with `avx512f`
    /// enabled and run after the CPU was checked.
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct Avx512(__m512);

    // SAFETY (every `unsafe` block below): the methods are inlined only into `#[target_feature(enable =
    // "avx512f")]` kernels, which are called only after `is_x86_feature_detected!("avx512f")`; loads and
    // stores go through slices whose length is asserted first.
    impl Simd for Avx512 {
        const N: usize = 16;
        #[inline(always)]
        fn splat(v: f32) -> Self {
            Avx512(unsafe { _mm512_set1_ps(v) })
        }
        #[inline(always)]
        fn load(a: &[f32]) -> Self {
            let a = &a[..16];
            Avx512(unsafe { _mm512_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, out: &mut [f32]) {
            let out = &mut out[..16];
            unsafe { _mm512_storeu_ps(out.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn madd(self, b: Self, c: Self) -> Self {
            Avx512(unsafe { _mm512_fmadd_ps(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn add(self, b: Self) -> Self {
            Avx512(unsafe { _mm512_add_ps(self.0, b.0) })
        }
        #[inline(always)]
        fn mul(self, b: Self) -> Self {
            Avx512(unsafe { _mm512_mul_ps(self.0, b.0) })
        }
        #[inline(always)]
        fn div(self, b: Self) -> Self {
            Avx512(unsafe { _mm512_div_ps(self.0, b.0) })
        }
        #[inline(always)]
        fn clamp(self, lo: f32, hi: f32) -> Self {
            // As Avx2::clamp: x second, so that NaN passes through.
            unsafe {
                let x = _mm512_max_ps(_mm512_set1_ps(lo), self.0);
                Avx512(_mm512_min_ps(_mm512_set1_ps(hi), x))
            }
        }
        #[inline(always)]
        fn floor(self) -> Self {
            Avx512(unsafe {
                _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(self.0)
            })
        }
        #[inline(always)]
        fn pow2i(self) -> Self {
            unsafe {
                let k = _mm512_cvtps_epi32(self.0);
                let bits = _mm512_slli_epi32::<23>(_mm512_add_epi32(k, _mm512_set1_epi32(127)));
                Avx512(_mm512_castsi512_ps(bits))
            }
        }
    }
}
