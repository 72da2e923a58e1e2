//! The timing protocol the peers' benches share with urvm's side of them
//! (`batches` of `benches/peers/bench_common.hpp`), included by the examples
//! that time urvm beside a peer.

use std::time::Instant;

/// Median ns per call of `f(i)` over 400 batches of 100 consecutive `i`
/// (mod `n`).
pub fn batches(n: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut t = Vec::with_capacity(400);
    let mut i = 0;
    for _ in 0..400 {
        let t0 = Instant::now();
        for _ in 0..100 {
            f(i % n);
            i += 1;
        }
        t.push(t0.elapsed().as_nanos() as f64 / 100.0);
    }
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}
