//! Rendering nodes: pictures of meshes written as PNG, for looking at results without a viewer.

use super::fn_node::{checked, FnNode};
use super::Catalog;
use crate::node::{outputs, CachePolicy, Ctx, NodeError, NodeSpec, Outputs, PortSpec};
use crate::param::{PValue, ParamKind, ParamSpec, Params};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::render::{self, RenderItem, RenderOptions, View};
use faceflow_nodes::TriMesh;

pub(super) fn register(c: &mut Catalog) {
    c.register(FnNode::new(render_spec(), run_render).with_check(check_render));
}

const PORTS: [&str; 4] = ["a", "b", "c", "d"];
/// Skin, bone, blue, red.
const DEFAULT_COLORS: [&str; 4] = ["#e0b49a", "#f2ecd8", "#7fa8d8", "#d87f7f"];

fn strs(name: &'static str, default: &[&str], doc: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: ParamKind::Strs(None),
        default: Some(PValue::Strs(default.iter().map(|s| s.to_string()).collect())),
        unit: "",
        doc,
    }
}

fn render_spec() -> NodeSpec {
    NodeSpec {
        kind: "RenderPng",
        category: "mesh",
        doc: "Renders up to four meshes (orthographic, z-buffered, headlight Lambert + ambient, two-sided) from named views placed side by side in one PNG. Views in LPS: `front` looks along +y at the face with the patient's left (+x) on the image right (clinical convention), `left`/`right` are the lateral views, `top` looks down with the face at the top. Each input has a colour and an opacity; transparent inputs show their nearest layer blended over the opaque ones (a skin at 0.4 shows the skull inside). Input `a` may be textured through its uv. Vertex colours, where present, replace the colour.",
        version: 1,
        inputs: vec![
            PortSpec::new("a", T::TriMesh, "first mesh (e.g. the skin)"),
            PortSpec::optional("b", T::TriMesh, "second mesh (e.g. the skull)"),
            PortSpec::optional("c", T::TriMesh, "third mesh"),
            PortSpec::optional("d", T::TriMesh, "fourth mesh"),
        ],
        outputs: vec![PortSpec::new("pixels", T::Scalar, "pixels written")],
        params: vec![
            ParamSpec::out_path("path", "out/render.png", "output PNG"),
            strs("views", &["front", "left"], "views side by side, any of \"front\", \"left\", \"right\", \"top\""),
            ParamSpec::int("width_px", 800, 16, 8192, "px", "width (and height) of each view"),
            strs("colors", &DEFAULT_COLORS, "hex colour (#rrggbb) per input a, b, c, d; missing entries get the defaults"),
            ParamSpec::floats("opacity", [1.0, 1.0, 1.0, 1.0], 0.0, 1.0, "", "opacity per input a, b, c, d"),
            ParamSpec::string("texture", "", "PNG textured onto input a through its uv, relative to the graph file (\"\" = none)"),
            ParamSpec::string("background", "#282a30", "background colour (#rrggbb)"),
        ],
        weight: 1,
        cache: CachePolicy::Default,
    }
}

fn parse_hex(s: &str) -> Result<[u8; 3], String> {
    let h = s.strip_prefix('#').unwrap_or(s);
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(format!("`{s}` is not a colour; write #rrggbb, e.g. \"#e0b49a\""));
    }
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).expect("checked hex digits");
    Ok([byte(0), byte(2), byte(4)])
}

fn check_render(p: &Params) -> Vec<(&'static str, String)> {
    let mut errs = vec![];
    if let Ok(views) = p.strs("views") {
        if views.is_empty() {
            errs.push(("views", "give at least one view".to_string()));
        }
        for v in views {
            if let Err(e) = View::from_name(v) {
                errs.push(("views", e.to_string()));
            }
        }
    }
    if let Ok(colors) = p.strs("colors") {
        if colors.len() > 4 {
            errs.push(("colors", format!("{} colours for 4 inputs", colors.len())));
        }
        errs.extend(colors.iter().filter_map(|c| parse_hex(c).err()).map(|e| ("colors", e)));
    }
    if let Ok(bg) = p.str("background") {
        if let Err(e) = parse_hex(bg) {
            errs.push(("background", e));
        }
    }
    errs
}

fn run_render(ctx: &Ctx<'_>) -> Result<Outputs, NodeError> {
    let p = &ctx.params;
    let colors = p.strs("colors")?;
    let opacity = p.floats::<4>("opacity")?;
    let width = p.usize("width_px")? as u32;
    let tex_name = p.str("texture")?;
    let texture =
        if tex_name.is_empty() { None } else { Some(checked(render::read_image(&ctx.graph_dir.join(tex_name)))?) };
    let mut scene = vec![];
    for (i, port) in PORTS.iter().enumerate() {
        let Some(mesh) = ctx.input_opt::<TriMesh>(port)? else { continue };
        let color =
            parse_hex(colors.get(i).map(String::as_str).unwrap_or(DEFAULT_COLORS[i])).map_err(NodeError::Other)?;
        let mut item = RenderItem::new(mesh, color).with_opacity(opacity[i] as f32);
        if i == 0 {
            if let Some(t) = &texture {
                if mesh.uv.is_none() {
                    return Err(NodeError::Other("`texture` is set but input `a` has no uv coordinates".into()));
                }
                item = item.with_texture(t);
            }
        }
        scene.push(item);
    }
    let opts =
        RenderOptions { background: parse_hex(p.str("background")?).map_err(NodeError::Other)?, ..Default::default() };
    let mut images = vec![];
    let views = p.strs("views")?;
    for (k, name) in views.iter().enumerate() {
        (ctx.progress)(k as f64 / views.len() as f64, &format!("view {name}"));
        let view = checked(View::from_name(name))?;
        images.push(checked(render::render_meshes_with(&scene, &view, width, width, &opts))?);
    }
    let img = render::hconcat(&images, opts.background);
    checked(render::write_png(&img, p.path("path")?))?;
    let n = img.width() as f64 * img.height() as f64;
    Ok(outputs([("pixels", Data::Scalar(Scalar { value: n, unit: "pixels".into() }))]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_colours_parse() {
        assert_eq!(parse_hex("#ff8000").unwrap(), [255, 128, 0]);
        assert_eq!(parse_hex("0a0B0c").unwrap(), [10, 11, 12]);
        assert!(parse_hex("#fff").is_err());
        assert!(parse_hex("#gg0000").is_err());
    }

    #[test]
    fn spec_defaults_pass_the_check() {
        let spec = render_spec();
        let params =
            Params(spec.params.iter().filter_map(|s| Some((s.name.to_string(), s.default.clone()?))).collect());
        assert!(check_render(&params).is_empty());
        let mut bad = params.clone();
        bad.0.insert("views".into(), PValue::Strs(vec!["back".into()]));
        bad.0.insert("colors".into(), PValue::Strs(vec!["red".into()]));
        assert_eq!(check_render(&bad).len(), 2);
    }
}
