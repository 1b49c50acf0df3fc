//! CT imperfections: Gaussian noise and metal streak artefacts, applied per axial slice.
//!
//! Streaks imitate filtered back-projection of photon-starved rays through amalgam: bright and
//! dark rays radiating from each filling (a sum of angular cosines with seeded phases, decaying
//! with distance), plus a dark beam-hardening band on the line joining two fillings of the same
//! arch. Both only appear in slices within a few mm of the fillings.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::sdf::V3;

/// Half height (mm) of the slab around a filling in which streaks appear.
const STREAK_HALF_Z_MM: f64 = 4.0;

/// Seeded streak pattern for a set of fillings.
#[derive(Clone, Debug)]
pub(crate) struct Streaks {
    fillings: Vec<V3>,
    /// (angular frequency, phase, amplitude HU) per term.
    terms: Vec<(f64, f64, f64)>,
}

impl Streaks {
    /// Streaks around `fillings` (world mm) with phases drawn from `seed`.
    pub fn new(fillings: Vec<V3>, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::MAX);
        let terms = [13.0, 22.0, 31.0, 47.0, 61.0]
            .iter()
            .map(|&n| {
                let phase = rng.random::<f64>() * std::f64::consts::TAU;
                let amp = 150.0 + 200.0 * rng.random::<f64>();
                (n, phase, amp)
            })
            .collect();
        Streaks { fillings, terms }
    }

    /// True when slice height `z` (mm) is affected.
    pub fn touches_slice(&self, z: f64) -> bool {
        self.fillings.iter().any(|f| (z - f[2]).abs() < STREAK_HALF_Z_MM)
    }

    /// HU offset at `(x, y)` in slice `z`.
    #[inline]
    pub fn offset_hu(&self, x: f64, y: f64, z: f64) -> f64 {
        let mut acc = 0.0;
        for (a, f) in self.fillings.iter().enumerate() {
            let wz = 1.0 - ((z - f[2]).abs() / STREAK_HALF_Z_MM).min(1.0);
            if wz <= 0.0 {
                continue;
            }
            let (dx, dy) = (x - f[0], y - f[1]);
            let r = dx.hypot(dy);
            if r < 2.5 {
                continue;
            }
            let th = dy.atan2(dx);
            let mut s = 0.0;
            for &(n, ph, amp) in &self.terms {
                // Sharpened cosines give thin rays rather than smooth lobes.
                s += amp * (n * th + ph + a as f64).cos().powi(5);
            }
            acc += wz * s * (-r / 45.0).exp();
            // Dark band towards the other fillings of the same arch (same height).
            for g in self.fillings.iter().skip(a + 1) {
                if (g[2] - f[2]).abs() > 1.0 {
                    continue;
                }
                let (ex, ey) = (g[0] - f[0], g[1] - f[1]);
                let l2 = ex * ex + ey * ey;
                let t = ((dx * ex + dy * ey) / l2).clamp(0.0, 1.0);
                let d = (dx - ex * t).hypot(dy - ey * t);
                acc -= wz * 450.0 * (-(d / 3.0).powi(2)).exp();
            }
        }
        acc
    }
}

/// Deterministic Gaussian noise generator for slice `k`.
pub(crate) struct SliceNoise {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl SliceNoise {
    /// Generator for slice `k` of a phantom seeded with `seed`.
    pub fn new(seed: u64, k: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(k as u64);
        SliceNoise { rng, spare: None }
    }

    /// Standard normal sample (Box–Muller).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.rng.random::<f64>(); // (0, 1]
        let u2 = self.rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}
