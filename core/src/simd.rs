//! Which SIMD code the batched kernels take (`forces/fused/lanes.rs`, the
//! orientation update of [`crate::integrate::omelyan_quaternion`]), decided
//! once at run time. Each kernel is one plain loop over independent lanes,
//! compiled three times (AVX-512, AVX2, the baseline's SSE2): every width
//! performs the same IEEE operations in the same order (no fused
//! multiply–add is enabled), so the results do not depend on it.

/// 2: AVX-512 F; 1: AVX2; 0: the baseline.
pub(crate) fn width() -> u8 {
    use std::sync::OnceLock;
    static W: OnceLock<u8> = OnceLock::new();
    *W.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx512f") {
                return 2;
            }
            if is_x86_feature_detected!("avx2") {
                return 1;
            }
        }
        0
    })
}

/// Asks the CPU to bring element `i` of `s` into its caches ahead of its
/// use: a hint, which reads nothing, checks no bound and cannot fault (a
/// no-op off x86_64).
#[inline(always)]
pub(crate) fn prefetch<T>(s: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and does not fault, at any address.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(s.as_ptr().wrapping_add(i).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (s, i);
}

/// `simd_versions! { fn name, versions(args) = body; }` defines
/// `name(args)`, which runs the plain function `body(args)` compiled for
/// the widest width the CPU has (AVX-512, AVX2, the baseline), and, for the
/// tests that check each width against the scalar bits,
/// `versions::all()`: every version this CPU can run, the baseline first.
macro_rules! simd_versions {
    ($(#[$meta:meta])* $vis:vis fn $name:ident, $versions:ident ($($arg:ident : $ty:ty),* $(,)?) = $body:ident;) => {
        mod $versions {
            #[allow(unused_imports)]
            use super::*;

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[allow(clippy::too_many_arguments)]
            pub(super) unsafe fn avx512($($arg: $ty),*) {
                $body($($arg),*)
            }

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            pub(super) unsafe fn avx2($($arg: $ty),*) {
                $body($($arg),*)
            }

            // Not every kernel's tests run each width through it.
            #[cfg(test)]
            #[allow(clippy::type_complexity, dead_code)]
            pub(super) fn all() -> Vec<fn($($ty),*)> {
                #[allow(unused_mut)]
                let mut v: Vec<fn($($ty),*)> = vec![$body];
                #[cfg(target_arch = "x86_64")]
                {
                    if is_x86_feature_detected!("avx2") {
                        // SAFETY: the feature is present.
                        v.push(|$($arg),*| unsafe { avx2($($arg),*) });
                    }
                    if is_x86_feature_detected!("avx512f") {
                        // SAFETY: the feature is present.
                        v.push(|$($arg),*| unsafe { avx512($($arg),*) });
                    }
                }
                v
            }
        }

        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) {
            match $crate::simd::width() {
                // SAFETY: the CPU has the feature (checked at run time).
                #[cfg(target_arch = "x86_64")]
                2 => unsafe { $versions::avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                1 => unsafe { $versions::avx2($($arg),*) },
                _ => $body($($arg),*),
            }
        }
    };
}
pub(crate) use simd_versions;
