//! Rendering nodes: pictures of meshes written as PNG, for looking at results without a viewer.

use super::helpers::checked;
use super::Catalog;
use crate::node::{outputs, Ctx, Kind, NodeError, Outputs, PortSpec};
use crate::port::{Data, PortType as T, Scalar};
use faceflow_nodes::render::{self, RenderItem, RenderOptions, RenderPngParams};
use faceflow_nodes::TriMesh;

pub(super) fn register(c: &mut Catalog) {
    c.register(Kind::new(
        "RenderPng",
        "mesh",
        "Renders up to four meshes (orthographic, z-buffered, headlight Lambert + ambient, two-sided) from named views placed side by side in one PNG. Views in LPS: `front` looks along +y at the face with the patient's left (+x) on the image right (clinical convention), `left`/`right` are the lateral views, `top` looks down with the face at the top. Each input has a colour and an opacity; transparent inputs show their nearest layer blended over the opaque ones (a skin at 0.4 shows the skull inside). Input `a` may be textured through its uv. Vertex colours, where present, replace the colour.",
        vec![
            PortSpec::new("a", T::TriMesh, "first mesh (e.g. the skin)"),
            PortSpec::optional("b", T::TriMesh, "second mesh (e.g. the skull)"),
            PortSpec::optional("c", T::TriMesh, "third mesh"),
            PortSpec::optional("d", T::TriMesh, "fourth mesh"),
        ],
        vec![PortSpec::new("pixels", T::Scalar, "pixels written")],
        run_render,
    ));
}

const PORTS: [&str; 4] = ["a", "b", "c", "d"];

fn run_render(ctx: &Ctx<'_>, p: &RenderPngParams) -> Result<Outputs, NodeError> {
    let texture = match &p.texture {
        Some(path) => Some(checked(render::read_image(path))?),
        None => None,
    };
    let mut scene = vec![];
    for (i, port) in PORTS.iter().enumerate() {
        let Some(mesh) = ctx.input_opt::<TriMesh>(port)? else { continue };
        let mut item = RenderItem::new(mesh, checked(p.color(i))?).with_opacity(p.opacity[i] as f32);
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
    let opts = RenderOptions { background: checked(render::parse_hex_color(&p.background))?, ..Default::default() };
    let mut images = vec![];
    let views = checked(p.view_list())?;
    for (k, (view, name)) in views.iter().zip(&p.views).enumerate() {
        (ctx.progress)(k as f64 / views.len() as f64, &format!("view {name}"));
        images.push(checked(render::render_meshes_with(&scene, view, p.width_px, p.width_px, &opts))?);
    }
    let img = render::hconcat(&images, opts.background);
    checked(render::write_png(&img, &p.path))?;
    let n = img.width() as f64 * img.height() as f64;
    Ok(outputs([("pixels", Data::Scalar(Scalar { value: n, unit: "pixels".into() }))]))
}
