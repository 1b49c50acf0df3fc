//! Intensity histogram with automatic maxima and minima (thesis §5.3.5.1, spec §9.1).
//!
//! The head CT histogram has a few well-separated maxima (outside-field zero, air, soft tissue
//! and bone, metal); the minima between them are natural thresholds. Method: count voxels in
//! `bins` equal bins over `range_hu`, smooth with a Gaussian of `smoothing_sigma_bins`, find
//! the local maxima of the smoothed counts and keep those whose topographic prominence, as a
//! ratio `(peak + 1) / (key col + 1)`, is at least `min_prominence_ratio` (the key col is the
//! higher of the two lowest points separating the peak from a higher peak or from the range
//! ends). A ratio criterion treats the huge air peak and the small bone and metal bumps alike.
//! The minima are the lowest smoothed bins between consecutive kept maxima.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::types::Volume;

/// Parameters of [`histogram`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HistogramParams {
    /// Number of equal-width bins. Default 520 (10 HU wide); range 2..=1_000_000.
    pub bins: usize,
    /// Intensity range [low, high) in HU that is binned; voxels outside are counted separately.
    /// Default [−1100, 4100] HU (covers the thesis's metal peak at ≈ 3126 HU); finite, low < high.
    pub range_hu: [f64; 2],
    /// Standard deviation of the Gaussian smoothing, in bins (0 = none). Default 2; range 0..=bins.
    pub smoothing_sigma_bins: f64,
    /// Minimum prominence ratio `(peak + 1) / (key col + 1)` of a kept maximum (dimensionless).
    /// Default 1.5; range ≥ 1.
    pub min_prominence_ratio: f64,
}

impl Default for HistogramParams {
    fn default() -> Self {
        Self { bins: 420, range_hu: [-1100.0, 3100.0], smoothing_sigma_bins: 2.0, min_prominence_ratio: 1.5 }
    }
}

impl HistogramParams {
    /// Rejects out-of-range values (see field docs).
    pub fn validate(&self) -> Result<()> {
        if !(2..=1_000_000).contains(&self.bins) {
            return Err(Error::invalid(format!("histogram.bins must be in 2..=1000000, got {}", self.bins)));
        }
        let [lo, hi] = self.range_hu;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::invalid(format!(
                "histogram.range_hu must be finite with low < high, got {:?}",
                self.range_hu
            )));
        }
        if !(self.smoothing_sigma_bins.is_finite()
            && self.smoothing_sigma_bins >= 0.0
            && self.smoothing_sigma_bins <= self.bins as f64)
        {
            return Err(Error::invalid(format!(
                "histogram.smoothing_sigma_bins must be in 0..=bins, got {}",
                self.smoothing_sigma_bins
            )));
        }
        if !(self.min_prominence_ratio.is_finite() && self.min_prominence_ratio >= 1.0) {
            return Err(Error::invalid(format!(
                "histogram.min_prominence_ratio must be ≥ 1, got {}",
                self.min_prominence_ratio
            )));
        }
        Ok(())
    }
}

/// An intensity histogram with its detected maxima and minima.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Bin edges in HU, `bins + 1` values, increasing; bin `b` is `[edge[b], edge[b+1])`.
    pub bin_edges_hu: Vec<f64>,
    /// Voxel count per bin.
    pub counts: Vec<u64>,
    /// Gaussian-smoothed counts per bin (what the extrema are found on).
    pub smoothed_counts: Vec<f64>,
    /// Kept maxima (bin centres, HU), increasing.
    pub maxima_hu: Vec<f64>,
    /// Minima between consecutive maxima (bin centres, HU); `maxima_hu.len() − 1` values.
    pub minima_hu: Vec<f64>,
    /// Voxels below `range_hu[0]`.
    pub n_below: u64,
    /// Voxels at or above `range_hu[1]`.
    pub n_above: u64,
}

impl Histogram {
    /// Centre of bin `b` in HU.
    pub fn bin_center_hu(&self, b: usize) -> f64 {
        0.5 * (self.bin_edges_hu[b] + self.bin_edges_hu[b + 1])
    }
    /// Smoothed count at the bin containing `hu` (0 outside the range).
    pub fn smoothed_at(&self, hu: f64) -> f64 {
        let n = self.counts.len();
        let lo = self.bin_edges_hu[0];
        let w = (self.bin_edges_hu[n] - lo) / n as f64;
        let b = ((hu - lo) / w).floor();
        if b >= 0.0 && (b as usize) < n {
            self.smoothed_counts[b as usize]
        } else {
            0.0
        }
    }
}

