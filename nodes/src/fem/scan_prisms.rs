//! Prism meshes from a range scan: the face and skull height fields share one (φ, z) grid
//! (§5.3.4), so every grid cell gives a skin triangle pair above a skull triangle pair, and the
//! tissue between them is split into prism layers (§5.3.4.2). Materials are averaged from the
//! segmentation's E and ν volumes by scan conversion (§5.3.5.2, [`super::voxel_materials`]).

use super::prism_mesh::PrismMesh;
pub use super::voxel_materials::{average_materials, scan_convert_materials, MaterialStats};
use crate::decl::{Declared, Field};
use crate::{Error, HeightField, Result};
use serde::{Deserialize, Serialize};

/// How to build prisms between two height fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScanPrismParams {
    /// Uniform prism layers between skull and skin, 1..=16. Default 2.
    pub n_layers: usize,
    /// Cells where the tissue is thinner than this at a corner are left out, mm (≥ 0). Default 1.
    pub min_thickness_mm: f64,
    /// Young's modulus where no material volume is given or no soft-tissue sample falls, Pa. Default 3000.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio used likewise, in [0, 0.5]. Default 0.45.
    pub poisson_ratio: f64,
    /// Split the cells left of the grid's middle φ column along one diagonal and those right of
    /// it along the other, so that the mesh maps onto itself under φ → −φ (a mirror-symmetric
    /// model of a symmetric head; with one diagonal direction every cell's mirror is split the
    /// other way). Needs an even number of cells across, i.e. an odd `n_phi`. Default false.
    pub mirror_diagonals: bool,
}

impl Default for ScanPrismParams {
    fn default() -> Self {
        Self {
            n_layers: 2,
            min_thickness_mm: 1.0,
            youngs_modulus_pa: 3000.0,
            poisson_ratio: 0.45,
            mirror_diagonals: false,
        }
    }
}

impl Declared for ScanPrismParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::int("n_layers", 1, 16, "", "uniform prism layers between skull and skin"),
            Field::float("min_thickness_mm", 0.0, 100.0, "mm", "leave out cells with thinner tissue"),
            Field::float(
                "youngs_modulus_pa",
                1e-6,
                1e12,
                "Pa",
                "E where no material volume or soft sample is available",
            ),
            Field::float("poisson_ratio", 0.0, 0.5, "", "ν likewise"),
            Field::bool(
                "mirror_diagonals",
                "split cells left and right of the middle φ column along mirrored diagonals, so a symmetric head gives a mirror-symmetric mesh (needs an odd n_angles)",
            ),
        ]
    }
}

impl ScanPrismParams {
    /// Rejects out-of-range values.
    pub fn validate(&self) -> Result<()> {
        if !(1..=16).contains(&self.n_layers) {
            return Err(Error::invalid(format!("n_layers must be in 1..=16, got {}", self.n_layers)));
        }
        if !(self.min_thickness_mm >= 0.0 && self.min_thickness_mm.is_finite()) {
            return Err(Error::invalid(format!("min_thickness_mm must be ≥ 0, got {}", self.min_thickness_mm)));
        }
        if !(self.youngs_modulus_pa > 0.0
            && self.youngs_modulus_pa.is_finite()
            && (0.0..=0.5).contains(&self.poisson_ratio))
        {
            return Err(Error::invalid("need E > 0 and 0 ≤ ν ≤ 0.5"));
        }
        Ok(())
    }
}

