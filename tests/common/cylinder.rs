//! The closed-form spectrum of the mode blocks of the uniformly compressed
//! cylinder (family c), which `tests/modes.rs` checks the blocks against and
//! `tests/branch_modes.rs` the located mode bifurcations of `continue`.

use pellicle::scene::Scene;
use std::f64::consts::PI;

/// The closed-form spectrum of mode `m` of the uniformly compressed cylinder
/// `r = R0, ψ = 0, z = δ/2 + λ v` (`λ = 1 − δ/L0`) with every field fixed at
/// both ends (family c), ascending with multiplicity, for the axial
/// wavenumbers `k = jπ/L0`, `j = 1 ..= jmax`.
///
/// Derivation (done symbolically on MODEL.md §7's kinematics, and checkable
/// by hand): at this state every strain but `λ_rod = λ` takes its reference
/// value, and the second derivative of `w` along `(δr, δψ, δz)` is
///
/// `B_con (δr_uu + δr/R0²)² + K_con R0² (δψ_u + δr/R0²)² + T (δr_uv − δψ_v)²
///  + B2 δr_vv²/λ² + B1 R0² δψ_vv²/λ² + K_rod δz_v²
///  + K_rod (λ − 1)/λ (δr_v² + R0² δψ_v²)`
///
/// (the last term the compression's prestress). Its couplings keep the
/// parity in `v`, so `δr = A sin(kv) cos(qu)`, `δψ = B sin(kv) sin(qu)`,
/// `δz = C sin(kv) cos(qu)` (`q = m/R0`; their shifts by a quarter
/// wavelength for the pair) separate it exactly with the ends of family c
/// (each field's value fixed; the natural conditions `δr_vv = δψ_vv = 0` are
/// met by `sin`). In the u-averaged L² metric `A² + R0² B² + C²` the
/// eigenvalues are `ρ 2πR0` times those of the matrix `Q` of `(A, B/R0…)`:
/// `δz`: `K_rod k²`; `(δr, δψ)`: the eigenvalues of
/// `[[Q_AA, Q_AB/R0], [Q_AB/R0, Q_BB/R0²]]` with
/// `Q_AA = B_con (1/R0² − q²)² + K_con/R0² + T k² q² + B2 k⁴/λ² + K_rod (λ−1) k²/λ`,
/// `Q_AB = (K_con + T k²) q`,
/// `Q_BB = K_con R0² q² + T k² + B1 R0² k⁴/λ² + K_rod (λ−1) R0² k²/λ`.
pub fn spectrum(scene: &Scene, delta: f64, m: usize, jmax: usize) -> Vec<f64> {
    let (r0, l0, md) = (scene.r0, scene.l0, scene.moduli);
    let lam = 1.0 - delta / l0;
    let q = m as f64 / r0;
    let pre = md.rho * 2.0 * PI * r0;
    let mut out = vec![];
    for j in 1..=jmax {
        let k = j as f64 * PI / l0;
        let (k2, k4) = (k * k, k.powi(4));
        let stress = md.k_rod * (lam - 1.0) / lam * k2;
        let qaa = md.b_con * (1.0 / (r0 * r0) - q * q).powi(2)
            + md.k_con / (r0 * r0)
            + md.t * k2 * q * q
            + md.b2 * k4 / (lam * lam)
            + stress;
        let qab = (md.k_con + md.t * k2) * q;
        let qbb = md.k_con * r0 * r0 * q * q
            + md.t * k2
            + md.b1 * r0 * r0 * k4 / (lam * lam)
            + stress * r0 * r0;
        let (a, b, c) = (qaa, qab / r0, qbb / (r0 * r0));
        let mean = 0.5 * (a + c);
        let root = (0.25 * (a - c).powi(2) + b * b).sqrt();
        let copies = if m == 0 { 1 } else { 2 };
        for value in [mean - root, mean + root, md.k_rod * k2] {
            for _ in 0..copies {
                out.push(pre * value);
            }
        }
    }
    out.sort_by(f64::total_cmp);
    out
}
