use super::*;

/// A UV sphere of radius `r` centred at `c`, `n` segments around, `n / 2` rings.
fn sphere(c: [f64; 3], r: f64, n: usize) -> TriMesh {
    let rings = n / 2;
    let mut pos = vec![];
    for i in 0..=rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..n {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            pos.push([c[0] + r * th.sin() * ph.cos(), c[1] + r * th.sin() * ph.sin(), c[2] + r * th.cos()]);
        }
    }
    let mut tris = vec![];
    for i in 0..rings {
        for j in 0..n {
            let a = (i * n + j) as u32;
            let b = (i * n + (j + 1) % n) as u32;
            let (c2, d) = (a + n as u32, b + n as u32);
            tris.push([a, c2, b]);
            tris.push([b, c2, d]);
        }
    }
    TriMesh::new(pos, tris)
}

fn count_non_bg(img: &RgbImage, bg: [u8; 3]) -> usize {
    img.pixels().filter(|p| p.0 != bg).count()
}

#[test]
fn sphere_silhouette_area_matches_disc() {
    let s = sphere([3.0, -7.0, 11.0], 40.0, 256);
    let scene = [RenderItem::new(&s, [200, 180, 160])];
    let opts = RenderOptions::default();
    for view in [View::Front, View::Left, View::Top] {
        let img = render_meshes_with(&scene, &view, 400, 300, &opts).unwrap();
        let cam = Camera::fit(&scene, view, 400, 300, opts.margin).unwrap();
        let r_px = 40.0 * cam.scale_px_per_mm;
        let want = std::f64::consts::PI * r_px * r_px;
        let got = count_non_bg(&img, opts.background) as f64;
        assert!((got / want - 1.0).abs() < 0.02, "{view:?}: {got} px vs π r² = {want:.0}");
    }
}

/// A cube at x > 0 (patient left) and a small one at x < 0, both in front of a backdrop.
fn boxes() -> TriMesh {
    let cube = |c: [f64; 3], h: f64, off: u32| {
        let pos: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                [
                    c[0] + if i & 1 == 0 { -h } else { h },
                    c[1] + if i & 2 == 0 { -h } else { h },
                    c[2] + if i & 4 == 0 { -h } else { h },
                ]
            })
            .collect();
        let faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
        let tris: Vec<[u32; 3]> = faces
            .iter()
            .flat_map(|f| [[f[0] + off, f[1] + off, f[2] + off], [f[0] + off, f[2] + off, f[3] + off]])
            .collect();
        (pos, tris)
    };
    let (mut p, mut t) = cube([30.0, 0.0, 20.0], 10.0, 0);
    let (p2, t2) = cube([-30.0, 0.0, -20.0], 3.0, 8);
    p.extend(p2);
    t.extend(t2);
    TriMesh::new(p, t)
}

/// Mean x and y (pixels) of the non-background pixels.
fn centroid(img: &RgbImage, bg: [u8; 3]) -> (f64, f64) {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (x, y, p) in img.enumerate_pixels() {
        if p.0 != bg {
            sx += x as f64;
            sy += y as f64;
            n += 1.0;
        }
    }
    (sx / n, sy / n)
}

