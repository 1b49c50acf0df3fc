//! The default muscle set of the phantom, placed from its landmarks (§19.2 done procedurally).
//!
//! 33 muscles: 15 bilateral pairs (frontalis pars medialis and lateralis, corrugator, levator
//! labii superioris alaeque nasi, levator labii superioris, zygomaticus minor and major, levator
//! anguli oris, risorius, buccinator, depressor anguli oris, depressor labii inferioris, levator
//! palpebrae superioris, and orbicularis oculi's orbital and palpebral rings as sphincters about
//! the eye) and the midline procerus, mentalis and orbicularis oris. Each attachment is a landmark plus an offset
//! (mm) read off the phantom's anatomy; the left muscles are built from the left landmarks and the
//! right ones are their exact mirror images about the mid-sagittal plane `x = x₀` (the mean x of
//! glabella, nasion, subnasale and labrale superius), so the set is mirror symmetric by
//! construction. Muscles ending at the mouth corner have their skin attachment a little beyond
//! the cheilion, so the corner lies inside the longitudinal weight's support (Θ vanishes at
//! ε = 1, eq. 7.8).
//!
//! Constants ω, k and the peak traction are impl. choices (the thesis gives none): ω 7–12 mm,
//! k = 1, traction 40 Pa, which moves the phantom's skin (E ≈ 140 Pa, graphs/tissues_phantom.ron)
//! by millimetres. Scale `stress_pa` with E for other tissue tables.

use super::muscles::{Muscle, MuscleKind, MuscleSet};
use super::v3::{self, V};
use crate::{Error, Landmarks, Result};

/// Landmarks [`phantom_muscles`] needs.
pub const REQUIRED: [&str; 11] = [
    "glabella",
    "nasion",
    "subnasale",
    "labrale_superius",
    "labrale_inferius",
    "pogonion",
    "pogonion_bone",
    "menton",
    "exocanthion_l",
    "cheilion_l",
    "zygion_l",
];

/// Default peak traction (Pa).
pub const DEFAULT_STRESS_PA: f64 = 40.0;

/// The mirror image of `m` about the plane `x = x0`, named `name`.
pub fn mirror_muscle(m: &Muscle, x0: f64, name: &str) -> Muscle {
    let f = |p: V| [2.0 * x0 - p[0], p[1], p[2]];
    Muscle { name: name.to_string(), skull_mm: f(m.skull_mm), skin_mm: f(m.skin_mm), ..m.clone() }
}

fn at(base: V, d: V) -> V {
    v3::add(base, d)
}

fn lerp(a: V, b: V, t: f64) -> V {
    v3::add(a, v3::scale(v3::sub(b, a), t))
}

