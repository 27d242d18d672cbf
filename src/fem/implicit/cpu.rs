//! Kernels compiled a second time for AVX2 and FMA, chosen at run time.
//!
//! The crate is built for the baseline x86-64 target (SSE2), so that the
//! binary runs on any x86-64 machine. [`dispatch`] runs a kernel in a copy
//! compiled for 256-bit vectors when the CPU has them: the triangular
//! solves of `trisolve`, whose contiguous column updates and dot products
//! vectorize. (The element loops of the linear step gained nothing from it:
//! their work is the gathers and scatters of 4 nodes.) Rust does not fuse
//! a·b + c by itself, so the results are the portable copy's.

/// Runs `kernel` compiled with AVX2 and FMA if this CPU has both, else as
/// it stands. `kernel` and what it calls must be `#[inline]` for the
/// feature copy to include them.
#[inline(always)]
pub(crate) fn dispatch<R>(kernel: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { with_avx2_fma(kernel) };
        }
    }
    kernel()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn with_avx2_fma<R>(kernel: impl FnOnce() -> R) -> R {
    kernel()
}
