//! Benchmark of the expression superposition (§19.8): 30,000 vertices × 20 action units per
//! frame, the blocked flat kernel against a naive `Vec<Vec<[f64; 3]>>` loop measured in the
//! same run. Prints JSON. `cargo run -p faceflow-nodes --release --example bench_superpose`.

use faceflow_nodes::expression::superpose::{superpose_into, superpose_naive};
use std::time::Instant;

fn main() {
    let (n, k, frames) = (30_000usize, 20usize, 200usize);
    let mut seed = 1u64;
    let mut next = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let rest: Vec<[f64; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
    let fields: Vec<Vec<[f64; 3]>> = (0..k).map(|_| (0..n).map(|_| [next(), next(), next()]).collect()).collect();
    let flat_rest: Vec<f64> = rest.iter().flatten().copied().collect();
    let flat: Vec<f64> = fields.iter().flatten().flatten().copied().collect();
    let mut out = vec![0.0; 3 * n];
    let weights = |f: usize| -> Vec<f64> { (0..k).map(|j| 0.5 + 0.4 * ((f + j) as f64).sin()).collect() };

    // Best and median of per-frame times, after a warm-up frame.
    let time = |run: &mut dyn FnMut(usize)| -> (f64, f64) {
        run(0);
        let mut t: Vec<f64> = (1..=frames)
            .map(|f| {
                let t0 = Instant::now();
                run(f);
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        t.sort_by(f64::total_cmp);
        (t[0], t[t.len() / 2])
    };
    let mut check = 0.0;
    let (fast_min, fast_med) = time(&mut |f| {
        superpose_into(&flat_rest, &flat, &weights(f), &mut out).expect("sizes fit");
        check += out[7];
    });
    let (naive_min, naive_med) = time(&mut |f| {
        let r = superpose_naive(&rest, &fields, &weights(f));
        check += r[2][1];
    });
    let naive = superpose_naive(&rest, &fields, &weights(3));
    superpose_into(&flat_rest, &flat, &weights(3), &mut out).expect("sizes fit");
    let max_diff =
        out.chunks(3).zip(&naive).flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs())).fold(0.0, f64::max);
    println!(
        "{{\"vertices\": {n}, \"action_units\": {k}, \"frames\": {frames}, \"threads\": {}, \"kernel_ms_min\": {fast_min:.4}, \"kernel_ms_median\": {fast_med:.4}, \"naive_ms_min\": {naive_min:.4}, \"naive_ms_median\": {naive_med:.4}, \"speedup_median\": {:.2}, \"max_abs_diff\": {max_diff:e}, \"checksum\": {check:.3}}}",
        rayon::current_num_threads(),
        naive_med / fast_med
    );
}
