//! The lattice both extraction methods triangulate (ROI crop plus optional one-voxel padding),
//! its samples, and the mesh finishing they share.

use super::IsoParams;
use crate::error::{Error, Result};
use crate::mesh_ops::{largest_component, taubin_smooth_in_place};
use crate::{TriMesh, Volume, VoxelData};
use rayon::prelude::*;

/// Corner `q` of a voxel cube is at offset `(q & 1, (q >> 1) & 1, (q >> 2) & 1)`.
pub(super) fn corner_offset(q: u8) -> [i64; 3] {
    [(q & 1) as i64, ((q >> 1) & 1) as i64, ((q >> 2) & 1) as i64]
}

/// Central-difference gradient (one-sided at the lattice's edges), per mm, of the lattice
/// samples `value` at lattice point `p` of a lattice with `n` points per axis.
pub(super) fn lattice_grad(
    n: [usize; 3],
    spacing_mm: [f64; 3],
    p: [usize; 3],
    value: impl Fn([usize; 3]) -> f64,
) -> [f64; 3] {
    [0, 1, 2].map(|k| {
        let (mut m, mut q) = (p, p);
        m[k] = p[k].saturating_sub(1);
        q[k] = (p[k] + 1).min(n[k] - 1);
        (value(q) - value(m)) / ((q[k] - m[k]) as f64 * spacing_mm[k])
    })
}

/// A voxel sample type.
pub(super) trait Sample: Copy + Send + Sync {
    /// The sample in the volume's unit.
    fn value(self) -> f64;
    /// Smallest and largest of a run of samples, or the offset of the first non-finite one.
    fn range(run: &[Self]) -> std::result::Result<(f64, f64), usize>;
}

impl Sample for i16 {
    #[inline]
    fn value(self) -> f64 {
        f64::from(self)
    }
    fn range(run: &[Self]) -> std::result::Result<(f64, f64), usize> {
        let lo = run.iter().copied().min().unwrap_or(i16::MAX);
        let hi = run.iter().copied().max().unwrap_or(i16::MIN);
        Ok((f64::from(lo), f64::from(hi)))
    }
}

impl Sample for f32 {
    #[inline]
    fn value(self) -> f64 {
        f64::from(self)
    }
    fn range(run: &[Self]) -> std::result::Result<(f64, f64), usize> {
        if let Some(i) = run.iter().position(|v| !v.is_finite()) {
            return Err(i);
        }
        let lo = run.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = run.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        Ok((f64::from(lo), f64::from(hi)))
    }
}

/// The lattice over the region of interest; lattice point `(a, b, c)` is voxel
/// `(a, b, c) + first_voxel`, and points outside the volume's ROI (the padding) hold `pad_value`.
pub(super) struct Region {
    /// Lattice points per axis.
    pub n: [usize; 3],
    /// Voxel index of lattice point (0, 0, 0) (−1 with padding).
    pub first_voxel: [i64; 3],
    /// Voxel bounds of the ROI (inclusive).
    lo: [i64; 3],
    hi: [i64; 3],
    /// The value of the padding: below the iso value.
    pub pad_value: f64,
    dims: [usize; 3],
}

impl Region {
    /// Index of lattice point `(a, b, c)`.
    #[inline]
    pub fn idx(&self, a: usize, b: usize, c: usize) -> usize {
        a + self.n[0] * (b + self.n[1] * c)
    }

    /// Position (mm) of lattice point `(a, b, c)`.
    #[inline]
    pub fn world(&self, vol: &Volume, a: usize, b: usize, c: usize) -> [f64; 3] {
        vol.world_mm([
            (a as i64 + self.first_voxel[0]) as f64,
            (b as i64 + self.first_voxel[1]) as f64,
            (c as i64 + self.first_voxel[2]) as f64,
        ])
    }

    /// The sample at lattice point `p`, read from the volume's data.
    #[inline]
    pub fn value<T: Sample>(&self, data: &[T], p: [usize; 3]) -> f64 {
        let v = [0, 1, 2].map(|k| p[k] as i64 + self.first_voxel[k]);
        if (0..3).all(|k| v[k] >= self.lo[k] && v[k] <= self.hi[k]) {
            data[v[0] as usize + self.dims[0] * (v[1] as usize + self.dims[1] * v[2] as usize)].value()
        } else {
            self.pad_value
        }
    }

    /// Central-difference gradient at lattice point `p` (one-sided at the lattice's edges), per mm.
    #[inline]
    pub fn grad<T: Sample>(&self, data: &[T], spacing_mm: [f64; 3], p: [usize; 3]) -> [f64; 3] {
        let v = [0, 1, 2].map(|k| p[k] as i64 + self.first_voxel[k]);
        if (0..3).all(|k| v[k] > self.lo[k] && v[k] < self.hi[k]) {
            // All six neighbours are samples of the ROI: read them straight from the data.
            let i = v[0] as usize + self.dims[0] * (v[1] as usize + self.dims[1] * v[2] as usize);
            let strides = [1, self.dims[0], self.dims[0] * self.dims[1]];
            return [0, 1, 2]
                .map(|k| (data[i + strides[k]].value() - data[i - strides[k]].value()) / (2.0 * spacing_mm[k]));
        }
        lattice_grad(self.n, spacing_mm, p, |q| self.value(data, q))
    }

