//! The two discrete maps of a pellicle's shapes that can be symmetries of a
//! scene: the **mirror** `ψ → −ψ` (a left-handed twist for a right-handed one;
//! the reduced model's `γ → −γ`) and the **flip** (the cell turned upside down:
//! a rotation by π about an axis across it, `v → L0 − v`, `u → −u`, so that
//! `r̃(v) = r(L0 − v)`, `ψ̃(v) = ψ(L0) − ψ(L0 − v)`, `z̃(v) = z(0) + z(L0) −
//! z(L0 − v)`, `γ̃(v) = γ(L0 − v)`). Each maps a shape to a shape; it is a
//! symmetry of the scene where it keeps the boundary conditions' fixed values
//! and the energy (which a spontaneous strain that varies along `v`, or
//! different ends, break). Images of minima are starts of the minima search
//! either way; only a symmetry joins minima into one class.

use crate::model::Model;
use crate::numerics::landscape::Landscape;

/// One of the maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Map {
    Mirror,
    Flip,
}

impl Map {
    /// Both maps.
    pub const ALL: [Map; 2] = [Map::Mirror, Map::Flip];

    /// The name the minima table gives it.
    pub fn name(self) -> &'static str {
        match self {
            Map::Mirror => "mirror",
            Map::Flip => "flip",
        }
    }

    /// The full coefficient arrays of the image of the shape with full
    /// arrays `fields` (in `model`'s field order).
    pub fn apply_fields(self, model: &Model, fields: &[Vec<f64>]) -> Vec<Vec<f64>> {
        match (self, model) {
            (Map::Mirror, Model::Full(_)) => {
                let mut out = fields.to_vec();
                out[1].iter_mut().for_each(|c| *c = -*c);
                out
            }
            (Map::Mirror, Model::Reduced(_)) => {
                vec![fields[0].iter().map(|c| -c).collect()]
            }
            (Map::Flip, _) => flip(model, fields),
        }
    }

    /// The free coefficients of the image of the shape with free
    /// coefficients `x` (its fixed ones those of the scene).
    pub fn apply(self, model: &Model, x: &[f64]) -> Vec<f64> {
        let dofs = model.dofs();
        dofs.free_of(&self.apply_fields(model, &dofs.fields_of(x)))
    }

    /// Whether the map is a symmetry of `model` at the shapes `points`: it
    /// keeps the fixed coefficients (to `1e-12` of their size) and the energy
    /// of every point (to `1e-10` relative).
    pub fn is_symmetry(self, model: &Model, points: &[Vec<f64>]) -> bool {
        let dofs = model.dofs();
        points.iter().all(|x| {
            let image = self.apply_fields(model, &dofs.fields_of(x));
            let kept = dofs.fields_of(&dofs.free_of(&image));
            let fixed_kept = image.iter().zip(&kept).enumerate().all(|(f, (a, b))| {
                (0..a.len()).all(|i| {
                    !dofs.is_fixed(i, f) || (a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs())
                })
            });
            let y = dofs.free_of(&image);
            fixed_kept
                && match (model.energy(x), model.energy(&y)) {
                    (Some(a), Some(b)) => (a - b).abs() <= 1e-10 * a.abs().max(1e-300),
                    _ => false,
                }
        })
    }
}

/// The flip of the full arrays `fields`, each field interpolated at the
/// knots' Greville abscissae (exact for knots symmetric about `L0/2`).
fn flip(model: &Model, fields: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let knots = &model.basis().knots;
    let l0 = knots.length();
    let at = |c: &[f64], v: f64| knots.evaluate(c, v)[0];
    match model {
        Model::Full(_) => {
            let (r, psi, z) = (&fields[0], &fields[1], &fields[2]);
            let (psi_top, z_ends) = (at(psi, l0), at(z, 0.0) + at(z, l0));
            vec![
                knots.interpolate(|v| at(r, l0 - v)),
                knots.interpolate(|v| psi_top - at(psi, l0 - v)),
                knots.interpolate(|v| z_ends - at(z, l0 - v)),
            ]
        }
        Model::Reduced(_) => vec![knots.interpolate(|v| at(&fields[0], l0 - v))],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn scene(text: &str) -> Scene {
        Scene::from_toml(text, "t", "test").expect("a valid scene")
    }

    const DEFAULT: &str = include_str!("../../configs/default.toml");

    /// A shape of `model` with neither symmetry: smooth bumps on a twisted,
    /// compressed cylinder (the ends as the scene fixes them).
    fn bumpy(model: &Model) -> Vec<f64> {
        let dofs = model.dofs();
        let n = dofs.n();
        let mut fields = dofs.fields_of(&vec![0.0; dofs.free()]);
        for i in 1..n - 1 {
            let t = i as f64 / (n - 1) as f64;
            fields[0][i] = 1.0 + 0.1 * (3.0 * t).sin();
            fields[1][i] = 0.7 * t + 0.2 * (5.0 * t).sin();
            fields[2][i] = (4.0 - 0.5) * t + 0.05 * (7.0 * t).sin();
        }
        fields[1][n - 1] = 0.9;
        dofs.free_of(&fields)
    }

    /// Both maps are involutions on the default scene's shapes (twice is the
    /// identity: the flip to rounding, its knots being symmetric), and both
    /// keep the energy of a shape with neither symmetry exactly where the
    /// scene is symmetric.
    #[test]
    fn both_maps_are_involutions_and_symmetries_of_the_default_scene() {
        let s = scene(DEFAULT);
        let model = Model::new(&s);
        let x = bumpy(&model);
        for map in Map::ALL {
            let twice = map.apply(&model, &map.apply(&model, &x));
            let err = twice
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-12, "{map:?}: {err}");
            assert!(map.is_symmetry(&model, std::slice::from_ref(&x)), "{map:?}");
            // it is not the identity
            assert!(map.apply(&model, &x) != x, "{map:?}");
        }
    }

    /// A spontaneous twist that varies along the rods is not kept by the flip,
    /// and different radii at the two ends (family d) break it too; the
    /// mirror still holds for both where the twist is not spontaneous.
    #[test]
    fn the_flip_is_no_symmetry_of_uneven_scenes() {
        let s = scene(&DEFAULT.replace(
            "[boundary]",
            "[spontaneous]\nkappa2 = { v = [0.0, 4.0], value = [0.0, 0.3] }\n\n[boundary]",
        ));
        let model = Model::new(&s);
        let x = bumpy(&model);
        assert!(!Map::Flip.is_symmetry(&model, std::slice::from_ref(&x)));
        assert!(Map::Mirror.is_symmetry(&model, std::slice::from_ref(&x)));
        let d = scene(&DEFAULT.replace(
            "preset = \"b\"\ndelta = 0.5",
            "preset = \"d\"\nR_base = 1.2\nR_top = 0.9",
        ));
        let model = Model::new(&d);
        let x = bumpy(&model);
        assert!(!Map::Flip.is_symmetry(&model, std::slice::from_ref(&x)));
    }
}
