//! Large arrays of the acceleration structures on huge pages where the
//! system offers them. A random ray through a mesh of a million triangles
//! touches nodes and leaves spread over tens of megabytes: with 4 KiB pages
//! nearly every access also misses the TLB, which 2 MiB pages (Linux's
//! transparent huge pages, asked for with `madvise`) cover 512 times
//! better. Nothing else changes: the contents, and so every answer, are
//! the same.

/// Items of a chunk [`collect_on_huge_pages`] computes on one thread (and
/// the fewest it shares between threads).
#[cfg(feature = "parallel")]
const CHUNK: usize = 1 << 14;

/// Bytes of a huge page (Linux's transparent huge pages on x86-64).
const HUGE: usize = 2 << 20;

/// An empty vector with room for `capacity` items, whose whole huge pages
/// the kernel is asked to back with huge pages (Linux), before anything is
/// written there, so that the first touch of each 2 MiB stretch faults in
/// a huge page; elsewhere, or for under 2 MiB, a plain one.
#[must_use]
pub(crate) fn huge_vec<T>(capacity: usize) -> Vec<T> {
    let out: Vec<T> = Vec::with_capacity(capacity);
    #[cfg(target_os = "linux")]
    {
        let bytes = capacity.saturating_mul(std::mem::size_of::<T>());
        let start = out.as_ptr() as usize;
        // the whole huge pages inside the allocation
        let lo = start.div_ceil(HUGE) * HUGE;
        let hi = (start + bytes) / HUGE * HUGE;
        if bytes >= HUGE && hi > lo {
            // SAFETY: madvise only gives the kernel a hint about the pages
            // of [lo, hi), which lie inside the allocation `out` owns; it
            // reads and writes no memory of the process.
            unsafe {
                madvise(lo as *mut std::ffi::c_void, hi - lo, MADV_HUGEPAGE);
            }
        }
    }
    out
}

/// `[f(0), f(1), …, f(n − 1)]` in a [`huge_vec`], computed in chunks on
/// the worker threads (feature `parallel`, more than a chunk of items) or
/// in order.
#[must_use]
pub(crate) fn collect_on_huge_pages<T: Copy + Send>(
    n: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let mut out = huge_vec::<T>(n);
    let spare = &mut out.spare_capacity_mut()[..n];
    #[cfg(feature = "parallel")]
    if n > CHUNK {
        use rayon::prelude::*;
        spare
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                for (j, slot) in chunk.iter_mut().enumerate() {
                    slot.write(f(c * CHUNK + j));
                }
            });
        // SAFETY: the first `n` slots (the capacity is `n`) were each
        // written just above, chunk by chunk.
        unsafe { out.set_len(n) };
        return out;
    }
    for (i, slot) in spare.iter_mut().enumerate() {
        slot.write(f(i));
    }
    // SAFETY: the first `n` slots (the capacity is `n`) were each written
    // just above.
    unsafe { out.set_len(n) };
    out
}

#[cfg(target_os = "linux")]
const MADV_HUGEPAGE: i32 = 14;

#[cfg(target_os = "linux")]
extern "C" {
    /// POSIX/Linux: advice about the use of a range of pages (the C
    /// library's).
    fn madvise(addr: *mut std::ffi::c_void, len: usize, advice: i32) -> i32;
}

#[cfg(test)]
mod tests {
    /// The collection holds every item, in order, small arrays and large.
    #[test]
    fn keeps_the_contents() {
        let f = |i: usize| (i as u32).wrapping_mul(2_654_435_761);
        for n in [0usize, 10, (3 << 20) / 4 + 17] {
            let v: Vec<u32> = (0..n).map(f).collect();
            assert_eq!(super::collect_on_huge_pages(n, f), v);
        }
    }
}
