//! Keeping freed memory in the process: glibc's allocator policy for iep's front ends.

/// Tells glibc's allocator to keep freed memory (trim and mmap thresholds of 1 GiB), so that
/// each call reuses the previous one's buffers instead of returning them to the operating
/// system and faulting them back in page by page.
///
/// Two places paid for those faults, measured on this project's 2-core VM (docs/BENCHMARKS.md):
/// libtorch's activation buffers, up to tens of MB for a 6,890-vertex forward of the `cpu`
/// network (`cargo bench -p iep-infer --bench transfer`: 39.9 → 27.8 ms, 1.44×); and the
/// regional geodesics' fresh distance matrices (four of 360 kB a call), which with glibc's
/// defaults cost about 230 page faults a call, several microseconds each under this VM's
/// hypervisor. The setting is process-wide, so no library call makes it on its own: the
/// binaries (`iep`, the viewer) call this once at start, and the Python binding offers it as
/// `iep_geom.keep_freed_memory()` (the trainer does not call it: its teacher and stage-3
/// iterations measured the same either way). It does nothing where the C library is not glibc.
///
/// ```
/// iep_geom::keep_freed_memory();
/// ```
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const ONE_GIB: libc::c_int = 1 << 30;
        // SAFETY: mallopt only sets two of glibc's allocator parameters, and any value is
        // valid for these two; memory already handed out keeps working under either policy.
        unsafe {
            libc::mallopt(libc::M_TRIM_THRESHOLD, ONE_GIB);
            libc::mallopt(libc::M_MMAP_THRESHOLD, ONE_GIB);
        }
    }
}
