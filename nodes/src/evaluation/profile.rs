//! Profile lines: plane sections of meshes, chained into polylines, and their plot
//! (THESIS §20.3, thesis §8.1.1, Fig. 8.1a).

use super::font;
use crate::decl::{Declared, Field};
use crate::error::{Error, Result};
use crate::TriMesh;
use image::{Rgb, RgbImage};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::PathBuf;

/// A cutting plane through `point_mm` with normal `normal` (any length but zero).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Plane {
    /// A point on the plane, mm (LPS).
    pub point_mm: [f64; 3],
    /// The normal (normalised on use).
    pub normal: [f64; 3],
}

impl Default for Plane {
    /// The mid-sagittal plane x = 0 of an LPS volume centred on the origin (the phantom's).
    fn default() -> Self {
        Self { point_mm: [0.0; 3], normal: [1.0, 0.0, 0.0] }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalise(a: [f64; 3]) -> Option<[f64; 3]> {
    let l = dot(a, a).sqrt();
    (l.is_finite() && l > 1e-12).then(|| a.map(|x| x / l))
}

impl Plane {
    /// The point must be finite and the normal finite and non-zero.
    pub fn validate(&self) -> Result<()> {
        self.unit_normal().map(|_| ())
    }
    /// The unit normal.
    pub fn unit_normal(&self) -> Result<[f64; 3]> {
        if !self.point_mm.iter().all(|x| x.is_finite()) {
            return Err(Error::invalid(format!("plane point {:?} mm is not finite", self.point_mm)));
        }
        normalise(self.normal)
            .ok_or_else(|| Error::invalid(format!("plane normal {:?} must be finite and non-zero", self.normal)))
    }
    /// Signed distance of `p` (mm) along the unit normal.
    pub fn signed_distance(&self, p: [f64; 3]) -> Result<f64> {
        let n = self.unit_normal()?;
        Ok(dot([p[0] - self.point_mm[0], p[1] - self.point_mm[1], p[2] - self.point_mm[2]], n))
    }
    /// In-plane axes (h, v) of the plot: v is +z projected onto the plane (−y if the plane is
    /// axial), h = v × n. For the mid-sagittal plane (n = +x) h = +y, so anterior (−y) is on the
    /// left and superior up.
    pub fn basis(&self) -> Result<([f64; 3], [f64; 3])> {
        let n = self.unit_normal()?;
        let up = |a: [f64; 3]| {
            let k = dot(a, n);
            normalise([a[0] - k * n[0], a[1] - k * n[1], a[2] - k * n[2]])
        };
        let v = up([0.0, 0.0, 1.0]).filter(|_| n[2].abs() < 1.0 - 1e-9).or_else(|| up([0.0, -1.0, 0.0]));
        let v = v.ok_or_else(|| Error::invalid("plane basis is degenerate"))?;
        Ok((cross(v, n), v))
    }
}

/// An ordered chain of section points; `closed` when the last point joins the first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Polyline {
    /// Points in order, mm.
    pub points: Vec<[f64; 3]>,
    /// Whether the chain is a loop (the closing segment is implied, not repeated).
    pub closed: bool,
}

impl Polyline {
    /// Total length in mm, including the closing segment of a loop.
    pub fn length_mm(&self) -> f64 {
        let d =
            |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        let open: f64 = self.points.windows(2).map(|w| d(w[0], w[1])).sum();
        match (self.closed, self.points.first(), self.points.last()) {
            (true, Some(&a), Some(&b)) => open + d(b, a),
            _ => open,
        }
    }
}

/// Intersects `mesh` with `plane` (§20.3): per triangle, the signed vertex distances; each edge
/// whose endpoints lie on different sides gets the linearly interpolated crossing point, shared
/// by the two triangles of that edge; the segments are chained into polylines, longest first.
/// A vertex on the plane (to 1e-10 of the mesh size) counts as being on the positive side, so
/// every crossed triangle yields exactly one segment and sections through vertices, or along an
/// unwelded seam, stay connected.
///
/// Errors: an invalid plane, or a plane that misses the mesh (the error gives the range of
/// signed distances).
pub fn plane_section(mesh: &TriMesh, plane: &Plane) -> Result<Vec<Polyline>> {
    let n = plane.unit_normal()?;
    let d: Vec<f64> = mesh
        .positions
        .iter()
        .map(|p| dot([p[0] - plane.point_mm[0], p[1] - plane.point_mm[1], p[2] - plane.point_mm[2]], n))
        .collect();
    // Distances at rounding level count as exactly on the plane, so coincident duplicate
    // vertices (the unwelded seam of a full-circle height-field mesh) fall on one side together.
    let eps = 1e-10 * mesh.bounds().map_or(0.0, |(lo, hi)| dist2(lo, hi).sqrt());
    let d: Vec<f64> = d.into_iter().map(|x| if x.abs() <= eps { 0.0 } else { x }).collect();
    let mut node_of: HashMap<(u32, u32), usize> = HashMap::new();
    let mut points: Vec<[f64; 3]> = vec![];
    let mut segments: Vec<[usize; 2]> = vec![];
    let nv = mesh.positions.len() as u32;
    for t in &mesh.triangles {
        if t.iter().any(|&i| i >= nv) {
            return Err(Error::invalid(format!("triangle {t:?} indexes past the {nv} vertices")));
        }
        let mut ends = [usize::MAX; 2];
        let mut k = 0;
        for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (di, dj) = (d[i as usize], d[j as usize]);
            if (di >= 0.0) == (dj >= 0.0) || k == 2 {
                continue;
            }
            let key = (i.min(j), i.max(j));
            let id = *node_of.entry(key).or_insert_with(|| {
                let (a, b) = (key.0 as usize, key.1 as usize);
                let s = d[a] / (d[a] - d[b]);
                let (p, q) = (mesh.positions[a], mesh.positions[b]);
                points.push([p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), p[2] + s * (q[2] - p[2])]);
                points.len() - 1
            });
            ends[k] = id;
            k += 1;
        }
        if k == 2 && ends[0] != ends[1] {
            segments.push(ends);
        }
    }
    if segments.is_empty() {
        let (lo, hi) = d.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        return Err(Error::invalid(if d.is_empty() || mesh.triangles.is_empty() {
            "the mesh is empty, so the plane cannot cut it".to_string()
        } else {
            format!(
                "the plane through {:?} mm with normal {:?} misses the mesh: its signed vertex distances span [{lo:.3}, {hi:.3}] mm",
                plane.point_mm, plane.normal
            )
        }));
    }
    Ok(chain(&points, &segments))
}

