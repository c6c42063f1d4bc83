//! A global allocator that asks the kernel for transparent huge pages for the large buffers.
//!
//! A world of 50,000 elements holds ≈ 36 MB of arrays (bodies, loads, pairs and their loads,
//! the lists and their spares), read in cell order but with partners a few cells away: with
//! 4 KiB pages that is ≈ 9,000 pages, past the processor's second-level TLB. Where the kernel
//! gives transparent huge pages only on request (`/sys/kernel/mm/transparent_hugepage/enabled`
//! = `madvise`, this machine's setting and a common default), a buffer of [`FROM`] bytes or
//! more is placed on a 2 MiB boundary and advised `MADV_HUGEPAGE` before it is touched. Bench
//! B at one thread ran ≈ 5 % faster with glibc's own switch for it
//! (`GLIBC_TUNABLES=glibc.malloc.hugetlb=1`, which advised ≈ 10 MB of the arrays;
//! docs/performance.md, "Huge pages for the large arrays").
//!
//! The advice is a hint: where the kernel has no huge pages to give, or none are configured,
//! nothing changes but the alignment. Smaller allocations go to the system allocator as they
//! are. No bit of a result depends on where memory lies.
//!
//! The `scmflow` binary installs it (`src/main.rs`); a program linking the library chooses its
//! own allocator.

use std::alloc::{GlobalAlloc, Layout, System};

/// A huge page of the x86-64 and AArch64 kernels' transparent huge pages.
pub const HUGE_PAGE: usize = 2 << 20;

/// Allocations of at least this many bytes are aligned to [`HUGE_PAGE`] and advised.
pub const FROM: usize = HUGE_PAGE;

/// The system allocator, with large blocks on huge pages where the kernel gives them.
pub struct HugePages;

/// The layout a block of `layout` is allocated with.
fn placed(layout: Layout) -> Layout {
    if layout.size() >= FROM {
        // Fails only for a size within 2 MiB of isize::MAX, which no allocation reaches; the
        // layout is then left as it is (alloc and dealloc both come here, so they agree).
        Layout::from_size_align(layout.size(), layout.align().max(HUGE_PAGE)).unwrap_or(layout)
    } else {
        layout
    }
}

/// Advise the block at `p` of `size` bytes (on a huge-page boundary) for huge pages.
#[inline]
fn advise(p: *mut u8, size: usize) {
    #[cfg(target_os = "linux")]
    // SAFETY: `p..p + size` is a block just allocated to us; the advice changes how it is
    // paged, not its contents. Its result is ignored: a kernel without transparent huge
    // pages refuses it, and the block is then paged as before.
    unsafe {
        libc::madvise(p.cast(), size, libc::MADV_HUGEPAGE);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, size);
}

// SAFETY: every block is allocated and freed by `System` with the same layout (`placed` is a
// function of the caller's layout alone), and large blocks are only advised.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let l = placed(layout);
        let p = System.alloc(l);
        if !p.is_null() && l.align() >= HUGE_PAGE {
            advise(p, l.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let l = placed(layout);
        if l.align() < HUGE_PAGE {
            return System.alloc_zeroed(l);
        }
        // Advised before the zeroes touch it, so that its pages come in huge.
        let p = System.alloc(l);
        if !p.is_null() {
            advise(p, l.size());
            std::ptr::write_bytes(p, 0, l.size());
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        System.dealloc(p, placed(layout))
    }

    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let new_layout = Layout::from_size_align_unchecked(new_size, layout.align());
        if placed(layout) == layout && placed(new_layout) == new_layout {
            return System.realloc(p, layout, new_size);
        }
        let q = self.alloc(new_layout);
        if !q.is_null() {
            std::ptr::copy_nonoverlapping(p, q, layout.size().min(new_size));
            self.dealloc(p, layout);
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_blocks_sit_on_huge_page_boundaries_and_keep_their_contents() {
        let a = HugePages;
        let on_boundary = |p: *mut u8, size: usize| size < FROM || p as usize % HUGE_PAGE == 0;
        for (size, align) in [(16, 8), (FROM - 1, 8), (FROM, 8), (3 * FROM + 5, 64)] {
            let l = Layout::from_size_align(size, align).unwrap();
            let marks = [0, size / 2, size - 1];
            // SAFETY: non-zero layouts; each block is written within its size and freed (or
            // reallocated) with the layout it has.
            unsafe {
                let p = a.alloc(l);
                assert!(!p.is_null() && p as usize % align == 0, "{size}");
                assert!(on_boundary(p, size), "{size}");
                for k in marks {
                    *p.add(k) = (k % 251) as u8 + 1;
                }
                // Grown (across the threshold from below), then shrunk (across it from above).
                let grown = size + FROM;
                let q = a.realloc(p, l, grown);
                assert!(!q.is_null() && on_boundary(q, grown), "{size} -> {grown}");
                let shrunk = size / 2 + 1;
                let r = a.realloc(q, Layout::from_size_align(grown, align).unwrap(), shrunk);
                assert!(
                    !r.is_null() && on_boundary(r, shrunk),
                    "{grown} -> {shrunk}"
                );
                for k in marks.into_iter().filter(|&k| k < shrunk) {
                    assert_eq!(*r.add(k), (k % 251) as u8 + 1, "{size}: byte {k}");
                }
                a.dealloc(r, Layout::from_size_align(shrunk, align).unwrap());
                let z = a.alloc_zeroed(l);
                assert!(!z.is_null() && on_boundary(z, size), "{size}");
                assert!(marks.iter().all(|&k| *z.add(k) == 0), "{size}");
                a.dealloc(z, l);
            }
        }
    }
}
