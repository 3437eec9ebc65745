use super::*;
use std::alloc::System;
use std::sync::mpsc;

static CACHE: ThreadCache<System> = ThreadCache::new(System);
static OFF: ThreadCache<System> = ThreadCache::new(System);

/// The cache, on (tests run in any order; each turns it on first).
fn cache() -> &'static ThreadCache<System> {
    CACHE.enable();
    &CACHE
}

fn layout(size: usize, align: usize) -> Layout {
    Layout::from_size_align(size, align).unwrap_or(Layout::new::<u8>())
}

fn cached_count(class: usize) -> u32 {
    LISTS.with(|lists| {
        // SAFETY: read on this thread only, with no other reference alive.
        unsafe { (*lists.get()).counts[class] }
    })
}

#[test]
fn sizes_round_up_to_power_of_two_classes_from_16_bytes() {
    assert_eq!(class_of(layout(0, 1)), Some(0));
    assert_eq!(class_of(layout(1, 1)), Some(0));
    assert_eq!(class_of(layout(16, 16)), Some(0));
    assert_eq!(class_of(layout(17, 8)), Some(1));
    assert_eq!(class_of(layout(800, 8)), Some(6));
    assert_eq!(class_of(layout(LARGEST_CACHED, 8)), Some(CLASSES - 1));
    assert_eq!(class_of(layout(LARGEST_CACHED + 1, 8)), None);
    assert_eq!(class_of(layout(64, 32)), None, "alignments above ALIGN are not cached");
    for class in 0..CLASSES {
        assert_eq!(class_of(class_layout(class)), Some(class));
    }
}

#[test]
fn a_freed_block_serves_the_next_allocation_of_its_class_on_the_thread() {
    // SAFETY: each block is used within its layout and freed once with it.
    unsafe {
        let a = cache().alloc(layout(100, 8));
        let before = cached_count(3);
        cache().dealloc(a, layout(100, 8));
        assert_eq!(cached_count(3), before + 1);
        let b = cache().alloc(layout(128, 16));
        assert_eq!(a, b, "the same class (128 bytes) reuses the block");
        let zeroed = {
            b.write_bytes(0xAB, 128);
            cache().dealloc(b, layout(128, 16));
            cache().alloc_zeroed(layout(120, 4))
        };
        assert_eq!(zeroed, a);
        assert!((0..120).all(|i| zeroed.add(i).read() == 0), "alloc_zeroed zeroes a recycled block");
        cache().dealloc(zeroed, layout(120, 4));
    }
}

#[test]
fn until_enabled_nothing_is_cached() {
    // SAFETY: as above.
    unsafe {
        let before = cached_count(2);
        let a = OFF.alloc(layout(50, 8));
        a.write_bytes(1, 64);
        OFF.dealloc(a, layout(50, 8));
        let b = OFF.alloc_zeroed(layout(60, 8));
        assert!((0..60).all(|i| b.add(i).read() == 0));
        OFF.dealloc(b, layout(60, 8));
        assert_eq!(cached_count(2), before);
    }
}

#[test]
fn a_thread_keeps_at_most_depth_blocks_per_class() {
    // SAFETY: as above.
    unsafe {
        let blocks: Vec<_> = (0..DEPTH + 8).map(|_| cache().alloc(layout(3000, 8))).collect();
        for &b in &blocks {
            cache().dealloc(b, layout(3000, 8));
        }
        assert_eq!(cached_count(CLASSES - 1), DEPTH);
    }
}

/// A tiny deterministic generator (64-bit LCG, high bits).
struct Lcg(u64);
impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n
    }
}

struct Block {
    ptr: *mut u8,
    layout: Layout,
    seed: u8,
}
// SAFETY: a block is owned by whoever holds it; it moves to the thread that frees it.
unsafe impl Send for Block {}

fn filled(ptr: *mut u8, size: usize, seed: u8) {
    for i in 0..size {
        // SAFETY: the block has `size` writable bytes.
        unsafe { ptr.add(i).write(seed.wrapping_add(i as u8)) };
    }
}

fn intact(b: &Block) -> bool {
    // SAFETY: the block has `layout.size()` readable bytes.
    (0..b.layout.size()).all(|i| unsafe { b.ptr.add(i).read() } == b.seed.wrapping_add(i as u8))
}

/// Four threads allocate, grow, shrink and free blocks of random sizes and alignments, and send
/// half of them to the next thread to free: no block is ever handed out twice (each keeps its
/// pattern until freed), whichever thread frees it.
#[test]
fn blocks_stay_intact_under_cross_thread_frees_and_reallocs() {
    const THREADS: usize = 4;
    let (senders, receivers): (Vec<_>, Vec<_>) = (0..THREADS).map(|_| mpsc::channel::<Block>()).unzip();
    let handles: Vec<_> = receivers
        .into_iter()
        .enumerate()
        .map(|(t, inbox)| {
            let next = senders[(t + 1) % THREADS].clone();
            std::thread::spawn(move || {
                let mut rng = Lcg(t as u64 + 1);
                let mut live: Vec<Block> = Vec::new();
                let mut broken = 0;
                for step in 0..20_000 {
                    while let Ok(b) = inbox.try_recv() {
                        live.push(b);
                    }
                    let choice = rng.below(10);
                    if choice < 4 || live.is_empty() {
                        let range = if rng.below(4) == 0 { 9000 } else { 600 };
                        let size = 1 + rng.below(range);
                        let layout = layout(size, 1 << rng.below(6));
                        let seed = (step % 251) as u8;
                        // SAFETY: a non-zero size.
                        let ptr = unsafe {
                            if choice == 0 {
                                cache().alloc_zeroed(layout)
                            } else {
                                cache().alloc(layout)
                            }
                        };
                        assert!(!ptr.is_null() && ptr as usize % layout.align() == 0);
                        filled(ptr, size, seed);
                        live.push(Block { ptr, layout, seed });
                    } else if choice < 6 {
                        let i = rng.below(live.len());
                        let b = &mut live[i];
                        broken += usize::from(!intact(b));
                        let new_size = 1 + rng.below(6000);
                        // SAFETY: the block's own layout; a non-zero new size.
                        let ptr = unsafe { cache().realloc(b.ptr, b.layout, new_size) };
                        assert!(!ptr.is_null());
                        let kept =
                            Block { ptr, layout: layout(b.layout.size().min(new_size), 1), seed: b.seed };
                        broken += usize::from(!intact(&kept));
                        b.ptr = ptr;
                        b.layout = layout(new_size, b.layout.align());
                        filled(ptr, new_size, b.seed);
                    } else {
                        let b = live.swap_remove(rng.below(live.len()));
                        broken += usize::from(!intact(&b));
                        if choice == 9 {
                            let _ = next.send(b);
                        } else {
                            // SAFETY: freed once, with its layout.
                            unsafe { cache().dealloc(b.ptr, b.layout) };
                        }
                    }
                }
                drop(next);
                for b in live.drain(..).chain(inbox.try_iter().collect::<Vec<_>>()) {
                    broken += usize::from(!intact(&b));
                    // SAFETY: as above.
                    unsafe { cache().dealloc(b.ptr, b.layout) };
                }
                broken
            })
        })
        .collect();
    drop(senders);
    let broken: usize = handles.into_iter().map(|h| h.join().unwrap_or(usize::MAX)).sum();
    assert_eq!(broken, 0, "blocks whose contents changed while held");
}
