//! glibc malloc settings that stop the update from page-faulting its activations every mini-batch.
//!
//! A 6144-row mini-batch allocates ~15 buffers of 3-13 MB per gradient step. glibc serves blocks that
//! large with `mmap` and unmaps them on free, so every step faults ~100 MB of fresh pages back in
//! (`perf`: ~8 % in `exc_page_fault`/`clear_page`). Raising the mmap threshold to its maximum (32 MB)
//! and the trim threshold keeps freed blocks in the heap for reuse. Process-wide, so a library does
//! not do it behind the caller's back: binaries call [`retain_freed_memory`] once at start-up.

/// Applies the settings; `false` where the allocator is not glibc's (nothing changed).
pub fn retain_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: `mallopt` only sets allocator tunables and is thread-safe in glibc.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30) == 1
                && libc::mallopt(libc::M_TOP_PAD, 64 << 20) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}
