//! A per-thread cache of small blocks in front of a global allocator.
//!
//! The threaded wasm build of reachguard runs rayon's pool on web workers that share one
//! memory. The standard library's wasm allocator (dlmalloc) guards that memory with one spin
//! lock, since a browser's main thread may not block: with two threads allocating the
//! verifier's and the synthesis's many small temporaries at once, the two spent about 8 ms of
//! a 44 ms quadrotor `solve` spinning on it (Node's profiler: `__rdl_alloc` and `__rdl_dealloc`
//! at 0.7 ms per `solve` on one thread, 8.4 ms on two).
//!
//! [`ThreadCache`] keeps, per thread, up to [`DEPTH`] freed blocks of each power-of-two size
//! class from 16 bytes to [`LARGEST_CACHED`] and serves allocations of that class from them
//! without a lock; everything else, and a class whose list is empty or full, goes to the inner
//! allocator. All threads share the one heap, so a block may be freed by a thread other than
//! the one that allocated it: it joins the freeing thread's list. Every block of a class is
//! allocated from the inner allocator with the class's size and [`ALIGN`], so it can go back to
//! it, or serve any layout of that class, whichever thread holds it.
//!
//! The cache is off (every call goes to the inner allocator, class layouts included) until
//! [`ThreadCache::enable`]: a wasm thread allocates its own thread-local storage through the
//! global allocator when it starts (wasm-bindgen's start-up of a worker), and the cache's lists
//! live in that storage. Enable it once every thread that will allocate has started.

use std::alloc::{GlobalAlloc, Layout};
use std::cell::UnsafeCell;
use std::ptr;
use std::sync::atomic::{AtomicBool, Ordering};

/// The largest size (bytes) served from the caches.
pub const LARGEST_CACHED: usize = 4096;
/// The alignment of every cached block; a layout asking for more goes to the inner allocator.
pub const ALIGN: usize = 16;
/// The most free blocks a thread keeps per size class (at most 260 KB a thread in all).
pub const DEPTH: u32 = 32;

const SMALLEST_SHIFT: u32 = 4;
const CLASSES: usize = (LARGEST_CACHED.trailing_zeros() - SMALLEST_SHIFT + 1) as usize;

/// One thread's free lists: the first word of each free block points to the next one.
struct Lists {
    heads: [*mut u8; CLASSES],
    counts: [u32; CLASSES],
}

thread_local! {
    // A constant initialiser and no destructor: the storage is the thread's own static memory,
    // so reaching it never allocates (which an allocator could not survive).
    static LISTS: UnsafeCell<Lists> =
        const { UnsafeCell::new(Lists { heads: [ptr::null_mut(); CLASSES], counts: [0; CLASSES] }) };
}

/// The size class of `layout`, if cached: `size` rounded up to a power of two from 16 bytes.
fn class_of(layout: Layout) -> Option<usize> {
    if layout.size() > LARGEST_CACHED || layout.align() > ALIGN {
        return None;
    }
    let shift = layout.size().max(1).next_power_of_two().trailing_zeros().max(SMALLEST_SHIFT);
    Some((shift - SMALLEST_SHIFT) as usize)
}

/// The layout every block of `class` has in the inner allocator.
fn class_layout(class: usize) -> Layout {
    // 16 << class is at most LARGEST_CACHED and ALIGN is a power of two: always valid.
    Layout::from_size_align(16 << class, ALIGN).unwrap_or(Layout::new::<u8>())
}

/// `inner` with a per-thread cache of small blocks (see the crate's documentation).
#[derive(Debug, Default)]
pub struct ThreadCache<A> {
    inner: A,
    enabled: AtomicBool,
}

impl<A> ThreadCache<A> {
    /// The cache in front of `inner`, off until [`ThreadCache::enable`].
    pub const fn new(inner: A) -> Self {
        Self { inner, enabled: AtomicBool::new(false) }
    }