/// The default muscles placed from phantom-style landmarks (see the module docs).
pub fn phantom_muscles(lm: &Landmarks) -> Result<MuscleSet> {
    let get = |n: &str| {
        lm.get(n).ok_or_else(|| {
            Error::invalid(format!(
                "the default muscle set needs landmark `{n}` (needs: {}); give a muscle file instead",
                REQUIRED.join(", ")
            ))
        })
    };
    let [gl, n, sn, ls, li, pog, pogb, me, ex, ch, zy] = REQUIRED.map(get);
    let [gl, n, sn, ls, li, pog, pogb, me, ex, ch, zy] = [gl?, n?, sn?, ls?, li?, pog?, pogb?, me?, ex?, ch?, zy?];
    let x0 = (gl[0] + n[0] + sn[0] + ls[0]) / 4.0;
    let mid = |p: V| [x0, p[1], p[2]];
    let linear = |name: &str, skull: V, skin: V, width_mm: f64| Muscle {
        name: name.into(),
        kind: MuscleKind::Linear,
        skull_mm: skull,
        skin_mm: skin,
        width_mm,
        shape_k: 1.0,
        stress_pa: DEFAULT_STRESS_PA,
    };
    // Extends a fibre past its skin point by `f` of its length.
    let beyond = |skull: V, skin: V, f: f64| v3::add(skin, v3::scale(v3::sub(skin, skull), f));

    let zm_skull = at(zy, [-8.0, -30.0, -10.0]);
    let left = vec![
        linear("frontalis_medial_l", at(gl, [14.0, 30.0, 55.0]), at(gl, [14.0, 3.0, -1.0]), 12.0),
        linear(
            "frontalis_lateral_l",
            [ex[0] - 8.0, gl[1] + 38.0, gl[2] + 50.0],
            [ex[0] - 6.0, gl[1] + 9.0, gl[2] - 1.0],
            12.0,
        ),
        linear("corrugator_l", at(n, [5.0, 6.0, 6.0]), at(gl, [24.0, 6.0, 1.0]), 8.0),
        linear("levator_labii_alaeque_nasi_l", at(n, [7.0, 7.0, -6.0]), at(sn, [12.0, 6.0, -8.0]), 7.0),
        linear(
            "levator_labii_superioris_l",
            at(ex, [-14.0, -10.0, -14.0]),
            at(lerp(mid(ls), ch, 0.45), [0.0, 0.0, 3.0]),
            9.0,
        ),
        linear("zygomaticus_minor_l", at(zy, [-14.0, -38.0, -2.0]), at(lerp(mid(ls), ch, 0.7), [0.0, 0.0, 2.0]), 8.0),
        linear("zygomaticus_major_l", zm_skull, beyond(zm_skull, ch, 0.25), 10.0),
        linear("levator_anguli_oris_l", at(ch, [2.0, 14.0, 26.0]), at(ch, [0.0, 0.0, -4.0]), 8.0),
        linear("risorius_l", at(ch, [30.0, 36.0, 0.0]), at(ch, [-4.0, -3.0, 0.0]), 8.0),
        linear("buccinator_l", at(ch, [12.0, 40.0, 2.0]), at(ch, [-3.0, -4.0, 0.0]), 10.0),
        linear("depressor_anguli_oris_l", [ch[0] + 10.0, ch[1] + 14.0, me[2] + 6.0], at(ch, [0.0, 0.0, 4.0]), 9.0),
        linear(
            "depressor_labii_inferioris_l",
            [pogb[0] + 16.0, pogb[1] + 12.0, me[2] + 8.0],
            at(lerp(mid(li), ch, 0.4), [0.0, 0.0, 3.0]),
            8.0,
        ),
    ];
    // The eye (§19.5, AU5–7): its centre lies 12 mm behind the exocanthion, toward the midline
    // (the phantom places the exocanthion on the skin along (0.82, −0.57, 0) from it).
    let eye = at(ex, [-9.8 * (ex[0] - x0).signum(), 6.8, 0.0]);
    let sphincter = |name: &str, centre: V, semi_axes_mm: [f64; 2], width_mm: f64| Muscle {
        name: name.into(),
        kind: MuscleKind::Sphincter { semi_axes_mm },
        skull_mm: at(centre, [0.0, 30.0, 0.0]),
        skin_mm: centre,
        width_mm,
        shape_k: 1.0,
        stress_pa: DEFAULT_STRESS_PA,
    };
    let mut left = left;
    left.extend([
        // Levator palpebrae superioris: from the orbit roof behind the eye to the upper lid (its
        // skin end lies beyond the lid, so the lid is inside the longitudinal weight).
        linear("levator_palpebrae_l", at(eye, [0.0, 12.0, 28.0]), at(eye, [0.0, -20.0, 4.0]), 8.0),
        // Orbicularis oculi: the orbital ring (cheek raiser) and the lids (lid tightener).
        sphincter("orbicularis_oculi_orbital_l", at(eye, [0.0, -10.0, 0.0]), [24.0, 20.0], 14.0),
        sphincter("orbicularis_oculi_palpebral_l", at(eye, [0.0, -12.0, 0.0]), [14.0, 9.0], 9.0),
    ]);
    let mut muscles = Vec::with_capacity(33);
    for m in &left {
        muscles.push(m.clone());
        muscles.push(mirror_muscle(m, x0, &format!("{}_r", m.name.trim_end_matches("_l"))));
    }
    muscles.push(linear("procerus", mid(at(n, [0.0, 4.0, -14.0])), mid(at(gl, [0.0, 0.0, 8.0])), 8.0));
    muscles.push(linear("mentalis", mid(at(pogb, [0.0, 8.0, 14.0])), mid(at(pog, [0.0, 0.0, -8.0])), 10.0));
    let centre = [x0, 0.5 * (ls[1] + li[1]), 0.5 * (ls[2] + li[2])];
    muscles.push(Muscle {
        name: "orbicularis_oris".into(),
        kind: MuscleKind::Sphincter { semi_axes_mm: [ch[0] - x0 + 4.0, 0.5 * (ls[2] - li[2]) + 6.0] },
        skull_mm: at(centre, [0.0, 30.0, 0.0]),
        skin_mm: centre,
        width_mm: 12.0,
        shape_k: 1.0,
        stress_pa: DEFAULT_STRESS_PA,
    });
    let set = MuscleSet { muscles };
    set.validate()?;
    Ok(set)
}
