//! The 2-D Hessian's factorizations as the program makes them
//! (`SymBanded`: sparse on wide bands, `numerics::sparse::Kind::from`,
//! banded in every case where `PELLICLE_BANDED` is set) and faer's
//! supernodal `LDLᵀ` on an approximate-minimum-degree ordering called
//! directly, on one thread each: for each mesh of
//! `configs/surface/turned.toml` (`n`, `n_u` edited) the Hessian at its
//! `mode:1:0.05` start, then the median over `REPS` runs (default 5) of the
//! program's inertia count of `H` (`count_below` at θ = 0), its Cholesky
//! factor of `H + 10³ M` (`M` the u-averaged L² metric), its LU (or
//! indefinite) factor of `H`, and faer's numeric `LDLᵀ` of `H` (its
//! symbolic analysis once). The program's inertia and the direct `LDLᵀ`'s
//! must agree: the run fails where they do not.
//!
//!     cargo run --release --manifest-path benches/sparse/Cargo.toml [N:N_U ...]
//!     PELLICLE_BANDED=1 cargo run --release --manifest-path benches/sparse/Cargo.toml

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Par, Side};
use pellicle::files::surfaceshape::resolve;
use pellicle::jobs::surface_guess::{start, NamedSurface};
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::banded::{BandCholesky, BandLu, BandWork, SymBanded};
use pellicle::numerics::sparse::{wide, Kind};
use pellicle::numerics::landscape::Landscape;
use pellicle::scene::Scene;
use std::time::Instant;

/// The median of `reps` runs of `f` [ms], and its last result.
fn timed<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = vec![];
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        last = Some(f());
        times.push(1e3 * t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], last.expect("at least one run"))
}

/// The lower triangle of `h` on the entries where `h` or `m` is nonzero
/// (the mesh's pattern), as a sparse column matrix.
fn lower(h: &SymBanded, m: &SymBanded) -> SparseColMat<usize, f64> {
    let n = h.n();
    let mut entries = vec![];
    for i in 0..n {
        let (rh, rm) = (h.upper_row(i), m.upper_row(i));
        for d in 0..rh.len().min(n - i) {
            if rh[d] != 0.0 || rm[d] != 0.0 {
                entries.push(Triplet::new(i + d, i, rh[d]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(n, n, &entries).expect("a valid pattern")
}

/// The negative pivots of the supernodal `LDLᵀ` values `l` of `symbolic`.
fn negative_pivots(symbolic: &SymbolicCholesky<usize>, l: &[f64]) -> usize {
    let SymbolicCholeskyRaw::Supernodal(s) = symbolic.raw() else {
        panic!("the factorization is supernodal (forced)")
    };
    let l = SupernodalLdltRef::new(s, l);
    (0..s.n_supernodes())
        .map(|k| {
            let v = l.supernode(k).val();
            (0..v.ncols()).filter(|&j| v[(j, j)] < 0.0).count()
        })
        .sum()
}

fn main() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/surface/turned.toml"
    ))
    .expect("the shipped scene");
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let meshes: Vec<(usize, usize)> = if args.is_empty() {
        vec![(32, 16), (32, 32), (64, 32), (32, 64)]
    } else {
        args.iter()
            .map(|a| {
                let (n, n_u) = a.split_once(':').expect("N:N_U");
                (n.parse().expect("N"), n_u.parse().expect("N_U"))
            })
            .collect()
    };
    println!("| n | n_u | unknowns | half-bandwidth | nnz(L) sparse / banded | factors (inertia, Cholesky, LU) | inertia count | Cholesky | LU | faer's LDLT | its symbolic (once) | negative pivots |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (n, n_u) in meshes {
        let scene_text = text
            .replace("\nn = 16\n", &format!("\nn = {n}\n"))
            .replace("\nn_u = 12\n", &format!("\nn_u = {n_u}\n"));
        let scene = Scene::from_toml(&scene_text, "turned", "turned.toml").expect("scene");
        let surface = SurfaceModel::new(&scene).expect("model");
        let named: NamedSurface = "mode:1:0.05".parse().expect("guess");
        let guess = resolve(named, &scene, &surface).expect("guess");
        let x = start(&scene, &surface, &guess).expect("start");
        let (_, _, h) = surface.hessian(&x).expect("a Hessian");
        let m = surface.l2_metric();
        let mut work = BandWork::default();
        let (count_ms, negative) = timed(reps, || {
            h.count_below_in(&m, 0.0, &mut work).expect("an inertia")
        });
        let mut chol = BandCholesky::default();
        let (cholesky_ms, ok) = timed(reps, || h.cholesky_shifted_into(1e3, &m, &mut chol));
        assert!(ok, "H + 1e3 M is positive definite");
        let mut lu = BandLu::default();
        let (lu_ms, ok) = timed(reps, || h.lu_into(&mut lu, &mut work));
        assert!(ok, "H is nonsingular");
        let a = lower(&h, &m);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold:
                faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let (symbolic_ms, symbolic) = timed(1, || {
            factorize_symbolic_cholesky(a.symbolic(), Side::Lower, SymmetricOrdering::Amd, params)
                .expect("a symbolic factorization")
        });
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
        );
        let (sparse_ldlt, ()) = timed(reps, || {
            symbolic
                .factorize_numeric_ldlt(
                    &mut values,
                    a.as_ref(),
                    Side::Lower,
                    LdltRegularization::default(),
                    Par::Seq,
                    MemStack::new(&mut mem),
                    Default::default(),
                )
                .expect("an LDLT factorization");
        });
        let sparse_negative = negative_pivots(&symbolic, &values);
        let (dim, kd) = (h.n(), h.kd());
        let band = dim * (kd + 1) - kd * (kd + 1) / 2;
        let factors = [Kind::Inertia, Kind::Cholesky, Kind::Indefinite]
            .map(|kind| if wide(kind, kd) { "sparse" } else { "banded" })
            .join(", ");
        println!(
            "| {n} | {n_u} | {dim} | {kd} | {:.2} | {factors} | {count_ms:.2} ms | {cholesky_ms:.2} ms | {lu_ms:.2} ms | {sparse_ldlt:.2} ms | {symbolic_ms:.2} ms | {negative} / {sparse_negative} |",
            symbolic.len_val() as f64 / band as f64
        );
        assert_eq!(
            negative, sparse_negative,
            "the inertias differ at n = {n}, n_u = {n_u}"
        );
    }
}
