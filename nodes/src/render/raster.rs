//! Triangle rasterisation: edge functions over each triangle's pixel bounding box, samples at
//! pixel centres, f32 z-buffer, Gouraud-interpolated shading and bilinear texture lookups.

use super::{Camera, RenderItem, RenderOptions, RgbImage};

/// Per-vertex data after projection and lighting.
struct Verts {
    /// Pixel x, pixel y, depth.
    xyz: Vec<[f32; 3]>,
    /// Lit colour (untextured) or (shade, u, v) (textured).
    attr: Vec<[f32; 3]>,
}

fn prepare(it: &RenderItem<'_>, cam: &Camera, opts: &RenderOptions) -> Verts {
    let m = it.mesh;
    let computed;
    let normals = match &m.normals {
        Some(n) => n,
        None => {
            computed = m.compute_normals();
            &computed
        }
    };
    let (_, _, d) = cam.view.axes();
    let base = it.color.map(|c| c as f32);
    let xyz = m.positions.iter().map(|p| cam.project(*p).map(|c| c as f32)).collect();
    let attr = (0..m.n_vertices())
        .map(|i| {
            let n = normals[i];
            let cos = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]).abs() as f32;
            let shade = opts.ambient + (1.0 - opts.ambient) * cos;
            match (it.texture, &m.uv, &m.colors) {
                (Some(_), Some(uv), _) => [shade, uv[i][0], uv[i][1]],
                (_, _, Some(c)) => c[i].map(|x| x as f32 * shade),
                _ => base.map(|x| x * shade),
            }
        })
        .collect();
    Verts { xyz, attr }
}

fn sample(tex: &RgbImage, shade: f32, u: f32, v: f32) -> [f32; 3] {
    let (w, h) = (tex.width() as usize, tex.height() as usize);
    let fx = (u.clamp(0.0, 1.0) * (w - 1) as f32).max(0.0);
    let fy = ((1.0 - v).clamp(0.0, 1.0) * (h - 1) as f32).max(0.0);
    let (x0, y0) = (fx as usize, fy as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
    let raw = tex.as_raw();
    let px = |x: usize, y: usize, k: usize| raw[(y * w + x) * 3 + k] as f32;
    std::array::from_fn(|k| {
        let top = px(x0, y0, k) * (1.0 - tx) + px(x1, y0, k) * tx;
        let bot = px(x0, y1, k) * (1.0 - tx) + px(x1, y1, k) * tx;
        (top * (1.0 - ty) + bot * ty) * shade
    })
}

/// Draws one item: every fragment nearer than `zbuf` replaces the depth and writes `out`.
fn draw(
    it: &RenderItem<'_>,
    cam: &Camera,
    w: usize,
    h: usize,
    opts: &RenderOptions,
    zbuf: &mut [f32],
    out: &mut [[f32; 3]],
) {
    let vs = prepare(it, cam, opts);
    let tex = it.texture.filter(|_| it.mesh.uv.is_some());
    let (wf, hf) = (w as f32, h as f32);
    for t in &it.mesh.triangles {
        let [i0, i1, i2] = t.map(|i| i as usize);
        let (mut a, b, mut c) = (vs.xyz[i0], vs.xyz[i1], vs.xyz[i2]);
        let (mut ia, mut ic) = (i0, i2);
        let mut area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-12 || !area.is_finite() {
            continue;
        }
        if area < 0.0 {
            std::mem::swap(&mut a, &mut c);
            std::mem::swap(&mut ia, &mut ic);
            area = -area;
        }
        let (xmin, xmax) = (a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0]));
        let (ymin, ymax) = (a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1]));
        if xmax < 0.0 || ymax < 0.0 || xmin >= wf || ymin >= hf {
            continue;
        }
        // Pixels whose centres (px + 0.5) can lie inside.
        let px0 = (xmin - 0.5).ceil().max(0.0) as usize;
        let px1 = ((xmax - 0.5).floor() as isize).min(w as isize - 1);
        let py0 = (ymin - 0.5).ceil().max(0.0) as usize;
        let py1 = ((ymax - 0.5).floor() as isize).min(h as isize - 1);
        if px1 < px0 as isize || py1 < py0 as isize {
            continue;
        }
        let (px1, py1) = (px1 as usize, py1 as usize);
        let inv = 1.0 / area;
        // Edge function of edge (p, q) at s: positive inside once `area` > 0; its x step is
        // −(q_y − p_y).
        let edge =
            |p: [f32; 3], q: [f32; 3], sx: f32, sy: f32| (q[0] - p[0]) * (sy - p[1]) - (q[1] - p[1]) * (sx - p[0]);
        let (aa, ab, ac) = (vs.attr[ia], vs.attr[i1], vs.attr[ic]);
        for py in py0..=py1 {
            let sy = py as f32 + 0.5;
            let sx0 = px0 as f32 + 0.5;
            // Barycentric weights of a, b, c: edges (b, c), (c, a), (a, b).
            let mut w0 = edge(b, c, sx0, sy);
            let mut w1 = edge(c, a, sx0, sy);
            let mut w2 = edge(a, b, sx0, sy);
            let (d0, d1, d2) = (-(c[1] - b[1]), -(a[1] - c[1]), -(b[1] - a[1]));
            let row = py * w;
            for px in px0..=px1 {
                if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                    let (l0, l1, l2) = (w0 * inv, w1 * inv, w2 * inv);
                    let z = l0 * a[2] + l1 * b[2] + l2 * c[2];
                    let k = row + px;
                    if z < zbuf[k] {
                        zbuf[k] = z;
                        let at: [f32; 3] = std::array::from_fn(|j| l0 * aa[j] + l1 * ab[j] + l2 * ac[j]);
                        out[k] = match tex {
                            Some(t) => sample(t, at[0], at[1], at[2]),
                            None => at,
                        };
                    }
                }
                w0 += d0;
                w1 += d1;
                w2 += d2;
            }
        }
    }
}

/// Renders the scene: opaque items into one z-buffer, then each transparent item's nearest
/// visible layer blended over it.
pub(super) fn render(scene: &[RenderItem<'_>], cam: &Camera, w: usize, h: usize, opts: &RenderOptions) -> RgbImage {
    let bg = opts.background.map(|c| c as f32);
    let mut color = vec![bg; w * h];
    let mut depth = vec![f32::INFINITY; w * h];
    for it in scene.iter().filter(|i| i.opacity >= 1.0) {
        draw(it, cam, w, h, opts, &mut depth, &mut color);
    }
    for it in scene.iter().filter(|i| i.opacity < 1.0 && i.opacity > 0.0) {
        let mut z = depth.clone();
        let mut layer = vec![[f32::NAN; 3]; w * h];
        draw(it, cam, w, h, opts, &mut z, &mut layer);
        let a = it.opacity;
        for (c, l) in color.iter_mut().zip(&layer) {
            if !l[0].is_nan() {
                *c = std::array::from_fn(|k| a * l[k] + (1.0 - a) * c[k]);
            }
        }
    }
    let mut img = RgbImage::new(w as u32, h as u32);
    for (dst, src) in img.as_mut().chunks_exact_mut(3).zip(&color) {
        for k in 0..3 {
            dst[k] = src[k].round().clamp(0.0, 255.0) as u8;
        }
    }
    img
}
