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
    for l in lines(items) {
        line(l as *const u8);
    }
}

/// The addresses of the cache lines `items` covers, one per line.
#[inline(always)]
fn lines<T>(items: &[T]) -> std::iter::StepBy<std::ops::Range<usize>> {
    let range = items.as_ptr_range();
    let (start, end) = (range.start as usize, range.end as usize);
    let first = start & !(LINE - 1);
    // Empty: no line.
    let past = if end > start {
        ((end - 1) & !(LINE - 1)) + LINE
    } else {
        first
    };
    (first..past).step_by(LINE)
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
                let got: Vec<usize> = lines(s).collect();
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
