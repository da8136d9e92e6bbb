//! Keeping libtorch's freed activation buffers in the process.

/// Tells glibc's allocator to keep freed memory (trim and mmap thresholds of 1 GiB), so that
/// each forward reuses the previous one's activation buffers instead of returning them to the
/// operating system and faulting them back in page by page.
///
/// A 6,890-vertex forward of the `cpu` network allocates feature maps of up to tens of MB;
/// with glibc's defaults a large part of its time went to page faults. Measured in one run
/// with `cargo bench -p iep-infer --bench transfer` (docs/BENCHMARKS.md): 1.44× faster
/// forwards for today's `cpu` network (39.9 → 27.8 ms). The setting is process-wide, so
/// the library never makes it on its own: binaries (`iep`, the viewer) call this once at
/// start. It does nothing where the C library is not glibc.
///
/// ```
/// iep_infer::keep_freed_memory();
/// ```
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const ONE_GIB: libc::c_int = 1 << 30;
        // SAFETY: mallopt only sets two of glibc's allocator parameters; it is called
        // before any of the memory it governs is in use by our threads, and any value is
        // valid for these two.
        unsafe {
            libc::mallopt(libc::M_TRIM_THRESHOLD, ONE_GIB);
            libc::mallopt(libc::M_MMAP_THRESHOLD, ONE_GIB);
        }
    }
}
