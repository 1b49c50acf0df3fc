//! Parameters of the picture node: up to four meshes from named views side by side in one PNG.

use super::View;
use crate::decl::{Declared, Field};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Colours of the inputs a, b, c, d where none is given: skin, bone, blue, red.
pub const DEFAULT_COLORS: [&str; 4] = ["#e0b49a", "#f2ecd8", "#7fa8d8", "#d87f7f"];

/// The names [`View::from_name`] accepts.
pub const VIEW_NAMES: [&str; 4] = ["front", "left", "right", "top"];

/// Parses a colour written `#rrggbb` (the `#` may be left out).
pub fn parse_hex_color(s: &str) -> Result<[u8; 3]> {
    let h = s.strip_prefix('#').unwrap_or(s);
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(Error::invalid(format!("`{s}` is not a colour; write #rrggbb, e.g. \"#e0b49a\"")));
    }
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).expect("checked hex digits");
    Ok([byte(0), byte(2), byte(4)])
}

/// What to render and where: views, size, colours and opacities per input, an optional texture
/// for the first input, the background.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderPngParams {
    /// The PNG written.
    pub path: PathBuf,
    /// Views side by side, each one of [`VIEW_NAMES`].
    pub views: Vec<String>,
    /// Width (and height) of each view in pixels.
    pub width_px: u32,
    /// `#rrggbb` per input a, b, c, d; missing entries get [`DEFAULT_COLORS`].
    pub colors: Vec<String>,
    /// Opacity per input a, b, c, d.
    pub opacity: [f64; 4],
    /// PNG textured onto input a through its uv; `None` = untextured.
    pub texture: Option<PathBuf>,
    /// Background colour `#rrggbb`.
    pub background: String,
}

impl Default for RenderPngParams {
    fn default() -> Self {
        Self {
            path: PathBuf::from("out/render.png"),
            views: vec!["front".into(), "left".into()],
            width_px: 800,
            colors: DEFAULT_COLORS.map(String::from).to_vec(),
            opacity: [1.0; 4],
            texture: None,
            background: "#282a30".into(),
        }
    }
}

impl RenderPngParams {
    /// The colour of input `i` (0 = a): the given one, else the default.
    pub fn color(&self, i: usize) -> Result<[u8; 3]> {
        parse_hex_color(self.colors.get(i).map(String::as_str).unwrap_or(DEFAULT_COLORS[i]))
    }
    /// The views in order.
    pub fn view_list(&self) -> Result<Vec<View>> {
        self.views.iter().map(|v| View::from_name(v)).collect()
    }
}

impl Declared for RenderPngParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::out_file("path", "output PNG"),
            Field::strs_of("views", &VIEW_NAMES, "views side by side, any of \"front\", \"left\", \"right\", \"top\""),
            Field::int("width_px", 16, 8192, "px", "width (and height) of each view"),
            Field::strs("colors", "hex colour (#rrggbb) per input a, b, c, d; missing entries get the defaults"),
            Field::floats("opacity", 4, 0.0, 1.0, "", "opacity per input a, b, c, d"),
            Field::in_file(
                "texture",
                "PNG textured onto input a through its uv, relative to the graph file (omit for none)",
            )
            .optional(),
            Field::string("background", "background colour (#rrggbb)"),
        ]
    }

    /// At least one known view, at most four colours, every colour `#rrggbb`.
    fn validate(&self) -> Result<()> {
        if self.views.is_empty() {
            return Err(Error::invalid("`views`: give at least one view"));
        }
        self.view_list().map_err(at("views"))?;
        if self.colors.len() > 4 {
            return Err(Error::invalid(format!("`colors`: {} colours for 4 inputs", self.colors.len())));
        }
        for c in &self.colors {
            parse_hex_color(c).map_err(at("colors"))?;
        }
        parse_hex_color(&self.background).map_err(at("background"))?;
        Ok(())
    }
}

/// Puts a field's name in front of a domain error's message: `` `colors`: `red` is not a colour…``.
fn at(field: &'static str) -> impl Fn(Error) -> Error {
    move |e| match e {
        Error::InvalidInput(m) => Error::invalid(format!("`{field}`: {m}")),
        other => Error::invalid(format!("`{field}`: {other}")),
    }
}