#[test]
fn front_view_puts_patient_left_on_image_right_and_up_up() {
    let m = boxes();
    let scene = [RenderItem::new(&m, [255, 255, 255])];
    let bg = RenderOptions::default().background;
    let img = render_meshes(&scene, &View::Front, 200, 200).unwrap();
    let (cx, cy) = centroid(&img, bg);
    // The big cube (x = +30, z = +20) dominates: right half, upper half.
    assert!(cx > 110.0 && cy < 90.0, "centroid ({cx}, {cy})");
    // Left view: the face (−y) is on the image left; right view: on the image right. A big
    // triangle at the "face" (y ≈ −45) and a tiny one at the back (y = +50) that only widens
    // the framed box, both in the plane x = 0 (edge-on from the front, full-size from the sides).
    let m2 = TriMesh::new(
        vec![
            [0.0, -50.0, 0.0],
            [0.0, -40.0, 10.0],
            [0.0, -40.0, -10.0],
            [0.0, 50.0, 0.0],
            [0.0, 51.0, 0.0],
            [0.0, 50.0, 0.1],
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    );
    for (view, face_right) in [(View::Left, false), (View::Right, true)] {
        let img = render_meshes(&[RenderItem::new(&m2, [255, 255, 255])], &view, 200, 200).unwrap();
        let (cx, _) = centroid(&img, bg);
        assert_eq!(cx > 100.0, face_right, "{view:?}: centroid x {cx}");
    }
}

#[test]
fn near_triangle_occludes_far_one() {
    // Two overlapping squares; the red one at y = −10 is nearer in the front view.
    let quad = |y: f64, s: f64, off: u32| {
        (vec![[-s, y, -s], [s, y, -s], [s, y, s], [-s, y, s]], vec![[off, off + 1, off + 2], [off, off + 2, off + 3]])
    };
    let (p_far, t_far) = quad(10.0, 20.0, 0);
    let (p_near, t_near) = quad(-10.0, 10.0, 0);
    let far = TriMesh::new(p_far, t_far);
    let near = TriMesh::new(p_near, t_near);
    let opts = RenderOptions { ambient: 1.0, ..Default::default() };
    // Order in the scene must not matter.
    for scene in [
        [RenderItem::new(&far, [0, 0, 255]), RenderItem::new(&near, [255, 0, 0])],
        [RenderItem::new(&near, [255, 0, 0]), RenderItem::new(&far, [0, 0, 255])],
    ] {
        let img = render_meshes_with(&scene, &View::Front, 100, 100, &opts).unwrap();
        assert_eq!(img.get_pixel(50, 50).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(10, 50).0, [0, 0, 255]);
        // The top view sees both squares edge-on: nothing to draw, nothing breaks.
        render_meshes_with(&scene, &View::Top, 100, 100, &opts).unwrap();
    }
    // Transparent near square: blended over the far one.
    let scene = [RenderItem::new(&far, [0, 0, 255]), RenderItem::new(&near, [255, 0, 0]).with_opacity(0.5)];
    let img = render_meshes_with(&scene, &View::Front, 100, 100, &opts).unwrap();
    let p = img.get_pixel(50, 50).0;
    assert!((p[0] as i32 - 128).abs() <= 1 && (p[2] as i32 - 128).abs() <= 1 && p[1] == 0, "{p:?}");
}

#[test]
fn vertex_colours_and_texture_are_used() {
    let mut m = TriMesh::new(
        vec![[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [-1.0, 0.0, 1.0]],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    m.colors = Some(vec![[0, 255, 0]; 4]);
    let opts = RenderOptions { ambient: 1.0, margin: 0.0, ..Default::default() };
    let img = render_meshes_with(&[RenderItem::new(&m, [255, 0, 0])], &View::Front, 20, 20, &opts).unwrap();
    assert_eq!(img.get_pixel(10, 10).0, [0, 255, 0]);
    // Texture: left half black, right half white; uv follows x.
    m.uv = Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    let tex =
        RgbImage::from_fn(64, 64, |x, _| if x < 32 { image::Rgb([0, 0, 0]) } else { image::Rgb([255, 255, 255]) });
    let img = render_meshes_with(&[RenderItem::new(&m, [255, 0, 0]).with_texture(&tex)], &View::Front, 20, 20, &opts)
        .unwrap();
    assert_eq!(img.get_pixel(2, 10).0, [0, 0, 0]);
    assert_eq!(img.get_pixel(17, 10).0, [255, 255, 255]);
}

#[test]
fn bad_inputs_are_rejected() {
    let empty = TriMesh::default();
    assert!(render_meshes(&[RenderItem::new(&empty, [0; 3])], &View::Front, 10, 10).is_err());
    assert!(View::from_name("back").is_err());
    assert_eq!(View::from_name("left").unwrap(), View::Left);
    let m = sphere([0.0; 3], 1.0, 8);
    assert!(render_meshes(&[RenderItem::new(&m, [0; 3]).with_opacity(2.0)], &View::Front, 10, 10).is_err());
    assert!(render_meshes(&[RenderItem::new(&m, [0; 3])], &View::Front, 0, 10).is_err());
}

#[test]
fn png_round_trip() {
    let dir = std::env::temp_dir().join(format!("faceflow-render-{}", std::process::id()));
    let m = sphere([0.0; 3], 10.0, 32);
    let img = render_meshes(&[RenderItem::new(&m, [200, 100, 50])], &View::Front, 64, 48).unwrap();
    let both = hconcat(&[img.clone(), img.clone()], [0; 3]);
    assert_eq!((both.width(), both.height()), (128, 48));
    let path = dir.join("sub/x.png");
    write_png(&both, &path).unwrap();
    let back = read_image(&path).unwrap();
    assert_eq!(back, both);
    std::fs::remove_dir_all(&dir).ok();
}

/// 1M triangles at 800 × 800 must take well under 2 s (run with `--ignored --nocapture`).
#[test]
#[ignore = "timing; run explicitly"]
fn million_triangles_timing() {
    let s = sphere([0.0; 3], 50.0, 1000); // 1000 × 500 × 2 = 1,000,000 triangles
    assert_eq!(s.n_triangles(), 1_000_000);
    let t = std::time::Instant::now();
    let img = render_meshes(&[RenderItem::new(&s, [200, 180, 160])], &View::Front, 800, 800).unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "1M triangles at 800×800: {dt:.3} s ({} px drawn)",
        count_non_bg(&img, RenderOptions::default().background)
    );
    assert!(dt < 2.0, "{dt} s");
}

#[test]
fn hex_colours_parse() {
    assert_eq!(parse_hex_color("#ff8000").unwrap(), [255, 128, 0]);
    assert_eq!(parse_hex_color("0a0B0c").unwrap(), [10, 11, 12]);
    assert!(parse_hex_color("#fff").is_err());
    assert!(parse_hex_color("#gg0000").is_err());
}

#[test]
fn render_png_defaults_pass_and_bad_views_and_colours_are_refused() {
    use crate::decl::Declared;
    let d = RenderPngParams::default();
    d.validate().unwrap();
    assert_eq!(d.color(3).unwrap(), [0xd8, 0x7f, 0x7f]);
    assert_eq!(parse_hex_color(&d.background).unwrap(), RenderOptions::default().background);
    let refused = |p: RenderPngParams, field: &str| {
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains(&format!("`{field}`")), "{e}");
    };
    refused(RenderPngParams { views: vec![], ..Default::default() }, "views");
    refused(RenderPngParams { views: vec!["back".into()], ..Default::default() }, "views");
    refused(RenderPngParams { colors: vec!["red".into()], ..Default::default() }, "colors");
    refused(RenderPngParams { colors: vec!["#000000".into(); 5], ..Default::default() }, "colors");
    refused(RenderPngParams { background: "#12345".into(), ..Default::default() }, "background");
    // Each declared view name is a view.
    let crate::decl::FieldKind::Strs(Some(names)) = RenderPngParams::fields()[1].kind.clone() else { panic!() };
    for n in names {
        View::from_name(n).unwrap();
    }
}
