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
//!
//! A wide block is a line-aligned part of a plain `malloc` or `calloc` block (its address
//! kept just before it), not an aligned allocation: the system allocator zeroes an aligned
//! block by hand, page by page, where `calloc` takes fresh pages as the kernel gives them,
//! zero and untouched until used. Measured on a 2 s run of the main job, the extrema
//! tracker's tables took 1,300 fewer page faults (BENCHMARKS.md, "Turn 2, fifteenth session").

use std::alloc::{GlobalAlloc, Layout, System};

/// Blocks of at least this many bytes are aligned to [`LINE`].
pub const WIDE: usize = 1024;
/// The alignment given to wide blocks (a cache line).
pub const LINE: usize = 64;

/// Bytes a wide block takes beyond its size: the room to move its start to a line boundary
/// and the address of the system block just before it.
const EXTRA: usize = LINE + HEADER;
/// The header: the system block's address, stored just before a wide block.
const HEADER: usize = std::mem::size_of::<usize>();

/// The system allocator with blocks of at least [`WIDE`] bytes aligned to [`LINE`]
/// (`#[global_allocator] static A: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;`).
///
/// A wide block is carved out of a system block 72 bytes larger (a line and the 8-byte
/// header), allocated with the alignment of a plain `malloc` (8): its start is the first
/// line boundary at least 8 bytes in, and the system block's address is stored just before
/// it. So a zeroed wide block comes from `calloc`, which hands out fresh pages from the
/// kernel as they are (zero, and not touched until used), where asking the system allocator
/// for a 64-byte alignment would zero the whole block by hand (the standard library's
/// `System` does, above 16 bytes): the exact per-blow extrema's tables (`solver::extrema`)
/// are large and mostly unused in a period, and were touched in full, page by page, when a
/// run began (BENCHMARKS.md, "Turn 2, fifteenth session").
#[derive(Debug, Clone, Copy, Default)]
pub struct LineAligned;

/// Whether a block of layout `l` is wide (aligned here; else the system's as it is): it
/// depends on `l` alone, so a block is freed and reallocated the way it was allocated.
fn wide(l: Layout) -> bool {
    l.size() >= WIDE && l.align() < LINE
}

/// The system block of a wide block of `size` bytes (`None` when the size overflows).
fn system_layout(size: usize) -> Option<Layout> {
    Layout::from_size_align(size.checked_add(EXTRA)?, HEADER).ok()
}

/// Where the wide block starts in the system block at `raw`: the first line boundary at
/// least [`HEADER`] bytes in (`HEADER <= off < EXTRA`).
fn line_offset(raw: *mut u8) -> usize {
    (raw as usize + HEADER).next_multiple_of(LINE) - raw as usize
}

/// The wide block in the system block at `raw` (null stays null): it starts at
/// [`line_offset`], with `raw` stored just before it.
///
/// # Safety
/// `raw` is null or a system block of at least `EXTRA` bytes more than the wide block's size.
unsafe fn carve(raw: *mut u8) -> *mut u8 {
    if raw.is_null() {
        return raw;
    }
    let off = line_offset(raw);
    // SAFETY: HEADER <= off < HEADER + LINE = EXTRA, inside the block; the header's
    // HEADER bytes lie before the returned start and after `raw`.
    unsafe {
        let p = raw.add(off);
        p.sub(HEADER).cast::<usize>().write_unaligned(raw as usize);
        p
    }
}

/// The system block of the wide block at `p` (from its header).
///
/// # Safety
/// `p` was returned by [`carve`].
unsafe fn system_block(p: *mut u8) -> *mut u8 {
    // SAFETY: `carve` wrote the system block's address just before `p`.
    unsafe { p.sub(HEADER).cast::<usize>().read_unaligned() as *mut u8 }
}

