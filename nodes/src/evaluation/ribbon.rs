//! Profile lines as a coloured ribbon mesh, so any mesh viewer (Rerun included) shows them.

use super::profile::Polyline;
use crate::TriMesh;

/// One quad (two triangles) per polyline segment, `width_mm` wide across the cutting plane
/// (along its unit `normal`, centred on the line), with each set's vertex colour; loops get
/// their closing segment. Empty sets give an empty mesh.
pub fn profile_ribbons(sets: &[(&[Polyline], [u8; 3])], normal: [f64; 3], width_mm: f64) -> TriMesh {
    let len = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
    let h = 0.5 * width_mm / if len > 0.0 { len } else { 1.0 };
    let off = normal.map(|x| x * h);
    let (mut pos, mut tris, mut colors) = (vec![], vec![], vec![]);
    for (lines, color) in sets {
        for l in lines.iter() {
            let n = l.points.len();
            let segs = if l.closed && n > 2 { n } else { n.saturating_sub(1) };
            for k in 0..segs {
                let (a, b) = (l.points[k], l.points[(k + 1) % n]);
                let base = pos.len() as u32;
                for p in [a, b] {
                    pos.push([p[0] - off[0], p[1] - off[1], p[2] - off[2]]);
                    pos.push([p[0] + off[0], p[1] + off[1], p[2] + off[2]]);
                    colors.extend([*color; 2]);
                }
                tris.push([base, base + 2, base + 3]);
                tris.push([base, base + 3, base + 1]);
            }
        }
    }
    let mut m = TriMesh::new(pos, tris);
    m.colors = Some(colors);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ribbons_have_two_triangles_per_segment_and_the_set_colour() {
        let open = Polyline { points: vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0]], closed: false };
        let ring = Polyline { points: vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0]], closed: true };
        let (a, b) = ([open], [ring]);
        let m = profile_ribbons(&[(&a, [1, 2, 3]), (&b, [9, 9, 9])], [2.0, 0.0, 0.0], 0.5);
        assert_eq!(m.n_triangles(), 2 * (2 + 3));
        assert_eq!(m.n_vertices(), 4 * 5);
        let c = m.colors.as_ref().unwrap();
        assert_eq!((c[0], c[8]), ([1, 2, 3], [9, 9, 9]));
        // Width across the plane, 0.25 mm each side.
        assert_eq!((m.positions[0][0], m.positions[1][0]), (-0.25, 0.25));
    }
}