    /// Turns the cache on, for good: every thread that allocates from then on must have its
    /// thread-local storage (see the crate's documentation).
    pub fn enable(&self) {
        self.enabled.store(true, Ordering::Release);
    }

    fn on(&self) -> bool {
        self.enabled.load(Ordering::Acquire)
    }
}

impl<A: GlobalAlloc> ThreadCache<A> {
    /// A free block of `class` from this thread's list, or null.
    fn pop(class: usize) -> *mut u8 {
        LISTS.with(|lists| {
            // SAFETY: the lists are this thread's alone and no reference to them outlives this
            // call; a non-null head is a free block of this class whose first word (the block
            // is at least 16 bytes, aligned to 16) holds the next head.
            unsafe {
                let lists = &mut *lists.get();
                let head = lists.heads[class];
                if !head.is_null() {
                    lists.heads[class] = head.cast::<*mut u8>().read();
                    lists.counts[class] -= 1;
                }
                head
            }
        })
    }

    /// Keeps `block` of `class` on this thread's list; false if the list is full.
    fn push(class: usize, block: *mut u8) -> bool {
        LISTS.with(|lists| {
            // SAFETY: as in `pop`; `block` is a block of this class no one else uses any more,
            // so its first word may hold the list's link.
            unsafe {
                let lists = &mut *lists.get();
                if lists.counts[class] >= DEPTH {
                    return false;
                }
                block.cast::<*mut u8>().write(lists.heads[class]);
                lists.heads[class] = block;
                lists.counts[class] += 1;
                true
            }
        })
    }
}

// SAFETY: every block handed out is either the inner allocator's for the same layout, or a
// block of the layout's class (at least `layout.size()` bytes, aligned to `ALIGN` >=
// `layout.align()`) that no one else holds: it was freed into this thread's list, and blocks
// leave a list only once.
unsafe impl<A: GlobalAlloc> GlobalAlloc for ThreadCache<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        match class_of(layout) {
            Some(class) => {
                let block = if self.on() { Self::pop(class) } else { ptr::null_mut() };
                if !block.is_null() {
                    return block;
                }
                // SAFETY: a class layout has a non-zero size.
                unsafe { self.inner.alloc(class_layout(class)) }
            }
            // SAFETY: the caller's layout, as the caller promises, has a non-zero size.
            None => unsafe { self.inner.alloc(layout) },
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        match class_of(layout) {
            Some(class) => {
                let block = if self.on() { Self::pop(class) } else { ptr::null_mut() };
                if block.is_null() {
                    // SAFETY: a class layout has a non-zero size.
                    return unsafe { self.inner.alloc_zeroed(class_layout(class)) };
                }
                // SAFETY: the block has at least `layout.size()` writable bytes.
                unsafe { block.write_bytes(0, layout.size()) };
                block
            }
            // SAFETY: as in `alloc`.
            None => unsafe { self.inner.alloc_zeroed(layout) },
        }
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        match class_of(layout) {
            Some(class) => {
                if !(self.on() && Self::push(class, block)) {
                    // SAFETY: blocks of a class come from the inner allocator with its layout.
                    unsafe { self.inner.dealloc(block, class_layout(class)) }
                }
            }
            // SAFETY: a block of this layout outside the classes is the inner allocator's own.
            None => unsafe { self.inner.dealloc(block, layout) },
        }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller promises a valid layout for `new_size` with the same alignment.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        match (class_of(layout), class_of(new_layout)) {
            (Some(old), Some(new)) if old == new => block,
            // SAFETY: neither size is cached: the block is the inner allocator's own.
            (None, None) => unsafe { self.inner.realloc(block, layout, new_size) },
            _ => {
                // SAFETY: `new_layout` has a non-zero size (the caller's promise); the old
                // block has `layout.size()` readable bytes, the new one `new_size` writable.
                unsafe {
                    let moved = self.alloc(new_layout);
                    if !moved.is_null() {
                        ptr::copy_nonoverlapping(block, moved, layout.size().min(new_size));
                        self.dealloc(block, layout);
                    }
                    moved
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
