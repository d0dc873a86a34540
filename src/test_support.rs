//! Helpers shared by the unit tests of several modules. It uses nothing of the crate, so
//! any module's tests may use it.

/// A xorshift generator from `state`: each call gives a value in `0..m`.
pub(crate) fn xorshift(mut state: u64) -> impl FnMut(u32) -> i32 {
    move |m: u32| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % u64::from(m)) as i32
    }
}

/// [`xorshift`] taking its bound as an `i32` (positive): each call gives a value in
/// `0..m`.
pub(crate) fn xorshift_i32(state: u64) -> impl FnMut(i32) -> i32 {
    let mut next = xorshift(state);
    move |m: i32| next(m as u32)
}
