//! Software prefetch for the light passes that stream through memory the
//! hardware prefetcher does not keep ahead of: the fused `Cull`'s batched
//! test (100,000 transforms and light components, read once a frame right
//! after the game's own systems have moved them out of cache) and the
//! indexed `Cull`'s record reads (slots in index-cell order, scattered over
//! the store).
//!
//! A prefetch is a hint: it never faults, reads or writes nothing the
//! program can see, and may be dropped by the processor. On targets other
//! than x86-64 it compiles to nothing.

/// Asks for every cache line `items` covers to be brought into cache.
#[inline(always)]
pub(super) fn prefetch_slice<T>(items: &[T]) {
    each_line(items, line);
}

/// Calls `f` with an address in each cache line `items` covers (a line may
/// come twice): one every [`LINE`] bytes from the first byte, and the last
/// byte. Consecutive addresses are at most a line apart, so no line between
/// the first and the last is passed over. Without an iterator adapter, a
/// slice of constant length unrolls to that many prefetches and no loop
/// (the `Cull` batch's eight light components: five prefetches, where a
/// `step_by` over the lines took about 70 instructions a batch).
#[inline(always)]
fn each_line<T>(items: &[T], mut f: impl FnMut(*const u8)) {
    let bytes = size_of_val(items);
    let p = items.as_ptr().cast::<u8>();
    let mut offset = 0;
    while offset < bytes {
        f(p.wrapping_add(offset));
        offset += LINE;
    }
    if bytes > 0 {
        f(p.wrapping_add(bytes - 1));
    }
}

/// Asks for the cache lines of one value.
#[inline(always)]
pub(super) fn prefetch<T>(item: &T) {
    prefetch_slice(std::slice::from_ref(item));
}

/// Asks for the cache line holding the last byte of `item`.
#[inline(always)]
pub(super) fn prefetch_tail<T>(item: &T) {
    let p = std::ptr::from_ref(item).cast::<u8>();
    line(p.wrapping_add(size_of::<T>().saturating_sub(1)));
}

/// The cache line size assumed (x86-64's).
const LINE: usize = 64;

#[inline(always)]
#[allow(unsafe_code)]
fn line(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` only needs SSE, which every x86-64 processor
    // has; it is a hint that never dereferences `p` as far as the program
    // can observe (no fault, no read, no write), so any address is sound.
    // `p` here always points into a live slice anyway.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(p.cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lines_of_a_slice_are_exactly_those_it_touches() {
        let v: Vec<[u8; 48]> = vec![[7; 48]; 40];
        for a in 0..v.len() {
            for b in a..=v.len() {
                let s = &v[a..b];
                let mut got = Vec::new();
                each_line(s, |p| got.push(p as usize / LINE * LINE));
                got.dedup();
                let want: Vec<usize> = {
                    let bytes = s.as_ptr_range();
                    let mut w: Vec<usize> = (bytes.start as usize..bytes.end as usize)
                        .map(|p| p / LINE * LINE)
                        .collect();
                    w.dedup();
                    w
                };
                assert_eq!(got, want, "items {a}..{b}");
                prefetch_slice(s);
            }
            prefetch(&v[a]);
        }
        assert!(
            v.iter().all(|x| x.iter().all(|&b| b == 7)),
            "a prefetch changes nothing"
        );
    }
}
