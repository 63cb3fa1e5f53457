//! Whether this CPU has the 256-bit vector instructions (AVX2) that the
//! hottest loops are also compiled for: those loops (the 2-D Hessian's
//! assembly, the banded factorizations) have a second copy built with
//! `#[target_feature(enable = "avx2")]`, taken when [`avx2`] says so, and
//! the portable copy otherwise, so that one binary runs on any x86-64 CPU.
//!
//! The two copies compute the same bits: Rust never fuses a multiply and an
//! add into one rounding, nor reorders a floating-point sum, so a wider
//! vector does each element's operations exactly as the narrow one does
//! (tested where they are used).

/// Whether the AVX2 copies may run here: the CPU reports AVX2 (the check is
/// cached by the standard library; a load per call). Always false off
/// x86-64, and where `PELLICLE_PORTABLE` is set in the environment at the
/// first call (to measure or test the portable copies).
pub fn avx2() -> bool {
    use std::sync::OnceLock;
    static WIDE: OnceLock<bool> = OnceLock::new();
    *WIDE.get_or_init(|| detected() && std::env::var_os("PELLICLE_PORTABLE").is_none())
}

#[cfg(target_arch = "x86_64")]
fn detected() -> bool {
    std::is_x86_feature_detected!("avx2")
}

#[cfg(not(target_arch = "x86_64"))]
fn detected() -> bool {
    false
}

/// Calls the `#[inline(always)]` function `here` with the arguments given,
/// through a copy compiled for AVX2 where [`avx2`] says so (`here` is
/// inlined into it and built with the wider instructions), else directly:
/// `on_avx2!(here, (a: &[f64], b: usize) -> bool)` in the body of a
/// function with `a` and `b` in scope (`here` a path without `Self`; a
/// method by its type's path, its receiver the first argument); with one
/// type parameter of the caller's, `on_avx2!(<D: Bound> Type::<D>::here,
/// (this: &Type<D>, …) -> R)`.
macro_rules! on_avx2 {
    ($(<$g:ident: $bound:path>)? $here:path, ($($arg:ident: $ty:ty),*) -> $ret:ty) => {{
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn wide$(<$g: $bound>)?($($arg: $ty),*) -> $ret {
            $here($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        if $crate::numerics::wide::avx2() {
            // SAFETY: the CPU has AVX2 (`wide::avx2`).
            return unsafe { wide($($arg),*) };
        }
        $here($($arg),*)
    }};
}
pub(crate) use on_avx2;
