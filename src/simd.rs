//! The one place that decides which build of a kernel runs (portable, AVX2, AVX-512): every
//! kernel with a `#[target_feature]` build asks [`Kernel::best`] here (and a kernel given a
//! build asks [`Kernel::uses_avx2`]), so detection, the order of preference and the override
//! are the same for all of them.
//!
//! `GRANPACK_SIMD=portable|avx2|avx512` caps the choice (for A/B measurements and for checking
//! that every build gives the same bits); it is read once per process.

use std::sync::OnceLock;

/// Which build of a kernel runs. Every build performs the same floating-point operations in
/// the same order (no fused multiply-add), so they give the same bits; tests compare them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kernel {
    Portable,
    /// AVX2: the portable code compiled for 256-bit vectors.
    Avx2,
    /// AVX-512 (F + VL): compress-stores for the branch-free compactions.
    Avx512,
}

/// What this CPU runs, without the override.
fn detected() -> Kernel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            return Kernel::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Kernel::Avx2;
        }
    }
    Kernel::Portable
}

impl Kernel {
    /// The fastest build this CPU runs, capped by `GRANPACK_SIMD`.
    pub fn best() -> Kernel {
        static BEST: OnceLock<Kernel> = OnceLock::new();
        *BEST.get_or_init(|| {
            let cap = match std::env::var("GRANPACK_SIMD").as_deref() {
                Ok("portable") => Kernel::Portable,
                Ok("avx2") => Kernel::Avx2,
                _ => Kernel::Avx512,
            };
            detected().min(cap)
        })
    }

    /// Every build this CPU runs (within the cap), the portable one first.
    pub fn available() -> Vec<Kernel> {
        let best = Kernel::best();
        [Kernel::Portable, Kernel::Avx2, Kernel::Avx512]
            .into_iter()
            .filter(|&k| k <= best)
            .collect()
    }
}

impl Kernel {
    /// Whether this build runs the AVX2 code. Kernels compiled with
    /// `#[target_feature(enable = "avx2")]` are called only when this is true: for the AVX2
    /// and AVX-512 builds (an AVX-512 kernel without a form of its own runs its AVX2 form),
    /// and only where the CPU, within the cap, runs AVX2. Their arithmetic is the portable
    /// build's.
    pub fn uses_avx2(self) -> bool {
        self >= Kernel::Avx2 && Kernel::best() >= Kernel::Avx2
    }
}