/// Builds the layered prism mesh. Bottom faces lie on the skull, top faces on the skin; node
/// `(a, s, k)` sits at `skull + k/n·(face − skull)` along the ray of angle `a`, slice `s`.
pub fn prisms_from_heightfields(face: &HeightField, skull: &HeightField, p: &ScanPrismParams) -> Result<PrismMesh> {
    p.validate()?;
    let same = face.n_phi == skull.n_phi
        && face.n_z == skull.n_z
        && face.phi0_rad == skull.phi0_rad
        && face.dphi_rad == skull.dphi_rad
        && face.z0_mm == skull.z0_mm
        && face.dz_mm == skull.dz_mm
        && face.axis_xy_mm == skull.axis_xy_mm;
    if !same {
        return Err(Error::invalid(
            "face and skull height fields must share one (φ, z) grid; take both from one RangeScan",
        ));
    }
    let (na, nz, nl) = (face.n_phi, face.n_z, p.n_layers);
    if p.mirror_diagonals && na % 2 == 0 {
        return Err(Error::invalid(format!(
            "mirror_diagonals needs an odd number of scan angles (φ = 0 on a grid column, an even number of cells); got n_phi = {na}"
        )));
    }
    let ok = |a: usize, s: usize| {
        let (f, b) = (face.r(a, s), skull.r(a, s));
        f.is_finite() && b.is_finite() && f - b >= p.min_thickness_mm
    };
    let mut id = vec![u32::MAX; na * nz];
    let mut nodes = vec![];
    let mut cells = vec![];
    for s in 0..nz.saturating_sub(1) {
        for a in 0..na.saturating_sub(1) {
            if ok(a, s) && ok(a + 1, s) && ok(a, s + 1) && ok(a + 1, s + 1) {
                cells.push((a, s));
            }
        }
    }
    for &(a, s) in &cells {
        for (aa, ss) in [(a, s), (a + 1, s), (a, s + 1), (a + 1, s + 1)] {
            let g = aa + na * ss;
            if id[g] == u32::MAX {
                id[g] = (nodes.len() / (nl + 1)) as u32;
                let (f, b) = (face.r(aa, ss), skull.r(aa, ss));
                for k in 0..=nl {
                    let r = b + (f - b) * k as f64 / nl as f64;
                    nodes.push(face.point(face.phi(aa), face.z(ss), r));
                }
            }
        }
    }
    if cells.is_empty() {
        return Err(Error::invalid(format!(
            "no grid cell has tissue thicker than {} mm between skull and skin",
            p.min_thickness_mm
        )));
    }
    let node = |a: usize, s: usize, k: usize| id[a + na * s] * (nl as u32 + 1) + k as u32;
    let mut prisms = Vec::with_capacity(cells.len() * 2 * nl);
    for &(a, s) in &cells {
        // Counter-clockwise in (φ, z) seen from outside, as in `heightfield_to_mesh`; the
        // anti-diagonal split is the mirror image of the main one.
        let anti = p.mirror_diagonals && 2 * a >= na - 1;
        let tris = if anti {
            [[(a, s), (a + 1, s), (a, s + 1)], [(a + 1, s), (a + 1, s + 1), (a, s + 1)]]
        } else {
            [[(a, s), (a + 1, s), (a + 1, s + 1)], [(a, s), (a + 1, s + 1), (a, s + 1)]]
        };
        for tri in tris {
            for k in 0..nl {
                let b = tri.map(|(x, y)| node(x, y, k));
                let t = tri.map(|(x, y)| node(x, y, k + 1));
                prisms.push([b[0], b[1], b[2], t[0], t[1], t[2]]);
            }
        }
    }
    let n = prisms.len();
    let mesh = PrismMesh {
        nodes,
        prisms,
        youngs_modulus_pa: vec![p.youngs_modulus_pa; n],
        poisson_ratio: vec![p.poisson_ratio; n],
    };
    mesh.validate()?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Volume, VoxelData};

    fn rings(r_skull: f64, r_face: f64) -> (HeightField, HeightField) {
        let hf = |r: f64| HeightField {
            n_phi: 20,
            n_z: 6,
            phi0_rad: -1.0,
            dphi_rad: 0.1,
            z0_mm: -10.0,
            dz_mm: 4.0,
            axis_xy_mm: [0.0, 0.0],
            r_mm: vec![r; 120],
        };
        (hf(r_face), hf(r_skull))
    }

    #[test]
    fn prisms_fill_the_tissue_between_skull_and_skin_in_layers() {
        let (face, skull) = rings(60.0, 72.0);
        let m =
            prisms_from_heightfields(&face, &skull, &ScanPrismParams { n_layers: 3, ..Default::default() }).unwrap();
        assert_eq!(m.prisms.len(), 19 * 5 * 2 * 3);
        assert_eq!(m.nodes.len(), 20 * 6 * 4);
        let radii: Vec<f64> = m.nodes.iter().map(|p| p[0].hypot(p[1])).collect();
        for r in radii {
            assert!([60.0, 64.0, 68.0, 72.0].iter().any(|l| (r - l).abs() < 1e-9), "node at r = {r}");
        }
    }

    #[test]
    fn mirrored_diagonals_make_the_mesh_its_own_mirror_image() {
        // A grid symmetric about φ = 0 (odd n_phi) with a radius that is not: the mesh's prisms,
        // mirrored x → −x, are the prisms of the mesh built on the mirrored radii.
        let hf = |f: &dyn Fn(usize, usize) -> f64| HeightField {
            n_phi: 9,
            n_z: 4,
            phi0_rad: -0.8,
            dphi_rad: 0.2,
            z0_mm: 0.0,
            dz_mm: 5.0,
            axis_xy_mm: [0.0, 0.0],
            r_mm: (0..36).map(|i| f(i % 9, i / 9)).collect(),
        };
        let skull = hf(&|a, s| 60.0 + 0.3 * a as f64 + 0.1 * s as f64);
        let face = hf(&|a, s| 72.0 + 0.2 * (a * s) as f64);
        let flip = |h: &HeightField| HeightField {
            r_mm: (0..36).map(|i| h.r_mm[(8 - i % 9) + 9 * (i / 9)]).collect(),
            ..h.clone()
        };
        let p = ScanPrismParams { n_layers: 1, mirror_diagonals: true, ..Default::default() };
        let m = prisms_from_heightfields(&face, &skull, &p).unwrap();
        let mm = prisms_from_heightfields(&flip(&face), &flip(&skull), &p).unwrap();
        let key = |x: [f64; 3]| [(x[0] * 1e6).round() as i64, (x[1] * 1e6).round() as i64, (x[2] * 1e6).round() as i64];
        let prism_set = |m: &PrismMesh, sign: f64| {
            let mut v: Vec<Vec<[i64; 3]>> = m
                .prisms
                .iter()
                .map(|pr| {
                    let mut c: Vec<[i64; 3]> =
                        pr.iter().map(|&n| m.nodes[n as usize]).map(|x| key([sign * x[0], x[1], x[2]])).collect();
                    c.sort_unstable();
                    c
                })
                .collect();
            v.sort_unstable();
            v
        };
        assert_eq!(prism_set(&m, -1.0), prism_set(&mm, 1.0));
        // With one diagonal direction the mirror image is a different mesh.
        let p1 = ScanPrismParams { mirror_diagonals: false, ..p.clone() };
        let (a, b) = (
            prisms_from_heightfields(&face, &skull, &p1).unwrap(),
            prisms_from_heightfields(&flip(&face), &flip(&skull), &p1).unwrap(),
        );
        assert_ne!(prism_set(&a, -1.0), prism_set(&b, 1.0));
        let even = HeightField { n_phi: 4, r_mm: vec![70.0; 16], ..face.clone() };
        let e = prisms_from_heightfields(&even, &HeightField { r_mm: vec![60.0; 16], ..even.clone() }, &p).unwrap_err();
        assert!(e.to_string().contains("odd number of scan angles"), "{e}");
    }

    #[test]
    fn thin_or_missing_tissue_is_left_out_and_mismatched_grids_are_refused() {
        let (face, mut skull) = rings(60.0, 72.0);
        skull.r_mm[0] = 71.5; // 0.5 mm of tissue at one corner
        skull.r_mm[50] = f64::NAN;
        let m =
            prisms_from_heightfields(&face, &skull, &ScanPrismParams { n_layers: 1, ..Default::default() }).unwrap();
        assert_eq!(m.prisms.len(), (19 * 5 - 1 - 4) * 2);
        let mut other = skull.clone();
        other.dz_mm = 3.0;
        assert!(prisms_from_heightfields(&face, &other, &ScanPrismParams::default()).is_err());
    }

    #[test]
    fn materials_average_the_soft_samples_and_skip_rigid_voxels() {
        let (face, skull) = rings(60.0, 72.0);
        let mut m =
            prisms_from_heightfields(&face, &skull, &ScanPrismParams { n_layers: 1, ..Default::default() }).unwrap();
        // E = 100 Pa where y < −50 (in front), 0 (rigid) elsewhere; ν = 0.4 everywhere.
        let dims = [80, 80, 20];
        let vol = |f: &dyn Fn([f64; 3]) -> f32| {
            let mut d = vec![0f32; dims[0] * dims[1] * dims[2]];
            for k in 0..dims[2] {
                for j in 0..dims[1] {
                    for i in 0..dims[0] {
                        let p = [-80.0 + 2.0 * i as f64, -80.0 + 2.0 * j as f64, -20.0 + 2.0 * k as f64];
                        d[i + dims[0] * (j + dims[1] * k)] = f(p);
                    }
                }
            }
            Volume { dims, spacing_mm: [2.0; 3], origin_mm: [-80.0, -80.0, -20.0], data: VoxelData::F32(d) }
        };
        let e = vol(&|p| if p[1] < -50.0 { 100.0 } else { 0.0 });
        let nu = vol(&|_| 0.4);
        let stats = scan_convert_materials(&mut m, &e, &nu).unwrap();
        // Prisms are ≈ 6 × 4 × 12 mm, every one holds 2 mm voxel centres.
        assert_eq!((stats.prisms_by_samples, stats.measured() + stats.prisms_unchanged), (0, m.prisms.len()));
        assert!(stats.voxels_soft > 0 && stats.voxels_soft < stats.voxels_inside);
        let (mut front, mut back) = (0, 0);
        for (k, pr) in m.prisms.iter().enumerate() {
            let ys: Vec<f64> = pr.iter().map(|&n| m.nodes[n as usize][1]).collect();
            let (ey, nuy) = (m.youngs_modulus_pa[k], m.poisson_ratio[k]);
            // Soft voxels all hold exactly E = 100, ν = 0.4; rigid ones are skipped, not averaged in.
            assert!(
                (ey == 100.0 && (nuy - 0.4).abs() < 1e-7) || (ey == 3000.0 && nuy == 0.45),
                "prism {k}: {ey} {nuy}"
            );
            if ys.iter().all(|&y| y < -52.0) {
                assert_eq!(ey, 100.0, "prism {k} lies in the soft region");
                front += 1;
            }
            if ys.iter().all(|&y| y > -50.0) {
                assert_eq!(ey, 3000.0, "prism {k} lies in the rigid region and keeps its value");
                back += 1;
            }
        }
        assert!(front > 0 && back > 0);
        assert_eq!(average_materials(&mut m.clone(), &e, &nu).unwrap(), stats.measured());
    }
}