// SAFETY: a block that is not wide goes to `System` with its own layout; a wide block is a
// line-aligned part of a system block `EXTRA` bytes larger (`carve`), with at least `size`
// bytes after its start, freed through the address in its header with the layout it was
// allocated with (`system_layout` of the same size). Whether a block is wide depends on its
// layout alone (`wide`), and a reallocation that changes it moves the block.
unsafe impl GlobalAlloc for LineAligned {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if !wide(l) {
            // SAFETY: a valid layout of non-zero size (the caller's).
            return unsafe { System.alloc(l) };
        }
        let Some(s) = system_layout(l.size()) else {
            return std::ptr::null_mut();
        };
        // SAFETY: `s` has a non-zero size, `l.size() + EXTRA` bytes.
        unsafe { carve(System.alloc(s)) }
    }

    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if !wide(l) {
            // SAFETY: as in `alloc`.
            return unsafe { System.alloc_zeroed(l) };
        }
        let Some(s) = system_layout(l.size()) else {
            return std::ptr::null_mut();
        };
        // SAFETY: as in `alloc`; `calloc` zeroes the whole system block, so the wide block
        // (written only in its header, which lies before it) is zero.
        unsafe { carve(System.alloc_zeroed(s)) }
    }

    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        if !wide(l) {
            // SAFETY: `p` was allocated by `System` with `l`.
            return unsafe { System.dealloc(p, l) };
        }
        // SAFETY: `p` is a wide block of `l.size()` bytes (`alloc` or `realloc` with this
        // layout), so its system block was allocated with `system_layout(l.size())`, which
        // is then valid.
        unsafe {
            let s = system_layout(l.size()).unwrap_unchecked();
            System.dealloc(system_block(p), s);
        }
    }

    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        let Ok(new) = Layout::from_size_align(new_size, l.align()) else {
            return std::ptr::null_mut();
        };
        match (wide(l), wide(new)) {
            // SAFETY: `p` was allocated by `System` with `l`; the new layout is not wide.
            (false, false) => unsafe { System.realloc(p, l, new_size) },
            (true, true) => {
                let Some(s_new) = system_layout(new_size) else {
                    return std::ptr::null_mut();
                };
                // SAFETY: `p` is a wide block of `l.size()` bytes, its system block was
                // allocated with `system_layout(l.size())`. `System.realloc` keeps the
                // system block's first `l.size() + EXTRA` bytes (at most its new size), so
                // the data sits at the old offset in the new block; it is moved to the new
                // block's line boundary (`copy`: the two ranges may overlap), both inside
                // the new block (offsets below EXTRA, lengths at most the new size).
                unsafe {
                    let raw = system_block(p);
                    let old_off = p as usize - raw as usize;
                    let s_old = system_layout(l.size()).unwrap_unchecked();
                    let q_raw = System.realloc(raw, s_old, s_new.size());
                    if q_raw.is_null() {
                        return q_raw;
                    }
                    carve_after_move(q_raw, old_off, l.size().min(new_size))
                }
            }
            // Wide to narrow or back: a new block, the common bytes copied.
            _ => {
                // SAFETY: `new` has the non-zero size `new_size`; the copy stays inside both
                // blocks; `p` was allocated by this allocator with `l`.
                unsafe {
                    let q = self.alloc(new);
                    if !q.is_null() {
                        std::ptr::copy_nonoverlapping(p, q, l.size().min(new_size));
                        self.dealloc(p, l);
                    }
                    q
                }
            }
        }
    }
}

/// The wide block in the system block at `raw` whose first `len` bytes sit `old_off` bytes
/// in (a reallocated system block): the bytes moved to the block's line boundary.
///
/// # Safety
/// `raw` is a system block of at least `len + EXTRA` bytes and `old_off < EXTRA`.
unsafe fn carve_after_move(raw: *mut u8, old_off: usize, len: usize) -> *mut u8 {
    let off = line_offset(raw);
    // SAFETY: both ranges `[old_off, old_off + len)` and `[off, off + len)` lie inside the
    // block (offsets below EXTRA); `copy` allows them to overlap. The header is written
    // after the move, so it does not overwrite data not yet moved.
    unsafe {
        if off != old_off {
            std::ptr::copy(raw.add(old_off), raw.add(off), len);
        }
        carve(raw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wide blocks come back aligned to a line, through allocation, zeroed allocation (a
    /// large zeroed block is zero throughout) and reallocation within wide sizes and across
    /// the threshold both ways (contents kept); small ones keep their own alignment.
    #[test]
    fn wide_blocks_are_line_aligned() {
        let a = LineAligned;
        for (size, align) in [
            (8usize, 8usize),
            (1000, 8),
            (1024, 1),
            (1024, 8),
            (25_192, 8),
            (4096, 32),
            (4096, 128),
            (8 << 20, 8),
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
                std::ptr::write_bytes(p, 0xA5, size);
                a.dealloc(p, l);
                let z = a.alloc_zeroed(l);
                assert_eq!(z as usize % align, 0);
                if size >= WIDE {
                    assert_eq!(z as usize % LINE.max(align), 0, "size {size}");
                }
                assert!(std::slice::from_raw_parts(z, size).iter().all(|&b| b == 0));
                a.dealloc(z, l);
            }
        }
        let pattern = |i: usize| (i % 251) as u8;
        let l = Layout::from_size_align(512, 8).unwrap();
        // SAFETY: the block grows from 512 bytes across the threshold and through wide
        // sizes (each written in full and checked after every move), then shrinks below the
        // threshold; it is freed with its last layout.
        unsafe {
            let mut p = a.alloc(l);
            for i in 0..512 {
                *p.add(i) = pattern(i);
            }
            let mut size = 512;
            for new_size in [40_000usize, 40_008, 1 << 20, 3_000_017, 1100, 5 << 20] {
                let q = a.realloc(p, Layout::from_size_align(size, 8).unwrap(), new_size);
                assert!(!q.is_null());
                assert_eq!(q as usize % LINE, 0, "{size} -> {new_size}");
                let kept = size.min(new_size);
                assert!(
                    (0..kept).all(|i| *q.add(i) == pattern(i)),
                    "{size} -> {new_size}"
                );
                for i in kept..new_size {
                    *q.add(i) = pattern(i);
                }
                (p, size) = (q, new_size);
            }
            let r = a.realloc(p, Layout::from_size_align(size, 8).unwrap(), 600);
            assert!((0..600).all(|i| *r.add(i) == pattern(i)));
            a.dealloc(r, Layout::from_size_align(600, 8).unwrap());
        }
    }
}
