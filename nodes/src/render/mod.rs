//! A small software renderer for looking at results without a viewer: orthographic views of
//! triangle meshes with a z-buffer, headlight Lambert + ambient shading (two-sided, so open
//! scans and iso-surfaces of either orientation look right), per-item colour and opacity,
//! optional per-vertex colours and textures, and automatic framing.
//!
//! Views follow the clinical convention in LPS (+x patient left, +y posterior, +z superior):
//! - `front`: looks along +y at the face; the patient's right is on the viewer's left, so +x
//!   (patient left) is on the image right; +z up.
//! - `left`: the patient's left side (camera at +x looking along −x); the face (−y) is on the
//!   image left.
//! - `right`: the patient's right side (camera at −x looking along +x); the face is on the right.
//! - `top`: from above looking down (−z), the face (−y) at the top of the image; +x on the left.
//!
//! Opaque items are drawn first; each transparent item then contributes its nearest surface in
//! front of the opaque depth, blended with its opacity (one layer per item, in scene order).

mod params;
mod raster;

pub use self::params::{parse_hex_color, RenderPngParams, DEFAULT_COLORS, VIEW_NAMES};
pub use image::RgbImage;

use crate::{Error, Result, TriMesh};
use std::path::Path;

/// One mesh to draw and how.
#[derive(Clone, Copy, Debug)]
pub struct RenderItem<'a> {
    /// The mesh (mm).
    pub mesh: &'a TriMesh,
    /// Base colour (sRGB), used where the mesh has neither vertex colours nor a texture.
    pub color: [u8; 3],
    /// Opacity in [0, 1]; below 1 the item is blended over what lies behind it.
    pub opacity: f32,
    /// Texture sampled at the mesh's uv (OBJ convention: v = 0 is the image bottom).
    pub texture: Option<&'a RgbImage>,
}

impl<'a> RenderItem<'a> {
    /// An opaque item of one colour.
    pub fn new(mesh: &'a TriMesh, color: [u8; 3]) -> Self {
        Self { mesh, color, opacity: 1.0, texture: None }
    }
    /// The same item with another opacity.
    pub fn with_opacity(mut self, opacity: f32) -> Self {
        self.opacity = opacity;
        self
    }
    /// The same item with a texture.
    pub fn with_texture(mut self, texture: &'a RgbImage) -> Self {
        self.texture = Some(texture);
        self
    }
}

/// A named orthographic view direction (see the module docs for the conventions).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// From the front, looking along +y.
    Front,
    /// The patient's left side, looking along −x.
    Left,
    /// The patient's right side, looking along +x.
    Right,
    /// From above, looking along −z.
    Top,
}

impl View {
    /// All view names accepted by [`View::from_name`].
    pub const NAMES: [&'static str; 4] = ["front", "left", "right", "top"];

    /// Parses "front", "left", "right" or "top".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "front" => Ok(View::Front),
            "left" => Ok(View::Left),
            "right" => Ok(View::Right),
            "top" => Ok(View::Top),
            other => Err(Error::invalid(format!("unknown view `{other}`; use one of front, left, right, top"))),
        }
    }

    /// (image right, image up, viewing direction) as unit vectors in LPS.
    pub fn axes(self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        match self {
            View::Front => ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            View::Left => ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]),
            View::Right => ([0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
            View::Top => ([-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]),
        }
    }
}

/// Rendering options beyond the scene and view.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// Background colour.
    pub background: [u8; 3],
    /// Empty border around the framed scene, as a fraction of the image size on each side.
    pub margin: f64,
    /// Ambient light share in [0, 1]; the rest is headlight Lambert.
    pub ambient: f32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { background: [40, 42, 48], margin: 0.05, ambient: 0.25 }
    }
}

/// The orthographic camera: pixel = (dot(p, right) · scale + offset_x, −dot(p, up) · scale + offset_y).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// The view.
    pub view: View,
    /// Pixels per mm.
    pub scale_px_per_mm: f64,
    /// Pixel x of the world origin.
    pub offset_x: f64,
    /// Pixel y of the world origin.
    pub offset_y: f64,
}