    /// Per lattice point, 1 where the sample is inside (`≥ iso`), 0 elsewhere and in the padding;
    /// z-layers in parallel.
    pub fn inside_mask<T: Sample>(&self, data: &[T], inside: impl Fn(T) -> bool + Sync) -> Vec<u8> {
        let layer = self.n[0] * self.n[1];
        let mut mask = vec![0u8; layer * self.n[2]];
        mask.par_chunks_mut(layer).enumerate().for_each(|(c, out)| {
            let z = c as i64 + self.first_voxel[2];
            if z < self.lo[2] || z > self.hi[2] {
                return;
            }
            for b in 0..self.n[1] {
                let y = b as i64 + self.first_voxel[1];
                if y < self.lo[1] || y > self.hi[1] {
                    continue;
                }
                let a0 = (self.lo[0] - self.first_voxel[0]) as usize;
                let len = (self.hi[0] - self.lo[0] + 1) as usize;
                let s = self.lo[0] as usize + self.dims[0] * (y as usize + self.dims[1] * z as usize);
                let dst = &mut out[b * self.n[0] + a0..b * self.n[0] + a0 + len];
                for (d, &v) in dst.iter_mut().zip(&data[s..s + len]) {
                    *d = u8::from(inside(v));
                }
            }
        });
        mask
    }

    /// Every lattice sample as f64 (marching tetrahedra reads them all).
    pub fn dense<T: Sample>(&self, data: &[T]) -> Vec<f64> {
        let mut f = Vec::with_capacity(self.n.iter().product());
        for c in 0..self.n[2] {
            for b in 0..self.n[1] {
                for a in 0..self.n[0] {
                    f.push(self.value(data, [a, b, c]));
                }
            }
        }
        f
    }
}

/// The region of interest of `vol` for `p`, with its padding value; refuses non-finite samples
/// and regions too small to triangulate.
pub(super) fn region(vol: &Volume, p: &IsoParams) -> Result<Region> {
    vol.sanity_check().map_err(Error::invalid)?;
    let mut lo = [0i64; 3];
    let mut hi = vol.dims.map(|d| d as i64 - 1);
    if let Some(r) = p.roi_mm {
        for k in 0..3 {
            let a = ((r[k] - vol.origin_mm[k]) / vol.spacing_mm[k]).ceil() as i64;
            let b = ((r[k + 3] - vol.origin_mm[k]) / vol.spacing_mm[k]).floor() as i64;
            lo[k] = lo[k].max(a);
            hi[k] = hi[k].min(b);
        }
    }
    let pad = i64::from(p.close_borders);
    let mut n = [0usize; 3];
    for k in 0..3 {
        let len = hi[k] - lo[k] + 1;
        if len < 1 || len + 2 * pad < 2 {
            return Err(Error::invalid(format!(
                "iso-surface region has {len} voxel(s) along axis {k} (roi_mm {:?}, dims {:?}); \
                 it needs at least 2, or 1 with close_borders",
                p.roi_mm, vol.dims
            )));
        }
        n[k] = (len + 2 * pad) as usize;
    }
    let (vmin, vmax) = match &vol.data {
        VoxelData::I16(d) => roi_range(d, vol.dims, lo, hi)?,
        VoxelData::F32(d) => roi_range(d, vol.dims, lo, hi)?,
    };
    let iso = p.iso_value_hu;
    // Padding value: the darkest sample, or one "contrast" below iso if everything is inside.
    let pad_value = if vmin < iso { vmin } else { iso - (vmax - iso).max(1.0) };
    let first_voxel = [lo[0] - pad, lo[1] - pad, lo[2] - pad];
    Ok(Region { n, first_voxel, lo, hi, pad_value, dims: vol.dims })
}

/// Smallest and largest sample of the ROI, or the first non-finite one as an error.
fn roi_range<T: Sample>(data: &[T], dims: [usize; 3], lo: [i64; 3], hi: [i64; 3]) -> Result<(f64, f64)> {
    let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let len = (hi[0] - lo[0] + 1) as usize;
    for z in lo[2] as usize..=hi[2] as usize {
        for y in lo[1] as usize..=hi[1] as usize {
            let s = lo[0] as usize + dims[0] * (y + dims[1] * z);
            match T::range(&data[s..s + len]) {
                Ok((a, b)) => {
                    vmin = vmin.min(a);
                    vmax = vmax.max(b);
                }
                Err(i) => {
                    return Err(Error::invalid(format!(
                        "volume sample at voxel ({}, {y}, {z}) is {}; replace non-finite values first",
                        i + lo[0] as usize,
                        data[s + i].value()
                    )))
                }
            }
        }
    }
    Ok((vmin, vmax))
}

/// Turns extracted positions, gradient normals and triangles into the node's mesh: unit normals
/// (the area-weighted mesh normal where the gradient vanishes), then the optional largest
/// component and Taubin smoothing.
pub(super) fn finish(
    positions: Vec<[f64; 3]>,
    mut normals: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    p: &IsoParams,
) -> Result<TriMesh> {
    let mut mesh = TriMesh::new(positions, triangles);
    let len = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    // Where the gradient vanishes: the area-weighted mesh normal (computed only if needed).
    let fallback = if normals.iter().any(|v| len(v) <= 1e-12) { mesh.compute_normals() } else { vec![] };
    for (i, nv) in normals.iter_mut().enumerate() {
        let l = len(nv);
        *nv = if l > 1e-12 { nv.map(|x| x / l) } else { fallback[i] };
    }
    mesh.normals = Some(normals);
    if p.largest_component_only {
        mesh = largest_component(&mesh);
    }
    if p.smoothing_iterations > 0 {
        taubin_smooth_in_place(&mut mesh, &p.taubin())?;
    }
    Ok(mesh)
}
