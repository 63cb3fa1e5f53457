//! The surface model's Hessian at an axisymmetric state against the mode
//! blocks of the stability check (`model::modes`): a test of both against
//! each other (issue 40).
//!
//! What is comparable. At a state whose fields do not depend on `u`, the
//! surface Hessian `H` and metric `M` commute with the cyclic shift of the
//! `u` coefficients (the basis is uniform, the rule the same on every span),
//! so the discrete Fourier modes of the coefficients, `c_iu = a cos(θ iu) + b
//! sin(θ iu)` with `θ = 2πm/n_u`, `m = 0 … ⌊n_u/2⌋`, span invariant subspaces
//! `T_m`, and the spectrum of `(H, M)` is exactly the union of the spectra of
//! the restricted pencils `(T_mᵀ H T_m, T_mᵀ M T_m)`. Such a coefficient
//! mode is the spline `a C_m(u) + b S_m(u)`, `C_m = Σ cos(θ iu) N_iu`, not
//! `cos(m u/R0)` itself, so the restricted block is the mode block of
//! `model::modes` with the spline profiles `C_m, S_m` in place of `cos, sin`.
//! This file builds that block independently of both codes — the general
//! density's jet Hessian `H_w(v)` at the state's Gauss points in `v`
//! ([`surface::density_hessian`]) against the `u` moments `∫ C⁽ᵅ⁾ S⁽ᵝ⁾ du`
//! of the profiles by quadrature — and checks:
//!
//! 1. with `C, S = cos, sin(m u/R0)` it is `model::modes`' block (1e-12);
//! 2. with the spline profiles it is `T_mᵀ H T_m` and `T_mᵀ M T_m` (1e-12);
//! 3. the union over `m` of the restricted spectra is the spectrum of the
//!    surface Hessian (1e-10), the inertia of `H` the sum of the blocks';
//! 4. as `n_u` grows the restricted mode-`m` eigenvalues converge to
//!    `model::modes`' (the profile's interpolation error, order printed).

mod common;

use nalgebra::DMatrix;
use pellicle::discretization::dofs::Dofs;
use pellicle::discretization::periodic::{PeriodicBasis, PeriodicKnots};
use pellicle::jobs::guess::Guess;
use pellicle::model::modes::ModeBlocks;
use pellicle::model::surface::SurfaceModel;
use pellicle::model::Model;
use pellicle::numerics::landscape::Landscape;
use pellicle::physics::strain::Jet;
use pellicle::physics::surface;
use pellicle::scene::Scene;
use std::f64::consts::PI;

/// `scene` with `n_u` coefficients around the cell.
fn around(scene: &Scene, n_u: usize) -> Scene {
    let text = scene.source.replace(
        "[discretization]",
        &format!("[discretization]\nn_u = {n_u}\n"),
    );
    Scene::from_toml(&text, &scene.name, "test").unwrap()
}

/// `(u order, v order)` of each jet entry of a field.
const ORDERS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];

/// The `u` moments of a pair of profiles `(C, S)`: `mom[s][t][α][β] = ∫
/// P_s⁽ᵅ⁾ P_t⁽ᵝ⁾ du` over a period, `P_0 = C`, `P_1 = S`, from the profiles'
/// values and derivatives `prof(u) = [[C, C', C''], [S, S', S'']]` at the
/// points `us` with weights `ws`.
fn moments(us: &[f64], ws: &[f64], prof: impl Fn(f64) -> [[f64; 3]; 2]) -> [[[[f64; 3]; 3]; 2]; 2] {
    let mut mom = [[[[0.0; 3]; 3]; 2]; 2];
    for (&u, &w) in us.iter().zip(ws) {
        let p = prof(u);
        for (ms, ps) in mom.iter_mut().zip(&p) {
            for (mst, pt) in ms.iter_mut().zip(&p) {
                for (row, pa) in mst.iter_mut().zip(ps) {
                    for (x, pb) in row.iter_mut().zip(pt) {
                        *x += w * pa * pb;
                    }
                }
            }
        }
    }
    mom
}

