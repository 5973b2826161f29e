//! Which SIMD code the batched kernels take ([`crate::fused_lanes`], the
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
