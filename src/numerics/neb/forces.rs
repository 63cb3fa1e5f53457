//! NEB forces: the improved tangent (Henkelman & Jónsson, J. Chem. Phys. 113, 9978,
//! 2000), the potential force without its tangential part, the spring force along
//! the tangent only, and the climbing image (Henkelman, Uberuaga & Jónsson, J. Chem.
//! Phys. 113, 9901, 2000). All vectors are in the metric's sense.

use crate::numerics::metric::Metric;

/// `a − b` into `out`.
fn difference(out: &mut [f64], a: &[f64], b: &[f64]) {
    out.iter_mut()
        .zip(a.iter().zip(b))
        .for_each(|(o, (p, q))| *o = p + -1.0 * q);
}

/// The unit tangent at image `i` (with neighbours `prev`, `next`) from the energies
/// `e_prev, e, e_next`: the difference towards the higher neighbour, or at an
/// extremum the energy-weighted blend of both differences.
pub fn improved_tangent(
    metric: &dyn Metric,
    prev: &[f64],
    x: &[f64],
    next: &[f64],
    e_prev: f64,
    e: f64,
    e_next: f64,
) -> Vec<f64> {
    let (mut t, mut minus) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    improved_tangent_into(
        metric,
        [prev, x, next],
        [e_prev, e, e_next],
        &mut t,
        &mut minus,
    );
    t
}

/// [`improved_tangent`] of the images `[prev, x, next]` with energies
/// `[e_prev, e, e_next]` into `t`, with `minus` (of the same length) for the
/// difference to the previous image.
pub fn improved_tangent_into(
    metric: &dyn Metric,
    [prev, x, next]: [&[f64]; 3],
    [e_prev, e, e_next]: [f64; 3],
    t: &mut [f64],
    minus: &mut [f64],
) {
    difference(t, next, x);
    difference(minus, x, prev);
    if e_next > e && e > e_prev {
        // the difference to the next image, already in `t`
    } else if e_next < e && e < e_prev {
        t.copy_from_slice(minus);
    } else {
        let (d_next, d_prev) = ((e_next - e).abs(), (e_prev - e).abs());
        let (dmax, dmin) = (d_next.max(d_prev), d_next.min(d_prev));
        let (wp, wm) = if e_next > e_prev {
            (dmax, dmin)
        } else {
            (dmin, dmax)
        };
        t.iter_mut()
            .zip(minus.iter())
            .for_each(|(p, m)| *p = wp * *p + wm * m);
        // Equal energies on both sides: fall back to the bisector of the two differences.
        if t.iter().all(|v| *v == 0.0) {
            difference(t, next, x);
            t.iter_mut()
                .zip(minus.iter())
                .for_each(|(p, m)| *p += 1.0 * m);
        }
    }
    let n = metric.norm(t);
    t.iter_mut().for_each(|v| *v /= n);
}

/// The improved tangent at movable image `i` of the band `images` with `energies`.
pub fn tangent_at(
    metric: &dyn Metric,
    images: &[Vec<f64>],
    energies: &[f64],
    i: usize,
) -> Vec<f64> {
    improved_tangent(
        metric,
        &images[i - 1],
        &images[i],
        &images[i + 1],
        energies[i - 1],
        energies[i],
        energies[i + 1],
    )
}

/// [`tangent_at`] into `t`, with `minus` as in [`improved_tangent_into`].
pub fn tangent_at_into(
    metric: &dyn Metric,
    images: &[Vec<f64>],
    energies: &[f64],
    i: usize,
    t: &mut [f64],
    minus: &mut [f64],
) {
    improved_tangent_into(
        metric,
        [&images[i - 1], &images[i], &images[i + 1]],
        [energies[i - 1], energies[i], energies[i + 1]],
        t,
        minus,
    );
}

/// The NEB force on one movable image, and its parts for the convergence test.
#[derive(Clone, Debug)]
pub struct ImageForce {
    /// The total force (metric vector): what the optimizer follows.
    pub force: Vec<f64>,
    /// `‖F⊥‖`: the potential force perpendicular to the path.
    pub perpendicular: f64,
    /// `−∇E · τ`: the potential force along the path (`−dE/ds`).
    pub tangential: f64,
    /// The spring force along `τ` (zero at the climbing image).
    pub spring: f64,
    /// Whether this is the climbing image.
    pub climbing: bool,
}

/// The force on image `x` (neighbours `prev`, `next`) with unit tangent `tau`,
/// metric gradient `grad_m = M⁻¹∇E` and Euclidean gradient `grad`
/// (`∇E·τ = grad·τ`), spring constant `k` acting on the distances to the
/// neighbours, or the climbing-image force `−∇E + 2(∇E·τ)τ`, into `out` (its
/// `force` of the images' length), with `scratch` of that length for the
/// differences to the neighbours.
pub fn image_force_into(
    metric: &dyn Metric,
    [prev, x, next]: [&[f64]; 3],
    (tau, grad, grad_m): (&[f64], &[f64], &[f64]),
    (k, climbing): (f64, bool),
    out: &mut ImageForce,
    scratch: &mut [f64],
) {
    let along: f64 = grad.iter().zip(tau).map(|(g, t)| g * t).sum();
    // the perpendicular force `−M⁻¹∇E + (∇E·τ)τ` in `out.force` first
    let force = &mut out.force;
    force
        .iter_mut()
        .zip(grad_m.iter().zip(tau))
        .for_each(|(f, (g, t))| *f = -g + along * t);
    out.perpendicular = metric.norm(force);
    out.tangential = -along;
    out.climbing = climbing;
    if climbing {
        force
            .iter_mut()
            .zip(grad_m.iter().zip(tau))
            .for_each(|(f, (g, t))| *f = -g + 2.0 * along * t);
        out.spring = 0.0;
    } else {
        difference(scratch, next, x);
        let ahead = metric.norm(scratch);
        difference(scratch, x, prev);
        let spring = k * (ahead - metric.norm(scratch));
        force
            .iter_mut()
            .zip(tau)
            .for_each(|(f, t)| *f += spring * t);
        out.spring = spring;
    }
}
