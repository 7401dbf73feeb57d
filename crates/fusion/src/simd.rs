//! Which vector instruction set the kernels run with.
//!
//! Every vectorised loop is one `#[inline(always)]` body compiled three times — for AVX-512,
//! for AVX2 and for the baseline — and [`level`] picks the copy at run time. The copies perform
//! the same IEEE operations in the same order, so results do not depend on the CPU;
//! [`limit`] lets tests and benchmarks run the lower copies on a CPU that has the higher ones.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::OnceLock;

/// A set of vector instructions, in increasing order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Baseline = 1,
    Avx2 = 2,
    Avx512 = 3,
}

/// The highest level allowed by [`limit`] (0 = no limit).
static LIMIT: AtomicU8 = AtomicU8::new(0);

/// The best level this CPU supports.
pub fn detected() -> Level {
    static DETECTED: OnceLock<Level> = OnceLock::new();
    *DETECTED.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512dq") {
                return Level::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Level::Avx2;
            }
        }
        Level::Baseline
    })
}

/// The level the kernels use now: the detected one, or lower under [`limit`].
#[inline]
pub fn level() -> Level {
    let best = detected();
    match LIMIT.load(Ordering::Relaxed) {
        1 => Level::Baseline.min(best),
        2 => Level::Avx2.min(best),
        _ => best,
    }
}

/// Run the kernels with at most `level` (never more than the CPU has); `None` lifts the limit.
/// Process-wide.
pub fn limit(level: Option<Level>) {
    LIMIT.store(level.map_or(0, |l| l as u8), Ordering::Relaxed);
}

/// Define `fn $name(args)` that runs `$body(args)` — an `#[inline(always)]` function — compiled
/// for the best [`level`]: one copy each for AVX-512, AVX2 and the baseline.
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:path;) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512dq")]
                unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                match $crate::simd::level() {
                    // SAFETY: `level` reports only instruction sets the running CPU supports.
                    $crate::simd::Level::Avx512 => return unsafe { avx512($($arg),*) },
                    // SAFETY: as above.
                    $crate::simd::Level::Avx2 => return unsafe { avx2($($arg),*) },
                    $crate::simd::Level::Baseline => {}
                }
            }
            $body($($arg),*)
        }
    };
}
pub(crate) use multiversion;

/// The larger of two numbers, neither NaN: one comparison (`f32::max` also handles NaN, which
/// costs the vectorised loops extra instructions).
#[inline(always)]
pub fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// The smaller of two numbers, neither NaN.
#[inline(always)]
pub fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// The largest f32 that is ≤ `limit`: for every f32 `x`, `x ≤ f32_at_most(m)` ⟺ `x as f64 ≤ m`,
/// so that loops over f32 data compare in f32.
pub fn f32_at_most(limit: f64) -> f32 {
    if limit.is_nan() {
        return f32::NAN;
    }
    let c = limit as f32;
    if f64::from(c) > limit { c.next_down() } else { c }
}