/// Chains segments between point ids into polylines: open chains from their odd-degree ends
/// first, then loops; consecutive duplicate points (sections through a vertex) are merged.
fn chain(points: &[[f64; 3]], segments: &[[usize; 2]]) -> Vec<Polyline> {
    let mut adj: Vec<Vec<usize>> = vec![vec![]; points.len()];
    for (k, s) in segments.iter().enumerate() {
        adj[s[0]].push(k);
        adj[s[1]].push(k);
    }
    let mut used = vec![false; segments.len()];
    let mut next = vec![0usize; points.len()];
    let odd: Vec<usize> = (0..points.len()).filter(|&i| adj[i].len() % 2 == 1).collect();
    let rest = 0..points.len();
    let mut out = vec![];
    for start in odd.into_iter().chain(rest) {
        loop {
            let mut ids = vec![start];
            let mut cur = start;
            while let Some(seg) = {
                while next[cur] < adj[cur].len() && used[adj[cur][next[cur]]] {
                    next[cur] += 1;
                }
                adj[cur].get(next[cur]).copied()
            } {
                used[seg] = true;
                let s = segments[seg];
                cur = if s[0] == cur { s[1] } else { s[0] };
                ids.push(cur);
            }
            if ids.len() < 2 {
                break;
            }
            let closed = ids.len() > 3 && ids.first() == ids.last();
            if closed {
                ids.pop();
            }
            let mut pts: Vec<[f64; 3]> = vec![];
            for &i in &ids {
                let p = points[i];
                if pts.last().is_none_or(|q: &[f64; 3]| dist2(*q, p) > 1e-18) {
                    pts.push(p);
                }
            }
            if closed && pts.len() > 1 && dist2(pts[0], *pts.last().expect("non-empty")) <= 1e-18 {
                pts.pop();
            }
            out.push(Polyline { points: pts, closed });
        }
    }
    out.sort_by(|a, b| b.length_mm().total_cmp(&a.length_mm()));
    out
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// One mesh's profile in a plot.
#[derive(Clone, Debug)]
pub struct ProfileSet<'a> {
    /// Legend text (upper-case letters, digits and a little punctuation are drawn).
    pub label: String,
    /// Line colour.
    pub color: [u8; 3],
    /// Its polylines.
    pub lines: &'a [Polyline],
}

