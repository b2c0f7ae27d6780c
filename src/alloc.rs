//! A global allocator that aligns every block of at least [`WIDE`] bytes to a cache line
//! (64 bytes), for the binaries (`main.rs`, the benches) to install; the library installs none.
//!
//! The engine's hot vectors (the modal state, the maps, the jump tables, the stress rows) are
//! read with 256-bit loads. `malloc` aligns to 16 bytes, so where a vector starts in its cache
//! line depended on the allocations made before it: measured on the main job
//! (`scenarios/paper-l1-128m.toml`), the state `u` started 48 bytes into a line with the extrema
//! tracker and 32 bytes without it, every other 32-byte load of `u` then straddled two lines,
//! and the samples' probe dots took ~3.5 % of the run more or less from one build or option to
//! the next (BENCHMARKS.md, "Turn 2, eighth session"). Aligned, a vector's 32-byte loads never
//! straddle a line, whatever was allocated before it.

use std::alloc::{GlobalAlloc, Layout, System};

/// Blocks of at least this many bytes are aligned to [`LINE`].
pub const WIDE: usize = 1024;
/// The alignment given to wide blocks (a cache line).
pub const LINE: usize = 64;

/// The system allocator with blocks of at least [`WIDE`] bytes aligned to [`LINE`]
/// (`#[global_allocator] static A: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;`).
#[derive(Debug, Clone, Copy, Default)]
pub struct LineAligned;

/// The layout a block of layout `l` is allocated with: the same one the block is freed and
/// reallocated with, since it depends on `l` alone.
fn widened(l: Layout) -> Layout {
    if l.size() >= WIDE && l.align() < LINE {
        // A valid layout: LINE is a power of two and the size was valid for a smaller alignment
        // (at most isize::MAX rounded up to l.align(); rounding it up to LINE stays far below
        // the limit for the sizes the system allocator can serve, and `from_size_align`
        // checks it).
        Layout::from_size_align(l.size(), LINE).unwrap_or(l)
    } else {
        l
    }
}

// SAFETY: every call forwards to `System` with the widened layout, which is a valid layout of
// the same size and an alignment at least the requested one; a block is always freed and
// reallocated with the layout it was allocated with (`widened` of the same `Layout`).
unsafe impl GlobalAlloc for LineAligned {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // SAFETY: `widened(l)` has l's (non-zero) size.
        unsafe { System.alloc(widened(l)) }
    }

    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        // SAFETY: as in `alloc`.
        unsafe { System.alloc_zeroed(widened(l)) }
    }

    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: `p` was allocated by this allocator with `widened(l)`.
        unsafe { System.dealloc(p, widened(l)) }
    }

    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        let (old, new) = (widened(l), Layout::from_size_align(new_size, l.align()));
        let Ok(new) = new.map(widened) else {
            return std::ptr::null_mut();
        };
        if old.align() == new.align() {
            // SAFETY: `p` was allocated with `old`; `System.realloc` keeps its alignment.
            return unsafe { System.realloc(p, old, new_size) };
        }
        // The alignment changes with the size: a new block, the common bytes copied.
        // SAFETY: `new` has the non-zero size `new_size`; the copy stays inside both blocks;
        // `p` was allocated with `old`.
        unsafe {
            let q = System.alloc(new);
            if !q.is_null() {
                std::ptr::copy_nonoverlapping(p, q, l.size().min(new_size));
                System.dealloc(p, old);
            }
            q
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wide blocks come back aligned to a line, through allocation, zeroed allocation and
    /// growth across the threshold (contents kept); small ones keep their own alignment.
    #[test]
    fn wide_blocks_are_line_aligned() {
        let a = LineAligned;
        for (size, align) in [
            (8usize, 8usize),
            (1000, 8),
            (1024, 8),
            (25_192, 8),
            (4096, 128),
        ] {
            let l = Layout::from_size_align(size, align).unwrap();
            // SAFETY: non-zero sizes; each block is freed with its layout.
            unsafe {
                let p = a.alloc(l);
                assert!(!p.is_null());
                assert_eq!(p as usize % align, 0);
                if size >= WIDE {
                    assert_eq!(p as usize % LINE.max(align), 0, "size {size}");
                }
                a.dealloc(p, l);
                let z = a.alloc_zeroed(l);
                assert!(std::slice::from_raw_parts(z, size).iter().all(|&b| b == 0));
                a.dealloc(z, l);
            }
        }
        let l = Layout::from_size_align(512, 8).unwrap();
        // SAFETY: the block grows from 512 to 40 000 bytes (its first 512 written and kept),
        // then shrinks to 600; it is freed with its last layout.
        unsafe {
            let p = a.alloc(l);
            for i in 0..512 {
                *p.add(i) = (i % 251) as u8;
            }
            let q = a.realloc(p, l, 40_000);
            assert_eq!(q as usize % LINE, 0);
            assert!((0..512).all(|i| *q.add(i) == (i % 251) as u8));
            let big = Layout::from_size_align(40_000, 8).unwrap();
            let r = a.realloc(q, big, 600);
            assert!((0..512).all(|i| *r.add(i) == (i % 251) as u8));
            a.dealloc(r, Layout::from_size_align(600, 8).unwrap());
        }
    }
}