/// Computes the histogram of `vol` and its maxima/minima; NaN voxels are an error.
pub fn histogram(vol: &Volume, params: &HistogramParams) -> Result<Histogram> {
    params.validate()?;
    vol.sanity_check().map_err(Error::InvalidInput)?;
    let n = params.bins;
    let [lo, hi] = params.range_hu;
    let w = (hi - lo) / n as f64;
    let mut counts = vec![0u64; n];
    let (mut n_below, mut n_above) = (0u64, 0u64);
    for idx in 0..vol.n_voxels() {
        let v = vol.data.get_f64(idx);
        if v.is_nan() {
            return Err(Error::invalid(format!("voxel {idx} is NaN; the histogram needs finite intensities")));
        }
        if v < lo {
            n_below += 1;
        } else if v >= hi {
            n_above += 1;
        } else {
            counts[(((v - lo) / w) as usize).min(n - 1)] += 1;
        }
    }
    let smoothed = gaussian_smooth(&counts, params.smoothing_sigma_bins);
    let peaks = prominent_maxima(&smoothed, params.min_prominence_ratio);
    let center = |b: usize| lo + (b as f64 + 0.5) * w;
    let minima: Vec<usize> = peaks
        .windows(2)
        .map(|p| (p[0]..=p[1]).min_by(|&a, &b| smoothed[a].total_cmp(&smoothed[b])).unwrap_or(p[0]))
        .collect();
    Ok(Histogram {
        bin_edges_hu: (0..=n).map(|b| lo + b as f64 * w).collect(),
        counts,
        maxima_hu: peaks.iter().map(|&b| center(b)).collect(),
        minima_hu: minima.iter().map(|&b| center(b)).collect(),
        smoothed_counts: smoothed,
        n_below,
        n_above,
    })
}

fn gaussian_smooth(counts: &[u64], sigma: f64) -> Vec<f64> {
    let x: Vec<f64> = counts.iter().map(|&c| c as f64).collect();
    if sigma == 0.0 {
        return x;
    }
    let r = (4.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-r..=r).map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp()).collect();
    let n = x.len() as isize;
    (0..n)
        .map(|i| {
            // Renormalise at the ends so that the edges are not pulled down.
            let (mut acc, mut wsum) = (0.0, 0.0);
            for (t, kv) in kernel.iter().enumerate() {
                let j = i + t as isize - r;
                if (0..n).contains(&j) {
                    acc += kv * x[j as usize];
                    wsum += kv;
                }
            }
            acc / wsum
        })
        .collect()
}

/// Indices of local maxima (plateaus: their first bin) with prominence ratio ≥ `min_ratio`.
fn prominent_maxima(s: &[f64], min_ratio: f64) -> Vec<usize> {
    let n = s.len();
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        // Plateau [i, j].
        let mut j = i;
        while j + 1 < n && s[j + 1] == s[i] {
            j += 1;
        }
        let left_lower = i == 0 || s[i - 1] < s[i];
        let right_lower = j + 1 == n || s[j + 1] < s[i];
        if left_lower && right_lower && s[i] > 0.0 {
            let h = s[i];
            // Lowest point to the left before a strictly higher bin (or the edge).
            let mut left_min = h;
            let mut k = i;
            while k > 0 && s[k - 1] <= h {
                k -= 1;
                left_min = left_min.min(s[k]);
            }
            if k == 0 && s[0] <= h {
                left_min = left_min.min(0.0);
            }
            let mut right_min = h;
            let mut k = j;
            while k + 1 < n && s[k + 1] <= h {
                k += 1;
                right_min = right_min.min(s[k]);
            }
            if k + 1 == n {
                right_min = right_min.min(0.0);
            }
            let key_col = left_min.max(right_min);
            if (h + 1.0) / (key_col + 1.0) >= min_ratio {
                out.push(i);
            }
        }
        i = j + 1;
    }
    out
}
