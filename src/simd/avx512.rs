//! Run-time AVX-512: the token that proves the CPU has it, and the one entry that runs code
//! compiled with it.
//!
//! `wide` fixes its instructions when the crate is compiled, and the default build targets
//! x86-64-v3 (AVX2) so that the binary runs on every AVX2 machine. On a CPU that also has
//! AVX-512 F, DQ, VL and BW, `is_x86_feature_detected!` makes an [`Avx512`] token, and only
//! with it can code compiled with those features run: [`Avx512::run`] (the tile stages, see
//! `crate::pipeline::render::Isa`) and the 16-lane kernel ([`super::kernel16`]).

#[cfg(target_arch = "x86_64")]
mod imp {
    use super::Task;

    /// Proof that this CPU runs AVX-512 F, DQ, VL and BW: the only way into AVX-512 code.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub struct Avx512(());

    impl Avx512 {
        /// The token, when the CPU has the features.
        #[must_use]
        pub fn detect() -> Option<Self> {
            (is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512dq")
                && is_x86_feature_detected!("avx512vl")
                && is_x86_feature_detected!("avx512bw"))
            .then_some(Self(()))
        }

        /// Runs `f` compiled with AVX-512 F, DQ, VL and BW enabled: the code inlined into it
        /// (the `#[inline(always)]` tile stages) may use 32 vector registers and mask
        /// registers, whatever the build's target.
        #[inline]
        pub fn run<T: Task>(self, f: T) -> T::Output {
            #[allow(unsafe_code)]
            // SAFETY: `with_avx512` needs AVX-512 F, DQ, VL and BW, and an `Avx512` is only
            // made by `detect`, after `is_x86_feature_detected!` found all four.
            unsafe {
                with_avx512(f)
            }
        }
    }

    /// `f.run()`, compiled with the features.
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw")]
    fn with_avx512<T: Task>(f: T) -> T::Output {
        f.run()
    }
}

#[cfg(target_arch = "x86_64")]
pub use imp::Avx512;

/// Work that `Avx512::run` compiles with AVX-512 enabled: `run` must be
/// `#[inline(always)]` (a closure's body is not inlined reliably), and so must what it calls
/// to benefit.
pub trait Task {
    /// What the work returns.
    type Output;
    /// Does the work.
    fn run(self) -> Self::Output;
}

/// Proof that this CPU runs AVX-512: never made off x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx512(std::convert::Infallible);

#[cfg(not(target_arch = "x86_64"))]
impl Avx512 {
    /// Never: this is not an x86-64 CPU.
    #[must_use]
    pub fn detect() -> Option<Self> {
        None
    }

    /// Never runs: no token exists.
    pub fn run<T: Task>(self, _: T) -> T::Output {
        match self.0 {}
    }
}
