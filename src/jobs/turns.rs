//! Turns about the axis of 2-D states (issue 40): the turn that brings one
//! state closest to another ([`best_turn`]), whether two states are turned
//! copies ([`ORBIT`]), and the path of a state turned step by step to its
//! turned copy ([`turn_path`]), a band's start between turned twins.

use crate::model::surface::SurfaceModel;
use crate::numerics::metric::Metric;
use crate::numerics::vector::axpy;

/// The largest distance, relative to a state's non-axisymmetric part (its
/// distance from its own mean over `u`), between it and another state turned
/// by the best angle for the two to be turned copies: the turn's
/// interpolation is `O(h^{p_u + 1})` of that part, about 1e-3 of it at a
/// resolved `n_u`, against order 1 for distinct shapes.
pub const ORBIT: f64 = 1e-2;

/// The turn (length along `u`, in `[−h, 2πR0 + h]` for the knot spacing
/// `h`) that brings one state closest to another, and the distance left.
#[derive(Clone, Copy, Debug)]
pub struct Turn {
    /// The turn `c` of [`SurfaceModel::turned`].
    pub by: f64,
    /// `‖turned(y, c) − x‖_M / ‖x − x̄‖_M`.
    pub distance: f64,
}

impl Turn {
    /// Whether the two states are turned copies ([`ORBIT`]).
    pub fn copies(&self) -> bool {
        self.distance <= ORBIT
    }
}

/// `min_c ‖turned(y, c) − x‖_M` over the turns `c` about the axis, relative
/// to `x`'s non-axisymmetric part `‖x − x̄‖_M`: the turn on a grid of a
/// quarter knot spacing (three interpolations and cyclic shifts), then
/// golden-section search within a quarter spacing of the best (40 steps,
/// each keeping one inner point: 1e-9 of the spacing). `None` where a turn
/// fails.
pub fn best_turn(
    surface: &SurfaceModel,
    metric: &dyn Metric,
    x: &[f64],
    y: &[f64],
) -> Option<Turn> {
    let part = non_axisymmetric_part(surface, metric, x)?;
    let distance = |c: f64| -> Option<f64> {
        let t = surface.turned(y, c).ok()?;
        Some(metric.norm(&axpy(&t, -1.0, x)))
    };
    let (n_u, h) = (surface.n_u(), 0.25 * surface.landscape.u.knots.spacing());
    // the grid's turns k h = q spacings + r h: y turned by r h (one
    // interpolation each, r = 1, 2, 3), then shifted by q spacings (exact:
    // a cyclic shift of the coefficients, [`SurfaceModel::shifted`])
    let mut quarters = vec![y.to_vec()];
    for r in 1..4 {
        quarters.push(surface.turned(y, r as f64 * h).ok()?);
    }
    let (mut best, mut at) = (f64::INFINITY, 0.0);
    for k in 0..4 * n_u {
        let t = surface.shifted(&quarters[k % 4], n_u - k / 4);
        let d = metric.norm(&axpy(&t, -1.0, x));
        if d < best {
            (best, at) = (d, k as f64 * h);
        }
    }
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (at - h, at + h);
    let (mut c1, mut c2) = (b - golden * (b - a), a + golden * (b - a));
    let (mut d1, mut d2) = (distance(c1)?, distance(c2)?);
    for _ in 0..40 {
        if d1 < d2 {
            (b, c2, d2) = (c2, c1, d1);
            c1 = b - golden * (b - a);
            d1 = distance(c1)?;
        } else {
            (a, c1, d1) = (c1, c2, d2);
            c2 = a + golden * (b - a);
            d2 = distance(c2)?;
        }
    }
    let (by, d) = [(c1, d1), (c2, d2), (at, best)]
        .into_iter()
        .min_by(|p, q| p.1.total_cmp(&q.1))?;
    Some(Turn {
        by,
        distance: d / part.max(f64::MIN_POSITIVE),
    })
}

/// `‖x − x̄‖_M`, the distance of `x` from its mean over `u` (embedded); `None`
/// where the mean cannot be embedded.
fn non_axisymmetric_part(surface: &SurfaceModel, metric: &dyn Metric, x: &[f64]) -> Option<f64> {
    let mean = surface.embed(&surface.mean_over_u(x)).ok()?;
    Some(metric.norm(&axpy(x, -1.0, &mean)))
}

/// A state is axisymmetric where its non-axisymmetric part (its distance
/// from its mean over `u`, in the metric) is at most this fraction of it.
pub const AXISYMMETRIC: f64 = 1e-8;

/// The turn of [`generator`]'s central difference, relative to the knot
/// spacing around the cell.
pub const GENERATOR_STEP: f64 = 1e-3;

/// The turn's generator at `x`: `∂ turned(x, c)/∂c` at `c = 0` (per unit
/// length along `u`), by the central difference at `c = ±δ`, `δ` =
/// [`GENERATOR_STEP`] of the knot spacing (the turn is smooth in `c`, so the
/// difference's error is `O(δ²)`, rounding's `O(ε/δ)`). Where every turn is
/// a symmetry of the scene it is a flat direction of the continuum's energy,
/// which the mesh pins. `None` where `x` is axisymmetric ([`AXISYMMETRIC`]:
/// it has no such direction) or a turn fails.
pub fn generator(surface: &SurfaceModel, metric: &dyn Metric, x: &[f64]) -> Option<Vec<f64>> {
    if non_axisymmetric_part(surface, metric, x)? <= AXISYMMETRIC * metric.norm(x) {
        return None;
    }
    let d = GENERATOR_STEP * surface.landscape.u.knots.spacing();
    let (a, b) = (surface.turned(x, d).ok()?, surface.turned(x, -d).ok()?);
    Some(a.iter().zip(&b).map(|(p, q)| (p - q) / (2.0 * d)).collect())
}

/// The band of `movable + 2` states from `x` to `y`, its copy turned by
/// `by` (length along `u`): `x` turned by `k by/(movable + 1)`, `k = 1 …
/// movable`, between `x` and `y` themselves. A band between a state and its
/// turned twin started straight passes their mean, which the turn by half
/// the circumference keeps (a state without the odd modes), not the turned
/// states between them.
pub fn turn_path(
    surface: &SurfaceModel,
    (x, y): (&[f64], &[f64]),
    by: f64,
    movable: usize,
) -> crate::error::Result<Vec<Vec<f64>>> {
    let steps = movable + 1;
    let mut band = vec![x.to_vec()];
    for k in 1..steps {
        band.push(surface.turned(x, by * k as f64 / steps as f64)?);
    }
    band.push(y.to_vec());
    Ok(band)
}
