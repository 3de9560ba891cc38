//! Run-time CPU feature checks for the kernels that have an AVX2 build.

/// Whether this CPU runs AVX2 code (kernels compiled with `#[target_feature(enable = "avx2")]`
/// are only called when it does; their arithmetic is the same as the portable build's).
pub fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
