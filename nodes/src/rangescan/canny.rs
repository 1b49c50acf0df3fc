//! Canny edge detection on one f64 image (J. Canny, "A computational approach to edge
//! detection", IEEE PAMI 8(6), 1986).

/// Canny edges of `image` (`width × height`, x fastest, pixel spacing `spacing_mm` (x, y)).
///
/// Steps: separable Gaussian smoothing with `sigma_px` (replicated border; 0 = none), Sobel
/// gradients in intensity-per-mm, non-maximum suppression along the gradient direction
/// (neighbour chosen among the 8 by physical direction), and hysteresis: pixels with
/// |∇| ≥ `high` seed edges that grow through 8-connected pixels with |∇| ≥ `low`.
/// Returns one flag per pixel, same layout.
///
/// # Panics
/// If `image.len() != width * height`.
#[track_caller]
pub fn canny_edges(
    image: &[f64],
    width: usize,
    height: usize,
    spacing_mm: [f64; 2],
    sigma_px: f64,
    low: f64,
    high: f64,
) -> Vec<bool> {
    assert_eq!(image.len(), width * height, "canny_edges: image size must be width * height");
    let (w, h) = (width, height);
    if w == 0 || h == 0 {
        return vec![];
    }
    let at = |img: &[f64], x: isize, y: isize| {
        img[x.clamp(0, w as isize - 1) as usize + w * y.clamp(0, h as isize - 1) as usize]
    };
    // Gaussian.
    let smooth = if sigma_px > 0.0 {
        let r = (3.0 * sigma_px).ceil() as isize;
        let k: Vec<f64> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * sigma_px * sigma_px)).exp()).collect();
        let s: f64 = k.iter().sum();
        let k: Vec<f64> = k.iter().map(|v| v / s).collect();
        let mut tmp = vec![0.0; w * h];
        for y in 0..h as isize {
            for x in 0..w as isize {
                tmp[x as usize + w * y as usize] = (-r..=r).map(|i| k[(i + r) as usize] * at(image, x + i, y)).sum();
            }
        }
        let mut out = vec![0.0; w * h];
        for y in 0..h as isize {
            for x in 0..w as isize {
                out[x as usize + w * y as usize] = (-r..=r).map(|i| k[(i + r) as usize] * at(&tmp, x, y + i)).sum();
            }
        }
        out
    } else {
        image.to_vec()
    };
    // Sobel (normalised to a derivative per pixel, then per mm).
    let mut gx = vec![0.0; w * h];
    let mut gy = vec![0.0; w * h];
    let mut mag = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let p = |dx: isize, dy: isize| at(&smooth, x + dx, y + dy);
            let sx = (p(1, -1) + 2.0 * p(1, 0) + p(1, 1) - p(-1, -1) - 2.0 * p(-1, 0) - p(-1, 1)) / 8.0;
            let sy = (p(-1, 1) + 2.0 * p(0, 1) + p(1, 1) - p(-1, -1) - 2.0 * p(0, -1) - p(1, -1)) / 8.0;
            let i = x as usize + w * y as usize;
            gx[i] = sx / spacing_mm[0];
            gy[i] = sy / spacing_mm[1];
            mag[i] = gx[i].hypot(gy[i]);
        }
    }
    // Non-maximum suppression.
    let steps: [(isize, isize); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];
    let mut nms = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let i = x as usize + w * y as usize;
            let m = mag[i];
            if m < low {
                continue;
            }
            // Neighbour step best aligned with the gradient in physical space.
            let (mut best, mut bc) = ((1, 0), -1.0);
            for &(dx, dy) in &steps {
                let (px, py) = (dx as f64 * spacing_mm[0], dy as f64 * spacing_mm[1]);
                let c = (px * gx[i] + py * gy[i]).abs() / (px.hypot(py) * m);
                if c > bc {
                    bc = c;
                    best = (dx, dy);
                }
            }
            let inside = |xx: isize, yy: isize| xx >= 0 && yy >= 0 && xx < w as isize && yy < h as isize;
            let nb = |s: isize| {
                let (xx, yy) = (x + s * best.0, y + s * best.1);
                if inside(xx, yy) {
                    mag[xx as usize + w * yy as usize]
                } else {
                    0.0
                }
            };
            // Strict on one side so a two-pixel plateau keeps one pixel.
            if m > nb(-1) && m >= nb(1) {
                nms[i] = m;
            }
        }
    }
    // Hysteresis.
    let mut edge = vec![false; w * h];
    let mut stack: Vec<usize> = (0..w * h).filter(|&i| nms[i] >= high).collect();
    for &i in &stack {
        edge[i] = true;
    }
    while let Some(i) = stack.pop() {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (xx, yy) = (x + dx, y + dy);
                if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let j = xx as usize + w * yy as usize;
                if !edge[j] && nms[j] >= low {
                    edge[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    edge
}