/// The mode block with profiles of moments `mom` at the axisymmetric state
/// `x` of `axis`, on the unknowns `dofs` (`(i, φ)`: `v` index `i`, `φ = f +
/// 3s`, `s = 0` for the `C` part, 1 for `S`; `dofs.fields()` is 3 where the
/// `S` part is absent): `ρ Σ_k w_k Σ H_w[(f,e),(g,e')] N_i⁽ᵝᵉ⁾ N_j⁽ᵝᵉ'⁾
/// mom[s][t][αe][αe']`, and the metric `(1/2πR0) Σ w_f ∫N_iN_j dv
/// mom[s][t][0][0]`.
fn profile_block(
    axis: &Model,
    x: &[f64],
    dofs: &Dofs,
    mom: &[[[[f64; 3]; 3]; 2]; 2],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let Model::Full(full) = axis else {
        panic!("the full model")
    };
    let d = &full.density;
    let rho = full.prefactor / (2.0 * PI * d.r0);
    let basis = &full.basis;
    let parts = dofs.fields() / 3;
    let n = dofs.free();
    let mut h = DMatrix::zeros(n, n);
    let mut m = DMatrix::zeros(n, n);
    let weights = [1.0, d.r0 * d.r0, 1.0];
    for (k, y) in full.local_values(x).into_iter().enumerate() {
        let jet = surface::axisymmetric(&Jet::from_array(y));
        let (_, _, hw) =
            surface::density_hessian(&jet, d.r0, &d.moduli, &d.spontaneous[k]).unwrap();
        let wk = basis.weight[k];
        let p1 = basis.degree() + 1;
        for a in 0..p1 {
            for b in 0..p1 {
                let (i, j) = (basis.first[k] + a, basis.first[k] + b);
                for (s, mom_s) in mom.iter().enumerate().take(parts) {
                    for (t, mom_st) in mom_s.iter().enumerate().take(parts) {
                        for f in 0..3 {
                            for g in 0..3 {
                                let (Some(r), Some(c)) =
                                    (dofs.index(i, f + 3 * s), dofs.index(j, g + 3 * t))
                                else {
                                    continue;
                                };
                                let mut sum = 0.0;
                                for (e1, &(al1, be1)) in ORDERS.iter().enumerate() {
                                    for (e2, &(al2, be2)) in ORDERS.iter().enumerate() {
                                        let hv = hw[f * 6 + e1][g * 6 + e2];
                                        if hv != 0.0 {
                                            sum += hv
                                                * basis.at(be1, k)[a]
                                                * basis.at(be2, k)[b]
                                                * mom_st[al1][al2];
                                        }
                                    }
                                }
                                h[(r, c)] += rho * wk * sum;
                                if f == g {
                                    m[(r, c)] += wk
                                        * weights[f]
                                        * basis.at(0, k)[a]
                                        * basis.at(0, k)[b]
                                        * mom_st[0][0]
                                        / (2.0 * PI * d.r0);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    (h, m)
}

/// The eigenvalues of the pencil `(h, m)`, ascending (dense: Cholesky of `m`).
fn pencil_eigenvalues(h: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().unwrap().l();
    let li = l.try_inverse().unwrap();
    let c = &li * h * li.transpose();
    let c = 0.5 * (&c + c.transpose());
    let mut e: Vec<f64> = c.symmetric_eigen().eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    e
}

/// The discrete Fourier mode `m` of the surface's coefficients as a matrix
/// `T_m` on the unknowns `dofs` of [`profile_block`]'s ordering (the
/// axisymmetric model's free coefficients, doubled for the `S` part).
fn fourier_columns(surface: &SurfaceModel, dofs: &Dofs, m: usize) -> DMatrix<f64> {
    let (n_u, n_v) = (surface.n_u(), surface.n_v());
    let theta = 2.0 * PI * m as f64 / n_u as f64;
    let mut t = DMatrix::zeros(surface.dim(), dofs.free());
    for jv in 0..n_v {
        for phi in 0..dofs.fields() {
            let Some(col) = dofs.index(jv, phi) else {
                continue;
            };
            let (f, s) = (phi % 3, phi / 3);
            for iu in 0..n_u {
                let row = surface.dofs().index(jv * n_u + iu, f).unwrap();
                let angle = theta * iu as f64;
                t[(row, col)] = if s == 0 { angle.cos() } else { angle.sin() };
            }
        }
    }
    t
}

/// The unknowns of the mode-`m` block on the axisymmetric model's free
/// coefficients: `a` alone where the sine part vanishes (`m = 0`, `m =
/// n_u/2`), else `a` and `b` (as `model::modes` orders them).
fn mode_dofs(axis: &Model, six: bool) -> Dofs {
    let d = axis.dofs();
    Dofs::new(d.n(), if six { 6 } else { 3 }, |i, phi| {
        d.is_fixed(i, phi % 3).then_some(0.0)
    })
}

fn amax(a: &DMatrix<f64>) -> f64 {
    a.amax()
}

/// The axisymmetric minimum of `scene` relaxed from `guess` by today's model.
fn minimum(scene: &Scene, guess: Guess) -> (Model, Vec<f64>) {
    let (model, rel) = common::relax(scene, guess);
    assert!(rel.status.accepted(), "{}", rel.status);
    (model, rel.x)
}

/// Items 1–3 of the file's doc at the default scene's twisted minimum (n =
/// 16; n_u = 7 and 8) and at the compressed state of a thesis scene that is
/// unstable in mode 1 (n_u = 6).
#[test]
fn the_surface_hessian_at_an_axisymmetric_state_is_the_union_of_its_mode_blocks() {
    let cases = [
        (common::config("default"), Guess::Twist(2.0), vec![7, 8]),
        (
            common::config("thesis/fig4.1-b-1-1-100"),
            Guess::Compressed,
            vec![6],
        ),
    ];
    for (scene, guess, sizes) in cases {
        let (axis, x) = minimum(&scene, guess);
        let blocks = ModeBlocks::new(&axis, &x).unwrap();
        // 1. the profile block with cos and sin is model::modes' block
        let r0 = scene.r0;
        for m in 1..=3 {
            let k = m as f64 / r0;
            let npts = 64;
            let us: Vec<f64> = (0..npts)
                .map(|i| 2.0 * PI * r0 * i as f64 / npts as f64)
                .collect();
            let ws = vec![2.0 * PI * r0 / npts as f64; npts];
            let mom = moments(&us, &ws, |u| {
                let (c, s) = ((k * u).cos(), (k * u).sin());
                [[c, -k * s, -k * k * c], [s, k * c, -k * k * s]]
            });
            let block = blocks.block(m);
            let (h, mm) = profile_block(&axis, &x, &block.dofs, &mom);
            let hb = block.hessian.to_dense();
            let err = (&h - &hb).amax();
            assert!(
                err <= 1e-12 * amax(&hb),
                "{} m = {m}: {err:e} of {:e}",
                scene.name,
                amax(&hb)
            );
            let err = (&mm - block.metric.to_dense()).amax();
            assert!(
                err <= 1e-13 * amax(&mm),
                "{} m = {m}: metric {err:e}",
                scene.name
            );
        }
        for n_u in sizes {
            let surface = SurfaceModel::new(&around(&scene, n_u)).unwrap();
            let y = surface.embed(&x).unwrap();
            let (_, _, h2) = surface.hessian(&y).unwrap();
            let (h2, m2) = (h2.to_dense(), surface.l2_metric().to_dense());
            let all = pencil_eigenvalues(&h2, &m2);
            let size = all.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
            let knots = PeriodicKnots::new(n_u, 3, 2.0 * PI * r0);
            let fine = PeriodicBasis::new(knots.clone(), 8);
            let mut union = vec![];
            let mut negative = 0;
            for m in 0..=n_u / 2 {
                let six = m != 0 && 2 * m != n_u;
                let dofs = mode_dofs(&axis, six);
                let t = fourier_columns(&surface, &dofs, m);
                let (hm, mm) = (t.transpose() * &h2 * &t, t.transpose() * &m2 * &t);
                // 2. against the profile block of the spline profiles
                let theta = 2.0 * PI * m as f64 / n_u as f64;
                let mom = moments(&fine.u, &fine.weight, |u| {
                    let (s, d) = knots.basis_derivatives(u);
                    let mut p = [[0.0; 3]; 2];
                    for a in 0..4 {
                        let iu = knots.index(s, a) as f64;
                        for (o, dk) in d.iter().enumerate() {
                            p[0][o] += (theta * iu).cos() * dk[a];
                            p[1][o] += (theta * iu).sin() * dk[a];
                        }
                    }
                    p
                });
                let (hp, mp) = profile_block(&axis, &x, &dofs, &mom);
                let err = (&hm - &hp).amax();
                assert!(
                    err <= 1e-12 * amax(&hp),
                    "{} n_u = {n_u} m = {m}: {err:e} of {:e}",
                    scene.name,
                    amax(&hp)
                );
                let err = (&mm - &mp).amax();
                assert!(
                    err <= 1e-12 * amax(&mp),
                    "{} n_u = {n_u} m = {m}: metric {err:e}",
                    scene.name
                );
                let e = pencil_eigenvalues(&hm, &mm);
                negative += e.iter().filter(|l| **l < 0.0).count();
                println!(
                    "{} n_u = {n_u}, m = {m}: lowest {:.6e} {:.6e}",
                    scene.name, e[0], e[1]
                );
                union.extend(e);
            }
            // 3. the union of the blocks' spectra is the surface Hessian's
            union.sort_by(f64::total_cmp);
            assert_eq!(union.len(), all.len());
            let worst = union
                .iter()
                .zip(&all)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let relative = union
                .iter()
                .zip(&all)
                .map(|(a, b)| (a - b).abs() / b.abs())
                .fold(0.0, f64::max);
            println!(
                "{} n_u = {n_u}: {} eigenvalues, largest |λ| {size:.3e}, union against the whole: {worst:.2e} (each relative to itself at most {relative:.2e})",
                scene.name,
                all.len()
            );
            assert!(
                worst <= 1e-13 * size,
                "{} n_u = {n_u}: {worst:e} of {size:e}",
                scene.name
            );
            assert!(
                relative <= 1e-10,
                "{} n_u = {n_u}: {relative:e}",
                scene.name
            );
            let (_, _, band) = surface.hessian(&y).unwrap();
            assert_eq!(band.count_below(&surface.l2_metric(), 0.0), Some(negative));
            assert_eq!(all.iter().filter(|l| **l < 0.0).count(), negative);
        }
    }
}

/// Item 4: the lowest eigenvalue of the restricted mode-`m` block (`m = 1,
/// 2`) converges to `model::modes`' as `n_u` grows (16, 32, 64), with the
/// interpolation order of the cubic profile: each doubling divides the
/// error by more than 8; at the thesis scene's compressed state mode 1's is
/// the negative eigenvalue of the stability check.
#[test]
fn the_restricted_mode_eigenvalues_converge_to_the_mode_blocks() {
    for (name, guess) in [
        ("default", Guess::Twist(2.0)),
        ("thesis/fig4.1-b-1-1-100", Guess::Compressed),
    ] {
        let scene = common::config(name);
        let (axis, x) = minimum(&scene, guess);
        let blocks = ModeBlocks::new(&axis, &x).unwrap();
        for m in [1usize, 2] {
            let exact = blocks.block(m).lowest(1).unwrap()[0].lambda;
            let mut errors = vec![];
            for n_u in [16, 32, 64] {
                let surface = SurfaceModel::new(&around(&scene, n_u)).unwrap();
                let y = surface.embed(&x).unwrap();
                let (_, _, h2) = surface.hessian(&y).unwrap();
                let dofs = mode_dofs(&axis, true);
                let t = fourier_columns(&surface, &dofs, m);
                let h2 = h2.to_dense();
                let (hm, mm) = (
                    t.transpose() * &h2 * &t,
                    t.transpose() * surface.l2_metric().to_dense() * &t,
                );
                let e = pencil_eigenvalues(&hm, &mm)[0];
                errors.push((e - exact).abs() / exact.abs());
                println!("{name} m = {m} n_u = {n_u}: {e:.10e} against {exact:.10e}");
            }
            let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            println!("{name} m = {m}: relative errors {errors:?}, orders {orders:.2?}");
            assert!(
                orders.iter().all(|o| *o > 3.0),
                "{name} m = {m}: {orders:?}"
            );
        }
    }
}
