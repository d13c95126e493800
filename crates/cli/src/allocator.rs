//! The C allocator's settings for a slicing run: glibc's `malloc` hands
//! the top of its heap back to the system whenever more than 128 KB of it
//! is free, so a run that builds and drops a layer's contour, rulings and
//! indices some hundred times faults the same pages in again each time
//! (some 7700 page faults and 4% of the time for `revolved_3surf_b128.igs`
//! planned by the exact error at 0.01 mm). The heap is kept instead, up to
//! [`KEEP_FREE`]; elsewhere nothing changes.

/// Free memory (bytes) the heap keeps at its top before it gives any back.
pub const KEEP_FREE: i32 = 64 << 20;
/// Extra memory (bytes) the heap takes each time it grows.
pub const GROW_BY: i32 = 4 << 20;
/// Allocations of this size (bytes) and more are mapped on their own (the
/// largest sections and meshes), the rest taken from the heap.
pub const MAP_FROM: i32 = 32 << 20;

/// Applies [`KEEP_FREE`], [`GROW_BY`] and [`MAP_FROM`] (glibc on Linux;
/// nothing elsewhere).
pub fn keep_the_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // glibc's `mallopt` parameters (malloc.h).
        const M_TRIM_THRESHOLD: i32 = -1;
        const M_TOP_PAD: i32 = -2;
        const M_MMAP_THRESHOLD: i32 = -3;
        unsafe extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        for (param, value) in [
            (M_MMAP_THRESHOLD, MAP_FROM),
            (M_TRIM_THRESHOLD, KEEP_FREE),
            (M_TOP_PAD, GROW_BY),
        ] {
            // SAFETY: `mallopt` only sets the allocator's parameters; it is
            // called before any thread is started. (A refused value, which
            // it reports by returning 0, leaves the default in place.)
            unsafe {
                mallopt(param, value);
            }
        }
    }
}
