fn main() -> std::process::ExitCode {
    keep_freed_memory();
    granpack::cli::run()
}

/// Asks glibc's allocator to serve every block from its heap and to keep freed memory, instead
/// of mapping each large array afresh and unmapping it when freed. An analysis of 10⁶ spheres
/// allocates and frees hundreds of MB of arrays one stage after another; fresh mappings arrive
/// as zeroed pages, one page fault per 4 KB: 0.2 s of system time of a 1.8 s run here, a third
/// of which this removes (the price: freed memory stays with the process until it exits, so
/// the peak RSS reads ~10 % higher).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        const M_TRIM_THRESHOLD: i32 = -1;
        const M_MMAP_MAX: i32 = -4;
        // SAFETY: mallopt only changes allocator parameters; it is called before any thread
        // exists, and a refused parameter (return 0) just leaves glibc's default.
        unsafe {
            mallopt(M_MMAP_MAX, 0);
            mallopt(M_TRIM_THRESHOLD, i32::MAX);
        }
    }
}
