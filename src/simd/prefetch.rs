//! Cache prefetch hints: bring a value's cache lines toward L1 before it is read, or owned
//! before it is written. A hint never changes what the program computes.

/// Asks the CPU to bring the cache lines of `*r` (its first 128 bytes) toward L1, without
/// waiting for them.
#[inline(always)]
pub fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    prefetch_hint::<{ std::arch::x86_64::_MM_HINT_T0 }, T>(r);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

/// Like [`prefetch`], but for writing: the lines arrive owned (`prefetchw`), so that the
/// first store to each does not wait for it. `r` may be uninitialized memory.
#[inline(always)]
pub fn prefetch_for_write<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    prefetch_hint::<{ std::arch::x86_64::_MM_HINT_ET0 }, T>(r);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

/// A prefetch of (the first 128 bytes of) `*r`, with hint `H`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch_hint<const H: i32, T>(r: &T) {
    use std::arch::x86_64::_mm_prefetch;
    let p = std::ptr::from_ref(r).cast::<i8>();
    #[allow(unsafe_code)]
    // SAFETY: a prefetch is only a hint: it never faults, reads no value into the program
    // and writes no memory, whatever the address; `p` comes from a live reference and
    // `wrapping_add` forms the second address without UB.
    unsafe {
        _mm_prefetch::<H>(p);
        if size_of::<T>() > 64 {
            _mm_prefetch::<H>(p.wrapping_add(64));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prefetching changes nothing, even for the last element of an allocation, whose second
    /// prefetched line lies past its end.
    #[test]
    fn prefetch_is_only_a_hint() {
        let values: Vec<[u64; 20]> = (0..3u64).map(|i| [i * 7 + 1; 20]).collect();
        let copy = values.clone();
        for v in &values {
            prefetch(v);
            prefetch_for_write(v);
        }
        prefetch(&values[2][19]);
        prefetch_for_write(&values[2][19]);
        assert_eq!(values, copy);
    }
}
