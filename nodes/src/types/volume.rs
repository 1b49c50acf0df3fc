//! Voxel volumes: CT intensities (HU) and tissue label maps.
//!
//! Orientation is DICOM LPS: +x towards the patient's left, +y posterior, +z superior, so the
//! face looks along −y. Voxel `(i, j, k)` has its centre at `origin_mm + spacing_mm ⊙ (i, j, k)`
//! and is stored at linear index `i + nx·(j + ny·k)` (x fastest).

use serde::{Deserialize, Serialize};

/// Voxel samples: CT in HU as `i16`, derived fields (E in Pa, ν, probabilities) as `f32`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VoxelData {
    /// Signed 16-bit samples (CT in HU).
    I16(#[serde(with = "crate::types::pod::vec")] Vec<i16>),
    /// 32-bit float samples (unit given by the producing node).
    F32(#[serde(with = "crate::types::pod::vec")] Vec<f32>),
}

impl VoxelData {
    /// Number of samples.
    pub fn len(&self) -> usize {
        match self {
            VoxelData::I16(v) => v.len(),
            VoxelData::F32(v) => v.len(),
        }
    }
    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Sample `idx` as f64.
    #[inline]
    pub fn get_f64(&self, idx: usize) -> f64 {
        match self {
            VoxelData::I16(v) => v[idx] as f64,
            VoxelData::F32(v) => v[idx] as f64,
        }
    }
}

/// A scalar volume on an axis-aligned grid (positions in mm, values in HU for CT).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Volume {
    /// Number of voxels along x, y, z.
    pub dims: [usize; 3],
    /// Voxel spacing in mm along x, y, z.
    pub spacing_mm: [f64; 3],
    /// Centre of voxel (0, 0, 0) in mm (patient LPS).
    pub origin_mm: [f64; 3],
    /// Samples, x fastest.
    pub data: VoxelData,
}

impl Volume {
    /// Total voxel count.
    pub fn n_voxels(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
    /// Linear index of voxel (i, j, k).
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
    /// Sample at voxel (i, j, k) as f64.
    #[inline]
    pub fn at(&self, i: usize, j: usize, k: usize) -> f64 {
        self.data.get_f64(self.index(i, j, k))
    }
    /// World position (mm) of voxel centre (i, j, k); fractional indices allowed.
    #[inline]
    pub fn world_mm(&self, ijk: [f64; 3]) -> [f64; 3] {
        [
            self.origin_mm[0] + self.spacing_mm[0] * ijk[0],
            self.origin_mm[1] + self.spacing_mm[1] * ijk[1],
            self.origin_mm[2] + self.spacing_mm[2] * ijk[2],
        ]
    }
    /// Continuous voxel coordinates of a world position (mm).
    #[inline]
    pub fn voxel_of(&self, p_mm: [f64; 3]) -> [f64; 3] {
        [
            (p_mm[0] - self.origin_mm[0]) / self.spacing_mm[0],
            (p_mm[1] - self.origin_mm[1]) / self.spacing_mm[1],
            (p_mm[2] - self.origin_mm[2]) / self.spacing_mm[2],
        ]
    }
    /// Trilinear sample at a world position (mm); `None` outside the grid.
    pub fn sample_mm(&self, p_mm: [f64; 3]) -> Option<f64> {
        self.sample_voxel(self.voxel_of(p_mm))
    }
    /// Trilinear sample at continuous voxel coordinates; `None` outside the grid.
    pub fn sample_voxel(&self, v: [f64; 3]) -> Option<f64> {
        let mut i0 = [0usize; 3];
        let mut t = [0f64; 3];
        for a in 0..3 {
            if !(v[a] >= 0.0 && v[a] <= (self.dims[a] - 1) as f64) {
                return None;
            }
            let f = v[a].floor().min((self.dims[a].max(2) - 2) as f64);
            i0[a] = f as usize;
            t[a] = v[a] - f;
        }
        let mut acc = 0.0;
        for c in 0..8 {
            let (di, dj, dk) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
            let (i, j, k) = (
                (i0[0] + di).min(self.dims[0] - 1),
                (i0[1] + dj).min(self.dims[1] - 1),
                (i0[2] + dk).min(self.dims[2] - 1),
            );
            let w = (if di == 1 { t[0] } else { 1.0 - t[0] })
                * (if dj == 1 { t[1] } else { 1.0 - t[1] })
                * (if dk == 1 { t[2] } else { 1.0 - t[2] });
            acc += w * self.at(i, j, k);
        }
        Some(acc)
    }
    /// Checks that the sample count matches `dims` and spacing is positive and finite.
    pub fn sanity_check(&self) -> Result<(), String> {
        let Self { dims, spacing_mm, origin_mm, data } = self;
        if dims.contains(&0) {
            return Err(format!("volume has an empty dimension: {dims:?}"));
        }
        if data.len() != dims[0] * dims[1] * dims[2] {
            return Err(format!(
                "volume has {} samples but dims {:?} need {}",
                data.len(),
                dims,
                dims[0] * dims[1] * dims[2]
            ));
        }
        if spacing_mm.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(format!("volume spacing must be positive, got {spacing_mm:?} mm"));
        }
        if origin_mm.iter().any(|o| !o.is_finite()) {
            return Err(format!("volume origin must be finite, got {origin_mm:?} mm"));
        }
        Ok(())
    }
}

/// A tissue label per voxel on the same grid convention as [`Volume`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabelVolume {
    /// Number of voxels along x, y, z.
    pub dims: [usize; 3],
    /// Voxel spacing in mm.
    pub spacing_mm: [f64; 3],
    /// Centre of voxel (0, 0, 0) in mm.
    pub origin_mm: [f64; 3],
    /// Label per voxel, x fastest; 0 is background (air).
    #[serde(with = "crate::types::pod::vec")]
    pub labels: Vec<u8>,
    /// Label value → tissue name, sorted by value.
    pub names: Vec<(u8, String)>,
}

impl LabelVolume {
    /// Linear index of voxel (i, j, k).
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
    /// Name of a label value, if declared.
    pub fn name_of(&self, label: u8) -> Option<&str> {
        self.names.iter().find(|(l, _)| *l == label).map(|(_, n)| n.as_str())
    }
}