/// Parameters of [`plot_profiles`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProfilePlotParams {
    /// Image width in pixels; the height follows from the equal aspect. Default 800.
    pub width_px: u32,
    /// Line width in pixels. Default 2.
    pub line_px: f64,
    /// The plot area is at most this many times as high as wide. Default 1.5.
    pub max_aspect: f64,
}

impl Default for ProfilePlotParams {
    fn default() -> Self {
        Self { width_px: 800, line_px: 2.0, max_aspect: 1.5 }
    }
}

impl ProfilePlotParams {
    /// Width 200..=8192 px, line 0.5..=20 px, aspect 0.1..=10.
    pub fn validate(&self) -> Result<()> {
        if !(200..=8192).contains(&self.width_px) {
            return Err(Error::invalid(format!("width_px {} must be in 200..=8192", self.width_px)));
        }
        if !(0.5..=20.0).contains(&self.line_px) {
            return Err(Error::invalid(format!("line_px {} must be in 0.5..=20", self.line_px)));
        }
        if !(0.1..=10.0).contains(&self.max_aspect) {
            return Err(Error::invalid(format!("max_aspect {} must be in 0.1..=10", self.max_aspect)));
        }
        Ok(())
    }
}

/// Parameters of the profile-lines picture: the cutting plane, the PNG, a legend text per input
/// (a, b, c) and the image width (the other [`ProfilePlotParams`] keep their defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileLinesParams {
    /// A point on the plane, mm (LPS).
    pub point_mm: [f64; 3],
    /// The plane normal (any non-zero length).
    pub normal: [f64; 3],
    /// The PNG written.
    pub path: PathBuf,
    /// Legend text per input a, b, c.
    pub labels: Vec<String>,
    /// Image width in pixels; the height follows from the equal aspect.
    pub width_px: u32,
}

impl Default for ProfileLinesParams {
    fn default() -> Self {
        let plane = Plane::default();
        Self {
            point_mm: plane.point_mm,
            normal: plane.normal,
            path: PathBuf::from("out/profiles.png"),
            labels: ["pre-op", "predicted", "post-op"].map(String::from).to_vec(),
            width_px: ProfilePlotParams::default().width_px,
        }
    }
}

impl ProfileLinesParams {
    /// The cutting plane.
    pub fn plane(&self) -> Plane {
        Plane { point_mm: self.point_mm, normal: self.normal }
    }
    /// The plot parameters: this width, the other defaults.
    pub fn plot(&self) -> ProfilePlotParams {
        ProfilePlotParams { width_px: self.width_px, ..Default::default() }
    }
}