impl Camera {
    /// Frames the union bounding box of `scene` in a `width_px × height_px` image with `margin`.
    pub fn fit(scene: &[RenderItem<'_>], view: View, width_px: u32, height_px: u32, margin: f64) -> Result<Self> {
        let (r, u, _) = view.axes();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for it in scene {
            if let Some((a, b)) = it.mesh.bounds() {
                for k in 0..3 {
                    lo[k] = lo[k].min(a[k]);
                    hi[k] = hi[k].max(b[k]);
                }
            }
        }
        if lo[0] > hi[0] {
            return Err(Error::invalid("nothing to render: every mesh is empty"));
        }
        // Projected extent of the box along the image axes (the axes are coordinate axes).
        let span = |a: [f64; 3]| -> (f64, f64) {
            let (mut s0, mut s1) = (0.0, 0.0);
            for k in 0..3 {
                let (x, y) = (a[k] * lo[k], a[k] * hi[k]);
                s0 += x.min(y);
                s1 += x.max(y);
            }
            (s0, s1)
        };
        let (x0, x1) = span(r);
        let (y0, y1) = span(u);
        let usable = |n: u32| (n as f64 * (1.0 - 2.0 * margin)).max(1.0);
        let scale = (usable(width_px) / (x1 - x0).max(1e-9)).min(usable(height_px) / (y1 - y0).max(1e-9));
        Ok(Self {
            view,
            scale_px_per_mm: scale,
            offset_x: width_px as f64 / 2.0 - scale * (x0 + x1) / 2.0,
            offset_y: height_px as f64 / 2.0 + scale * (y0 + y1) / 2.0,
        })
    }

    /// Pixel coordinates (x right, y down) and depth (mm along the viewing direction) of `p`.
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let (r, u, d) = self.view.axes();
        let dot = |a: [f64; 3]| a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
        [dot(r) * self.scale_px_per_mm + self.offset_x, -dot(u) * self.scale_px_per_mm + self.offset_y, dot(d)]
    }
}

/// Renders `scene` from `view` into a `width_px × height_px` image with default options.
pub fn render_meshes(scene: &[RenderItem<'_>], view: &View, width_px: u32, height_px: u32) -> Result<RgbImage> {
    render_meshes_with(scene, view, width_px, height_px, &RenderOptions::default())
}

/// Renders `scene` from `view` with explicit options.
pub fn render_meshes_with(
    scene: &[RenderItem<'_>],
    view: &View,
    width_px: u32,
    height_px: u32,
    opts: &RenderOptions,
) -> Result<RgbImage> {
    if width_px == 0 || height_px == 0 || width_px > 16384 || height_px > 16384 {
        return Err(Error::invalid(format!("image size {width_px}×{height_px} must be within 1..=16384")));
    }
    if !(0.0..0.5).contains(&opts.margin) {
        return Err(Error::invalid(format!("margin {} must be in [0, 0.5)", opts.margin)));
    }
    for (i, it) in scene.iter().enumerate() {
        it.mesh.sanity_check().map_err(|e| Error::invalid(format!("render item {i}: {e}")))?;
        if !(0.0..=1.0).contains(&it.opacity) {
            return Err(Error::invalid(format!("render item {i}: opacity {} is outside [0, 1]", it.opacity)));
        }
        if it.texture.is_some() && it.mesh.uv.is_none() {
            return Err(Error::invalid(format!("render item {i} has a texture but its mesh has no uv")));
        }
    }
    let cam = Camera::fit(scene, *view, width_px, height_px, opts.margin)?;
    Ok(raster::render(scene, &cam, width_px as usize, height_px as usize, opts))
}

/// Places images side by side (top-aligned) on a background of `background`.
pub fn hconcat(images: &[RgbImage], background: [u8; 3]) -> RgbImage {
    let w: u32 = images.iter().map(|i| i.width()).sum();
    let h = images.iter().map(|i| i.height()).max().unwrap_or(0);
    let mut out = RgbImage::from_pixel(w.max(1), h.max(1), image::Rgb(background));
    let mut x0 = 0;
    for im in images {
        for (x, y, p) in im.enumerate_pixels() {
            out.put_pixel(x0 + x, y, *p);
        }
        x0 += im.width();
    }
    out
}

/// Writes `img` as PNG, creating the parent folder.
pub fn write_png(img: &RgbImage, path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| Error::format(path, format!("cannot write PNG: {e}")))
}

/// Reads a PNG (or any format the `image` build supports) as RGB.
pub fn read_image(path: &Path) -> Result<RgbImage> {
    let img = image::open(path).map_err(|e| Error::format(path, format!("cannot read image: {e}")))?;
    Ok(img.to_rgb8())
}

#[cfg(test)]
mod tests;
