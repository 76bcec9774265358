//! Large arrays of the acceleration structures on huge pages where the
//! system offers them. A random ray through a mesh of a million triangles
//! touches nodes and leaves spread over tens of megabytes: with 4 KiB pages
//! nearly every access also misses the TLB, which 2 MiB pages (Linux's
//! transparent huge pages, asked for with `madvise`) cover 512 times
//! better. Nothing else changes: the contents, and so every answer, are
//! the same.

/// `items` moved into an allocation the kernel is asked to back with huge
/// pages (Linux, before it is written, so that the first touch of each
/// 2 MiB stretch faults in a huge page); elsewhere, or for an array under
/// 2 MiB, `items` itself.
#[must_use]
pub(crate) fn on_huge_pages<T: Copy>(items: Vec<T>) -> Vec<T> {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = std::mem::size_of_val(items.as_slice());
        if bytes < HUGE {
            return items;
        }
        let mut out: Vec<T> = Vec::with_capacity(items.len());
        let start = out.as_ptr() as usize;
        // the whole huge pages inside the allocation
        let lo = start.div_ceil(HUGE) * HUGE;
        let hi = (start + bytes) / HUGE * HUGE;
        if hi > lo {
            // SAFETY: madvise only gives the kernel a hint about the pages
            // of [lo, hi), which lie inside the allocation `out` owns; it
            // reads and writes no memory of the process.
            unsafe {
                madvise(lo as *mut std::ffi::c_void, hi - lo, MADV_HUGEPAGE);
            }
        }
        out.extend_from_slice(&items);
        out
    }
    #[cfg(not(target_os = "linux"))]
    items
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
    use super::on_huge_pages;

    /// The move keeps every item, in order, small arrays and large.
    #[test]
    fn keeps_the_contents() {
        for n in [0usize, 10, (3 << 20) / 4 + 17] {
            let v: Vec<u32> = (0..n as u32)
                .map(|i| i.wrapping_mul(2_654_435_761))
                .collect();
            assert_eq!(on_huge_pages(v.clone()), v);
        }
    }
}