impl Declared for ProfileLinesParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::floats("point_mm", 3, -1e4, 1e4, "mm", "a point on the plane (LPS)"),
            Field::floats("normal", 3, -1e3, 1e3, "", "plane normal (any non-zero length; (1, 0, 0) = sagittal)"),
            Field::out_file("path", "output PNG"),
            Field::strs("labels", "legend text per input a, b, c"),
            Field::int("width_px", 200, 8192, "px", "image width (height from the equal aspect)"),
        ]
    }
    /// A non-zero normal and at most three labels.
    fn validate(&self) -> Result<()> {
        if self.normal.iter().all(|x| *x == 0.0) {
            return Err(Error::invalid("`normal`: the plane normal must not be zero"));
        }
        if self.labels.len() > 3 {
            return Err(Error::invalid(format!("`labels`: {} labels for 3 inputs", self.labels.len())));
        }
        Ok(())
    }
}

/// A "nice" tick step (1, 2 or 5 × 10^k) near `raw`.
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// Name of an in-plane axis: "Y", "-Z", ... when it is a coordinate axis, else `fallback`.
fn axis_name(a: [f64; 3], fallback: &str) -> String {
    for (k, name) in ["X", "Y", "Z"].iter().enumerate() {
        if (a[k].abs() - 1.0).abs() < 1e-9 {
            return if a[k] > 0.0 { name.to_string() } else { format!("-{name}") };
        }
    }
    fallback.to_string()
}

/// Stamps a disc of radius `r` px centred at (x, y).
fn stamp(img: &mut RgbImage, x: f64, y: f64, r: f64, color: [u8; 3]) {
    let (x0, x1) = ((x - r).floor().max(0.0) as i64, (x + r).ceil() as i64);
    let (y0, y1) = ((y - r).floor().max(0.0) as i64, (y + r).ceil() as i64);
    for py in y0..=y1.min(img.height() as i64 - 1) {
        for px in x0..=x1.min(img.width() as i64 - 1) {
            let (dx, dy) = (px as f64 + 0.5 - x, py as f64 + 0.5 - y);
            if dx * dx + dy * dy <= r * r {
                img.put_pixel(px as u32, py as u32, Rgb(color));
            }
        }
    }
}

/// Draws a line of width `w` px by stamping discs every half pixel.
fn draw_line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), w: f64, color: [u8; 3]) {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let n = (len / 0.5).ceil().max(1.0) as usize;
    let r = (0.5 * w).max(0.5);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        stamp(img, a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), r, color);
    }
}

/// Axis-parallel 1-px line (grid, frame, ticks).
fn hline(img: &mut RgbImage, x0: i64, x1: i64, y: i64, color: [u8; 3]) {
    if y < 0 || y >= img.height() as i64 {
        return;
    }
    for x in x0.max(0)..=x1.min(img.width() as i64 - 1) {
        img.put_pixel(x as u32, y as u32, Rgb(color));
    }
}

fn vline(img: &mut RgbImage, x: i64, y0: i64, y1: i64, color: [u8; 3]) {
    if x < 0 || x >= img.width() as i64 {
        return;
    }
    for y in y0.max(0)..=y1.min(img.height() as i64 - 1) {
        img.put_pixel(x as u32, y as u32, Rgb(color));
    }
}

