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

/// Which build of a kernel runs. Every build performs the same floating-point operations in
/// the same order (no fused multiply-add), so they give the same bits; tests compare them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    Portable,
    /// AVX2: the portable code compiled for 256-bit vectors.
    Avx2,
    /// AVX-512 (F + VL): compress-stores for the branch-free compactions.
    Avx512,
}

impl Kernel {
    /// The fastest build this CPU runs.
    pub fn best() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Kernel::Avx512;
            }
        }
        if avx2_available() {
            Kernel::Avx2
        } else {
            Kernel::Portable
        }
    }

    /// Every build this CPU runs, the portable one first.
    pub fn available() -> Vec<Kernel> {
        let best = Kernel::best();
        [Kernel::Portable, Kernel::Avx2, Kernel::Avx512]
            .into_iter()
            .filter(|k| match k {
                Kernel::Portable => true,
                Kernel::Avx2 => avx2_available(),
                Kernel::Avx512 => best == Kernel::Avx512,
            })
            .collect()
    }
}