/// Plots profile lines in the plane's (h, v) coordinates ([`Plane::basis`]; for the
/// mid-sagittal plane y to the right, anterior on the left, z up), with equal aspect, a mm
/// grid with tick labels, axis names and a legend, on white. Coordinates are the LPS
/// coordinates along h and v, so for the default plane the ticks read y and z in mm.
pub fn plot_profiles(sets: &[ProfileSet<'_>], plane: &Plane, p: &ProfilePlotParams) -> Result<RgbImage> {
    p.validate()?;
    let (h, v) = plane.basis()?;
    let proj = |q: [f64; 3]| (dot(q, h), dot(q, v));
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in sets.iter().flat_map(|s| s.lines.iter()).flat_map(|l| l.points.iter()) {
        let (a, b) = proj(*q);
        lo = [lo[0].min(a), lo[1].min(b)];
        hi = [hi[0].max(a), hi[1].max(b)];
    }
    if !lo[0].is_finite() {
        return Err(Error::invalid("no profile line to plot"));
    }
    let pad = 0.04 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
    let (lo, hi) = ([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]);
    let (rh, rv) = (hi[0] - lo[0], hi[1] - lo[1]);
    let scale_txt = 2u32;
    let (left, right, top, bottom) = (80.0, 24.0, 26.0 + 3.0 * font::text_height(scale_txt) as f64, 60.0);
    let w = p.width_px as f64;
    let plot_w_max = w - left - right;
    let scale = (plot_w_max / rh).min(p.max_aspect * plot_w_max / rv);
    let (plot_w, plot_h) = (rh * scale, rv * scale);
    let x0 = left + 0.5 * (plot_w_max - plot_w);
    let height = (top + plot_h + bottom).ceil() as u32;
    let mut img = RgbImage::from_pixel(p.width_px, height, Rgb([255, 255, 255]));
    let to_px = |(a, b): (f64, f64)| (x0 + (a - lo[0]) * scale, top + (hi[1] - b) * scale);
    let (grid, ink) = ([225, 225, 225], [40, 40, 40]);
    let step = nice_step(rh.max(rv) / 8.0);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let (bx0, bx1, by0, by1) =
        (x0.round() as i64, (x0 + plot_w).round() as i64, top.round() as i64, (top + plot_h).round() as i64);
    let th = font::text_height(scale_txt) as i64;
    let mut k = (lo[0] / step).ceil() as i64;
    while k as f64 * step <= hi[0] {
        let x = to_px((k as f64 * step, 0.0)).0.round() as i64;
        vline(&mut img, x, by0, by1, grid);
        vline(&mut img, x, by1, by1 + 5, ink);
        let label = format!("{:.*}", decimals, k as f64 * step);
        let tw = font::text_width(&label, scale_txt) as i64;
        font::draw_text(&mut img, x - tw / 2, by1 + 9, &label, scale_txt, ink);
        k += 1;
    }
    let mut k = (lo[1] / step).ceil() as i64;
    while k as f64 * step <= hi[1] {
        let y = to_px((0.0, k as f64 * step)).1.round() as i64;
        hline(&mut img, bx0, bx1, y, grid);
        hline(&mut img, bx0 - 5, bx0, y, ink);
        let label = format!("{:.*}", decimals, k as f64 * step);
        let tw = font::text_width(&label, scale_txt) as i64;
        font::draw_text(&mut img, bx0 - 9 - tw, y - th / 2, &label, scale_txt, ink);
        k += 1;
    }
    hline(&mut img, bx0, bx1, by0, ink);
    hline(&mut img, bx0, bx1, by1, ink);
    vline(&mut img, bx0, by0, by1, ink);
    vline(&mut img, bx1, by0, by1, ink);
    let hname = format!("{} (MM)", axis_name(h, "H"));
    let vname = format!("{} (MM)", axis_name(v, "V"));
    let tw = font::text_width(&hname, scale_txt) as i64;
    font::draw_text(&mut img, (bx0 + bx1) / 2 - tw / 2, by1 + 14 + th, &hname, scale_txt, ink);
    font::draw_text(&mut img, 8, by0 - th - 6, &vname, scale_txt, ink);
    // Legend along the top.
    let mut lx = bx0 + font::text_width(&vname, scale_txt) as i64 + 24;
    for s in sets {
        let ly = 10 + th / 2;
        draw_line(&mut img, (lx as f64, ly as f64), (lx as f64 + 24.0, ly as f64), p.line_px, s.color);
        font::draw_text(&mut img, lx + 30, 10, &s.label, scale_txt, ink);
        lx += 30 + font::text_width(&s.label, scale_txt) as i64 + 24;
    }
    for s in sets {
        for l in s.lines {
            let px: Vec<(f64, f64)> = l.points.iter().map(|q| to_px(proj(*q))).collect();
            for w in px.windows(2) {
                draw_line(&mut img, w[0], w[1], p.line_px, s.color);
            }
            if let (true, Some(&a), Some(&b)) = (l.closed, px.first(), px.last()) {
                draw_line(&mut img, b, a, p.line_px, s.color);
            }
        }
    }
    Ok(img)
}
